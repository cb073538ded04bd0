"""Zarr stores of simulation chunks, and their reduction to the annual IR and per-flight table.

A chunk store (Zarr v3 directory) holds per-flight arrays (``flight_id``, ``weight``,
``duration_s``, ``p_crash``, ``n_runs``, ``n_outside``, ``sum_pf``, ``cgrf``, ``cgrf_var``, ``fn``)
and two grids on the analysis grid, ``log1m_ir`` = Σ_i w_i log1p(−R_I^i) and ``sum_ir`` =
Σ_i w_i R_I^i, in 256×256 compressed chunks; all-zero chunks are not written, so sparse grids
cost little.  Stores are written to a temporary directory and renamed into place only when
complete, so a killed job leaves nothing a rerun could take for finished.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import zarr

from .io import atomic_path

PER_FLIGHT = ("flight_id", "weight", "duration_s", "p_crash", "n_runs", "n_outside", "sum_pf", "cgrf", "cgrf_var")
GRID_CHUNK = 256


def open_store(path):
    """Open a chunk store for reading."""
    return zarr.open_group(str(path), mode="r")


def member_names(group) -> tuple[list[str], list[str]]:
    """Names of a group's arrays and subgroups.

    Snakemake marks a finished ``directory()`` output with a ``.snakemake_timestamp`` file,
    which Zarr warns about when it lists the group's members; that file is expected.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*snakemake_timestamp.*")
        return sorted(group.array_keys()), sorted(group.group_keys())


def write_chunk(result, path, grid, extra: dict[str, np.ndarray] | None = None, attrs: dict | None = None,
                runs: dict[str, np.ndarray] | None = None) -> None:
    """Write a :class:`uastpr.simulate.ChunkResult` (and extra per-flight columns) to a Zarr store.

    ``runs`` (optional) are per-run arrays, stored in the group ``runs``.
    """
    with atomic_path(path) as tmp:
        root = zarr.open_group(str(tmp), mode="w", zarr_format=3)
        for name in PER_FLIGHT:
            a = np.asarray(getattr(result, name))
            root.create_array(name, data=a, chunks=(max(1, min(a.size, 1 << 20)),))
        root.create_array("fn", data=result.fn, chunks=(max(1, min(result.fn.shape[0], 1 << 18)), result.fn.shape[1]))
        for name, a in (extra or {}).items():
            a = np.asarray(a)
            root.create_array(name, data=a, chunks=(max(1, min(a.size, 1 << 20)),))
        for name in ("log1m_ir", "sum_ir"):
            arr = root.create_array(name, shape=grid.shape, dtype="float64", chunks=(GRID_CHUNK, GRID_CHUNK),
                                    fill_value=0.0, config={"write_empty_chunks": False})
            arr[:] = getattr(result, name)
        if runs:
            g = root.create_group("runs")
            for name, a in runs.items():
                g.create_array(name, data=np.asarray(a), chunks=(max(1, min(len(a), 1 << 22)),))
        root.attrs.update({"runs_done": int(result.runs_done), "seconds": float(result.seconds),
                           "grid": [*grid.bounds, grid.cell], **(attrs or {})})


def iter_chunks(paths, grid):
    """Chunk by chunk, in the order given: (Σ log1p(−R) grid, Σ R grid, per-flight table, attrs).

    The per-flight table of a chunk is sorted by ``flight_id``; a flight id that repeats, or
    chunks whose flight ranges overlap, raise ``ValueError`` (naming the store).  Only one
    chunk is in memory at a time.
    """
    last = None
    for p in paths:
        root = open_store(p)
        if list(root.attrs["grid"]) != [*grid.bounds, grid.cell]:
            raise ValueError(f"{p}: chunk grid {root.attrs['grid']} differs from the analysis grid")
        extra = sorted(set(member_names(root)[0]) - set(PER_FLIGHT) - {"log1m_ir", "sum_ir", "fn"})
        cols = {name: root[name][:] for name in (*PER_FLIGHT, *extra)}  # a fixed column order
        fn = root["fn"][:]
        for n in range(fn.shape[1]):
            cols[f"fn_ge_{n + 1}"] = fn[:, n]
        table = pd.DataFrame(cols).sort_values("flight_id", kind="stable").reset_index(drop=True)
        ids = table["flight_id"].to_numpy()
        if len(ids) and ((np.diff(ids) == 0).any() or (last is not None and ids[0] <= last)):
            raise ValueError(f"{p}: a flight appears twice, or this chunk's flights overlap an earlier chunk's "
                             "(chunks must hold disjoint, increasing flight ranges)")
        if len(ids):
            last = ids[-1]
        yield root["log1m_ir"][:], root["sum_ir"][:], table, dict(root.attrs)


def write_ir_dataset(ir, sum_ir, grid, path, attrs: dict) -> None:
    """The annual IR as an xarray Dataset in Zarr with CF attributes (EPSG:28992 grid mapping)."""
    import xarray as xr
    from pyproj import CRS as PCRS

    crs = PCRS.from_epsg(28992)
    ds = xr.Dataset(
        {
            "individual_risk": (("y", "x"), ir, {
                "long_name": "annual individual risk", "units": "1 / year", "grid_mapping": "spatial_ref",
                "description": "probability per year that an unprotected person permanently at the location is "
                               "killed by a UAS ground crash, 1 - prod_i (1 - R_I^i)"}),
            "individual_risk_sum": (("y", "x"), sum_ir, {
                "long_name": "sum over flights of per-flight individual risk", "units": "1 / year",
                "grid_mapping": "spatial_ref"}),
            "spatial_ref": ((), 0, crs.to_cf()),
        },
        coords={
            "x": ("x", grid.x_centres(), {"standard_name": "projection_x_coordinate", "units": "m"}),
            "y": ("y", grid.y_centres(), {"standard_name": "projection_y_coordinate", "units": "m"}),
        },
        attrs={"Conventions": "CF-1.8", **{k: (v if isinstance(v, (int, float, str)) else str(v))
                                           for k, v in attrs.items()}},
    )
    with atomic_path(path) as tmp:
        ds.to_zarr(str(tmp), mode="w", zarr_format=3, consolidated=False)
