"""Small I/O helpers shared by the workflow scripts: logging, atomic writes, JSON."""

from __future__ import annotations

import contextlib
import contextvars
import json
import logging
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

log = logging.getLogger("uastpr")


def script_logging(snakemake) -> logging.Logger:
    """Send ``logging`` output of a rule's script (and uncaught errors) to the rule's log."""
    logfile = snakemake.log[0] if len(snakemake.log) else None
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if logfile:
        Path(logfile).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(logfile, mode="w"))
    logging.basicConfig(level=logging.INFO, handlers=handlers, force=True,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")

    def hook(exc_type, exc, tb):
        logging.getLogger("uastpr").error("failed", exc_info=(exc_type, exc, tb))

    sys.excepthook = hook
    logger = logging.getLogger(f"uastpr.{snakemake.rule}")
    logger.info("rule %s, threads %s", snakemake.rule, snakemake.threads)
    return logger


#: The folders a workflow job may write under (set by :func:`uastpr.stages.run`; None outside a job).
_WRITE_ROOTS: contextvars.ContextVar[tuple[Path, ...] | None] = contextvars.ContextVar("uastpr_write_roots",
                                                                                       default=None)


def set_write_roots(roots):
    """Refuse every write of this job (:func:`atomic_path`) outside ``roots`` (a token for
    :func:`reset_write_roots`); links are resolved on both sides, so a ``results/`` that is a
    link to another disk still works."""
    return _WRITE_ROOTS.set(tuple(Path(r).resolve() for r in roots))


def reset_write_roots(token) -> None:
    _WRITE_ROOTS.reset(token)


def check_write_path(path: str | os.PathLike) -> Path:
    """``path``, refused (:class:`uastpr.names.UnsafePathError`) when a job is running and it lies
    outside the job's write roots (``results/``, ``logs/``, ``benchmarks/`` of the working directory)."""
    path = Path(path)
    roots = _WRITE_ROOTS.get()
    if roots is not None:
        where = path.resolve()
        if not any(where.is_relative_to(r) for r in roots):
            from .names import UnsafePathError

            raise UnsafePathError(f"{path}: a job writes only under {', '.join(str(r) for r in roots)}; this path "
                                  f"({where}) lies outside them")
    return path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    A crash or kill part-way leaves no file at ``path`` that a rerun could trust.  In a job,
    a ``path`` outside its output folders is refused (:func:`check_write_path`).
    """
    path = check_write_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial" + path.suffix, dir=path.parent)
    os.close(fd)
    os.unlink(tmp)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.lexists(tmp):
            if os.path.isdir(tmp):
                import shutil

                shutil.rmtree(tmp)
            else:
                os.unlink(tmp)


def write_leg_files(folder, files, legs=()) -> None:
    """Replace ``folder`` by one holding ``folder/<leg>/<name><suffix>`` for each (leg, name,
    suffix, text) of ``files`` (an iterable that may raise to refuse one: nothing is then
    written), and a subfolder for each of ``legs`` even if empty; the folder appears whole or
    not at all.  A ``name`` that would leave its folder is refused (:func:`uastpr.names.child_path`)."""
    import shutil

    from .names import child_path

    folder = Path(folder)
    with atomic_path(folder) as tmp:
        tmp.mkdir()
        for leg in legs:
            (tmp / leg).mkdir()
        for leg, name, suffix, text in files:
            (tmp / leg).mkdir(exist_ok=True)
            child_path(tmp / leg, name, suffix).write_text(text)
        if folder.exists():
            shutil.rmtree(folder)


def _jsonable(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


def write_json(obj, path) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            json.dump(obj, fh, indent=2, default=_jsonable, allow_nan=False)
            fh.write("\n")


def read_json(path):
    with open(path) as fh:
        return json.load(fh)


def write_raster(path, array: np.ndarray, grid, *, units: str, description: str, tags: dict | None = None) -> None:
    """Write a single-band float64 GeoTIFF on ``grid`` (in the grid's CRS), atomically."""
    write_bands(path, np.asarray(array, dtype=np.float64)[None], grid, units=units, descriptions=[description],
                tags=tags)


def write_bands(path, arrays: np.ndarray, grid, *, units: str, descriptions, tags: dict | None = None) -> None:
    """Write a float64 GeoTIFF of one band per ``arrays[b]`` (B × grid) on ``grid``, each band
    named by ``descriptions[b]``, atomically."""
    import rasterio

    arr = np.asarray(arrays, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[1:] != grid.shape or len(descriptions) != arr.shape[0]:
        raise ValueError(f"array shape {arr.shape} does not match {len(descriptions)} bands of the grid {grid.shape}")
    with atomic_path(path) as tmp:
        with rasterio.open(
            tmp, "w", driver="GTiff", height=grid.nrows, width=grid.ncols, count=arr.shape[0], dtype="float64",
            crs=grid.crs, transform=grid.transform, compress="deflate", predictor=3, tiled=True,
            blockxsize=256, blockysize=256,
        ) as dst:
            dst.write(arr)
            dst.update_tags(units=units, **{k: str(v) for k, v in (tags or {}).items()})
            for b, d in enumerate(descriptions, start=1):
                dst.set_band_description(b, d)
                dst.set_band_unit(b, units)


def read_bands(path, crs=None):
    """Every band of a raster written by :func:`write_bands`: (B × rows × cols array, Grid, band
    names), with the checks of :func:`read_raster`."""
    import rasterio

    with rasterio.open(path) as src:
        grid = _raster_grid(src, path, crs)
        return src.read().astype(np.float64), grid, list(src.descriptions)


def read_raster(path, crs=None):
    """Read a single-band raster written by :func:`write_raster`: (array, Grid, tags).

    The grid carries the raster's CRS, which must be a projected CRS in metres; with ``crs``
    (the analysis CRS) given, the raster must be in it."""
    import rasterio

    with rasterio.open(path) as src:
        grid = _raster_grid(src, path, crs)
        return src.read(1).astype(np.float64), grid, src.tags()


def _raster_grid(src, path, crs):
    """The :class:`uastpr.physics.grid.Grid` of the open raster ``src``: a projected CRS in metres (``crs``,
    if given), north up, square cells."""
    from pyproj import CRS as PCRS

    from .physics.grid import Grid, normalize_crs

    if src.crs is None:
        raise ValueError(f"{path}: the raster has no CRS; expected the analysis CRS "
                         f"({crs or 'a projected CRS in metres'})")
    epsg = src.crs.to_epsg()
    try:
        file_crs = normalize_crs(f"EPSG:{epsg}" if epsg else src.crs.to_wkt())
    except ValueError as exc:  # not a projected CRS in metres (grid.crs_problem says why)
        raise ValueError(f"{path}: {exc}") from None
    if crs is not None and not PCRS.from_user_input(file_crs).equals(PCRS.from_user_input(crs)):
        raise ValueError(f"{path}: expected a raster in the analysis CRS {crs}, got {file_crs}")
    t = src.transform
    if t.b != 0 or t.d != 0 or t.a != -t.e:
        raise ValueError(f"{path}: expected a north-up raster with square cells, got transform {t}")
    b = src.bounds
    return Grid(b.left, b.bottom, b.right, b.top, t.a, file_crs)


def write_csv(df, path, float_format: str | None = None) -> None:
    """Write a DataFrame as CSV atomically (no index; ``float_format`` as pandas', e.g. "%.6g")."""
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format=float_format)


def write_table(df, path) -> None:
    """Write a DataFrame as Parquet atomically (``attrs`` are kept in the file's metadata)."""
    with atomic_path(path) as tmp:
        df.to_parquet(tmp, index=False)


def parquet_rows(path) -> int:
    """The number of rows of a Parquet file (from its footer, nothing else read)."""
    import pyarrow.parquet as pq

    return int(pq.ParquetFile(path).metadata.num_rows)


def read_table_rows(path, rows: slice):
    """Rows ``rows`` of a Parquet table (a copy, with the file's index and dtypes), the rest of
    the table dropped and the Arrow memory pool's freed pages handed back: reading the 1.58 M
    Blom flights to keep one chunk of them left about 235 MB resident through a chunk job."""
    import pandas as pd
    import pyarrow as pa

    table = pd.read_parquet(path)
    part = table.iloc[rows].copy()
    del table
    pa.default_memory_pool().release_unused()
    return part


def read_service_areas(inputs, grid):
    """The service-area hub grid of a job (``inputs["service_areas"]``, rule
    ``rasterize_service_areas``: int8 hub index per cell, −1 outside), or None when the job has
    none; on another grid than ``grid``, an error naming the file."""
    path = inputs.get("service_areas")
    if not path:
        return None
    arr, g, _ = read_raster(path)
    if g != grid:
        raise ValueError(f"{path}: the service areas are on grid {g}, the population on {grid}")
    return arr.astype(np.int8)


@contextlib.contextmanager
def parquet_row_groups(path):
    """Write a Parquet file one row group at a time: yields ``write(table)``, which appends a
    DataFrame (the first one's schema for all, no index) as a row group; the file is closed on
    leaving (no file at all when no table was written)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    state = {"writer": None, "schema": None}

    def write(table) -> None:
        if state["writer"] is None:
            state["schema"] = pa.Schema.from_pandas(table, preserve_index=False)
            state["writer"] = pq.ParquetWriter(path, state["schema"])
        state["writer"].write_table(pa.Table.from_pandas(table, schema=state["schema"], preserve_index=False))

    try:
        yield write
    finally:
        if state["writer"] is not None:
            state["writer"].close()
