"""Zarr stores of simulation chunks, and their reduction to the annual IR and per-flight table.

A chunk store (Zarr v3 directory) holds per-flight arrays (``flight_id``, ``weight``,
``duration_s``, ``p_crash``, ``n_runs``, ``n_outside``, ``sum_pf``, ``cgrf``, ``cgrf_var``, ``fn``)
and two grids on the analysis grid, ``log1m_ir`` = Σ_i w_i log1p(−R_I^i) and ``sum_ir`` =
Σ_i w_i R_I^i, in 512×512 compressed chunks, and the replicate grids ``group_ir`` (one
``sum_ir`` per group of runs, ``uastpr.risk.simulate.run_group``); all-zero chunks are not written, so sparse grids
cost little.  Stores are written to a temporary directory and renamed into place only when
complete, so a killed job leaves nothing a rerun could take for finished.

Because Zarr reads a chunk that is not there as its fill value (0), a store that lost a chunk
file would otherwise read as valid, with part of the risk missing.  So every store written
here carries a manifest, ``manifest.json`` at its root, written last (into the temporary
directory, before the rename)::

    {"format": "uastpr-zarr-manifest", "version": 1, "checksum": "sha256",
     "written_by": "uastpr 0.1.0",
     "nodes": {"/":           {"node_type": "group", "files": {"zarr.json": {"size": 812, "sha256": "…"}}},
               "cgrf":        {"node_type": "array", "files": {"zarr.json": {…}, "c/0": {…}}},
               "runs/run_path": {…}, …}}

``nodes`` maps each group and array of the store (its Zarr path; ``/`` is the root) to the
files written for it: its ``zarr.json`` metadata and each chunk that was written, by chunk key
(``c/0``, ``c/3/1``; a key relative to the node's directory), with the file's size in bytes
and the SHA-256 of its stored (compressed) bytes.  :func:`open_store`, and so
:func:`iter_chunks` and every reader of a store, first checks the store against its manifest
(one hash of every file's bytes): a missing, altered, truncated or unlisted file, or a missing
manifest (a store written by an older uastpr, or not finished), raises
:class:`StoreIntegrityError` naming the store, the array and the chunk; so does a chunk that
fails to decode while it is read.  Snakemake's ``.snakemake_timestamp`` at the root of a
``directory()`` output is not part of the store.
"""

from __future__ import annotations

import contextvars
import hashlib
import json
import os
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import zarr

from .. import __version__
from ..io import atomic_path
from .indicators import FlightSums

PER_FLIGHT = ("flight_id", "weight", "duration_s", "p_crash", "n_runs", "n_outside", "sum_pf", "cgrf", "cgrf_var")
GRID_CHUNK = 512
#: The codec of the per-run arrays (hundreds of MB a He simulation): LZ4 after a byte shuffle
#: writes them in 60 % of the time of Zarr's default (Zstandard) at a 8 % smaller size
#: (measured on He Experiment I's 1:0 store, 4.7 M runs).
_RUNS_CODEC = [zarr.codecs.BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")]

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "uastpr-zarr-manifest"
MANIFEST_VERSION = 1
#: Files at a store's root outside its Zarr hierarchy: Snakemake's mark of a finished output, the manifest.
_NOT_STORE = {".snakemake_timestamp", MANIFEST}


class StoreIntegrityError(ValueError):
    """A Zarr store that does not match its manifest, has none, or holds a chunk that does not decode.

    ``store`` is the store's path; ``problems`` lists ``(node, kind, key, what)``: the array or
    group (its Zarr path, ``/`` for the root), ``"array"`` or ``"group"``, the chunk key or
    ``zarr.json``, and what is wrong.
    """

    def __init__(self, store, problems, detail: str = ""):
        self.store = str(store)
        self.problems = list(problems)
        lines = [f"{self.store}: {detail or 'the Zarr store does not match its manifest (' + MANIFEST + ')'}"]
        shown = self.problems[:20]
        lines += [f"  {'the root group' if node == '/' else f'{kind} {node!r}'}, "
                  f"{'metadata' if key == 'zarr.json' else 'chunk'} '{key}': {what}" for node, kind, key, what in shown]
        if len(self.problems) > len(shown):
            lines.append(f"  … and {len(self.problems) - len(shown)} more")
        lines.append(f"Remove {self.store} and rerun snakemake with the same arguments; it recomputes the store.")
        super().__init__("\n".join(lines))


def _sha256(path) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _store_files(root: Path) -> list[str]:
    """Relative (POSIX) paths of the files of the store at ``root``, without the manifest."""
    out = []
    for d, _, files in os.walk(root):
        rel = Path(d).relative_to(root)
        out += [(rel / f).as_posix() for f in files if rel.parts or f not in _NOT_STORE]
    return sorted(out)


def _node_of(rel: str, nodes) -> tuple[str, str]:
    """(node, key): the deepest node path in ``nodes`` holding file ``rel``, and its key there."""
    parts = rel.split("/")
    for i in range(len(parts) - 1, 0, -1):
        node = "/".join(parts[:i])
        if node in nodes:
            return node, "/".join(parts[i:])
    return "/", rel


def _write_manifest(root) -> None:
    """Write ``manifest.json`` for the store at ``root`` (call it after everything else is written)."""
    root = Path(root)
    files = _store_files(root)
    kinds = {}
    for rel in files:
        if rel == "zarr.json" or rel.endswith("/zarr.json"):
            node = rel[: -len("/zarr.json")] if "/" in rel else "/"
            with open(root / rel) as fh:
                kinds[node] = json.load(fh).get("node_type", "node")
    nodes = {node: {"node_type": kind, "files": {}} for node, kind in sorted(kinds.items())}
    for rel in files:
        node, key = _node_of(rel, nodes)
        nodes.setdefault(node, {"node_type": "node", "files": {}})["files"][key] = {
            "size": (root / rel).stat().st_size, "sha256": _sha256(root / rel)}
    manifest = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "checksum": "sha256",
                "written_by": f"uastpr {__version__}", "nodes": nodes}
    with open(root / MANIFEST, "w") as fh:
        json.dump(manifest, fh, indent=1, sort_keys=True)
        fh.write("\n")


def verify_store(path) -> dict:
    """Check the store at ``path`` against its manifest and return the manifest.

    Raises :class:`StoreIntegrityError` naming every missing, extra, truncated or altered file
    (by array and chunk key), or saying that the manifest is missing or unreadable.
    """
    root = Path(path)
    if not root.exists():
        raise FileNotFoundError(f"{path}: no such Zarr store")
    if not (root / "zarr.json").is_file():
        raise StoreIntegrityError(path, [], "not a Zarr store (no zarr.json at its root)")
    try:
        with open(root / MANIFEST) as fh:
            manifest = json.load(fh)
    except FileNotFoundError:
        raise StoreIntegrityError(path, [], f"the store has no {MANIFEST}: it was written by an older uastpr, "
                                            "or its writer did not finish") from None
    except (OSError, ValueError) as exc:
        raise StoreIntegrityError(path, [], f"its {MANIFEST} cannot be read ({exc})") from None
    if (not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT
            or manifest.get("version") != MANIFEST_VERSION or not isinstance(manifest.get("nodes"), dict)):
        raise StoreIntegrityError(path, [], f"its {MANIFEST} is not a version {MANIFEST_VERSION} "
                                            f"{MANIFEST_FORMAT} manifest")
    nodes = manifest["nodes"]
    expected = {}
    for node, entry in nodes.items():
        for key, meta in entry["files"].items():
            expected[key if node == "/" else f"{node}/{key}"] = (node, key, meta)
    actual = _store_files(root)
    problems = []

    def kind(node):
        return nodes.get(node, {}).get("node_type", "node")

    for rel in sorted(set(actual) - set(expected)):
        node, key = _node_of(rel, nodes)
        problems.append((node, kind(node), key, "not in the manifest (a stray file)"))
    for rel, (node, key, meta) in sorted(expected.items()):
        f = root / rel
        if not f.is_file():
            what = "missing (Zarr would read it as the fill value)" if key != "zarr.json" else "missing"
            problems.append((node, kind(node), key, what))
        elif (size := f.stat().st_size) != meta["size"]:
            problems.append((node, kind(node), key, f"{size} bytes, the manifest says {meta['size']} "
                                                    "(truncated or altered)"))
        elif _sha256(f) != meta["sha256"]:
            problems.append((node, kind(node), key, "its bytes differ from those written (SHA-256 mismatch)"))
    if problems:
        raise StoreIntegrityError(path, problems)
    return manifest


class _Checked:
    """A read-only view of a node of a verified store: reading an array whose chunk does not
    decode raises :class:`StoreIntegrityError` naming the store, the array and the chunk.
    Everything else is the Zarr group's or array's own."""

    __slots__ = ("_node", "_store")

    def __init__(self, node, store):
        self._node = node
        self._store = store

    def __getattr__(self, name):
        return getattr(self._node, name)

    def __contains__(self, key):
        return key in self._node

    def __iter__(self):
        return iter(self._node)

    def __repr__(self):
        return f"<verified {self._node!r} of {self._store}>"

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self[...], dtype=dtype)

    def __getitem__(self, key):
        node = self._node
        if isinstance(node, zarr.Group):
            return _Checked(node[key], self._store)
        try:
            return node[key]
        except Exception as exc:
            bad = self._undecodable_chunk()
            if bad is None:  # every chunk decodes: the selection itself failed
                raise
            raise StoreIntegrityError(self._store, [(node.path, "array", *bad)],
                                      "a chunk of the Zarr store cannot be decoded") from exc

    def _undecodable_chunk(self) -> tuple[str, str] | None:
        """(chunk key, error) of the first chunk of the array that does not decode, if any."""
        arr = self._node
        for idx in np.ndindex(*arr.cdata_shape):
            try:
                arr.blocks[idx]
            except Exception as e:
                key = arr.metadata.chunk_key_encoding.encode_chunk_key(idx)
                return key, f"cannot be decoded ({type(e).__name__}: {e})"
        return None


def open_store(path):
    """Open a store for reading, after checking it against its manifest (:func:`verify_store`).

    Returns the root group as a read-only view whose array reads name the store, array and
    chunk if a chunk does not decode (:class:`StoreIntegrityError`).
    """
    verify_store(path)
    return _Checked(zarr.open_group(str(path), mode="r"), str(path))


def member_names(group) -> tuple[list[str], list[str]]:
    """Names of a group's arrays and subgroups.

    Snakemake marks a finished ``directory()`` output with a ``.snakemake_timestamp`` file, and
    the store's manifest is ``manifest.json``; Zarr warns about both when it lists the group's
    members, and both are expected.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*(snakemake_timestamp|manifest\.json).*")
        return sorted(group.array_keys()), sorted(group.group_keys())


# ---------------------------------------------------------------- what made a store


class StoreProvenanceError(ValueError):
    """A store made by another configuration, seed or kernel version than the run expects."""


#: The configuration of the running job (its rule's ``cfg`` param), set by
#: :func:`uastpr.stages.run`: :func:`write_chunk` records it in every store the job writes.
_JOB_CONFIG: contextvars.ContextVar[dict | None] = contextvars.ContextVar("uastpr_job_config", default=None)


def _canonical(cfg: dict) -> str:
    from ..io import _jsonable

    return json.dumps(cfg, sort_keys=True, separators=(",", ":"), default=_jsonable, allow_nan=False)


def provenance(cfg: dict) -> dict:
    """What made a store: the config keys its rule reads (``cfg``, the rule's ``cfg`` param, the
    keys that decide its reruns), their SHA-256, the seed and the kernel's version
    (:data:`uastpr.risk.simulate.KERNEL_VERSION`)."""
    from .simulate import KERNEL_VERSION

    text = _canonical(cfg)
    return {"config": json.loads(text), "config_sha256": hashlib.sha256(text.encode()).hexdigest(),
            "seed": cfg.get("seed"), "kernel_version": KERNEL_VERSION}


def set_job_config(cfg: dict | None):
    """Record ``cfg`` in the stores this job writes (a token for :func:`reset_job_config`)."""
    return _JOB_CONFIG.set(None if cfg is None else json.loads(_canonical(cfg)))


def reset_job_config(token) -> None:
    _JOB_CONFIG.reset(token)


def _differences(made, expected, key=""):
    """(dotted key, made, expected) of the leaves where two JSON trees differ."""
    if isinstance(made, dict) and isinstance(expected, dict):
        for k in sorted(set(made) | set(expected), key=str):
            sub = f"{key}.{k}" if key else str(k)
            if k not in made or k not in expected:
                yield sub, made.get(k, "<absent>"), expected.get(k, "<absent>")
            else:
                yield from _differences(made[k], expected[k], sub)
    elif isinstance(made, list) and isinstance(expected, list) and len(made) == len(expected):
        for i, (a, b) in enumerate(zip(made, expected)):
            yield from _differences(a, b, f"{key}[{i}]")
    elif made != expected:
        yield key, made, expected


def store_attrs(path) -> dict:
    """The root attributes of the Zarr store at ``path`` (its ``zarr.json``, without opening it)."""
    try:
        with open(Path(path) / "zarr.json") as fh:
            return json.load(fh).get("attributes", {})
    except (OSError, json.JSONDecodeError) as exc:
        raise StoreIntegrityError(path, [("/", "group", "zarr.json", f"unreadable ({exc})")]) from None


def is_chunk_store(path) -> bool:
    """A store written by :func:`write_chunk` (its root records a ``kind``)."""
    p = Path(path)
    return p.is_dir() and (p / "zarr.json").is_file() and "kind" in store_attrs(p)


def check_provenance(path, expected_cfg: dict) -> None:
    """Refuse the store at ``path`` unless it was made with ``expected_cfg``, its seed and this
    code's kernel version; the error names the store, each differing key and both values."""
    want = provenance(expected_cfg)
    made = store_attrs(path).get("provenance")
    fix = (f"Remove {path} and rerun snakemake with the same arguments; it recomputes the store with this "
           "configuration.")
    if not isinstance(made, dict):
        raise StoreProvenanceError(f"{path}: the store does not record the configuration, seed and kernel version "
                                   f"that made it (written outside this workflow or by an older uastpr). {fix}")
    lines = []
    if made.get("kernel_version") != want["kernel_version"]:
        lines.append(f"kernel version: store {made.get('kernel_version')!r}, this code {want['kernel_version']!r}")
    if made.get("seed") != want["seed"]:
        lines.append(f"seed: store {made.get('seed')!r}, this run {want['seed']!r}")
    if made.get("config_sha256") != want["config_sha256"]:
        diff = [(k, a, b) for k, a, b in _differences(made.get("config"), want["config"]) if k != "seed"]
        lines += [f"config key '{k}': store {a!r}, this run {b!r}" for k, a, b in diff[:10]]
        if len(diff) > 10:
            lines.append(f"... and {len(diff) - 10} more keys")
        if not diff and not lines:
            lines.append(f"config hash: store {made.get('config_sha256')}, this run {want['config_sha256']}")
    if lines:
        raise StoreProvenanceError(f"{path}: the store was made by another run than this one expects:\n  "
                                   + "\n  ".join(lines) + f"\n{fix}")


def write_chunk(result, path, grid, extra: dict[str, np.ndarray] | None = None, attrs: dict | None = None,
                runs: dict[str, np.ndarray] | None = None) -> None:
    """Write a :class:`uastpr.risk.simulate.ChunkResult` (and extra per-flight columns) to a Zarr store.

    ``runs`` (optional) are per-run arrays, stored in the group ``runs``: NumPy arrays or any
    sliceable array with ``len`` and ``dtype`` (e.g. a file of the He path jobs' runs), copied a
    chunk at a time so that they need not be in memory at once.  Within a rule job
    (:func:`uastpr.stages.run`) the store records its :func:`provenance` in the attribute
    ``provenance``.
    """
    job_cfg = _JOB_CONFIG.get()
    if job_cfg is not None:
        attrs = {**(attrs or {}), "provenance": provenance(job_cfg)}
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
        if getattr(result, "group_ir", None) is not None:  # the replicate grids (docs/model.md §6.6)
            g = np.asarray(result.group_ir, dtype=np.float64)
            arr = root.create_array("group_ir", shape=g.shape, dtype="float64", chunks=(1, GRID_CHUNK, GRID_CHUNK),
                                    fill_value=0.0, config={"write_empty_chunks": False})
            arr[:] = g
        if runs:
            g = root.create_group("runs")
            for name, a in runs.items():
                step = max(1, min(len(a), 1 << 22))
                arr = g.create_array(name, shape=(len(a),), dtype=a.dtype, chunks=(step,), compressors=_RUNS_CODEC)
                for lo in range(0, len(a), step):
                    arr[lo:lo + step] = np.asarray(a[lo:lo + step])
        root.attrs.update({"runs_done": int(result.runs_done), "seconds": float(result.seconds),
                           "grid": [*grid.bounds, grid.cell], "crs": grid.crs, **(attrs or {})})
        _write_manifest(tmp)


def iter_chunks(paths, grid, groups: bool = False):
    """Chunk by chunk, in the order given: (Σ log1p(−R) grid, Σ R grid, per-flight table, attrs),
    and with ``groups`` the replicate grids ``group_ir`` (G × nrows × ncols) as a fifth item
    (a store without them raises ``ValueError`` naming it).

    The per-flight table of a chunk is sorted by ``flight_id``; a flight id that repeats, or
    chunks whose flight ranges overlap, raise ``ValueError`` (naming the store).  Each store is
    checked against its manifest when it is reached (:func:`open_store`): a damaged one raises
    :class:`StoreIntegrityError`.  Only one chunk is in memory at a time.
    """
    last = None
    for p in paths:
        root = open_store(p)
        if list(root.attrs["grid"]) != [*grid.bounds, grid.cell]:
            raise ValueError(f"{p}: chunk grid {root.attrs['grid']} differs from the analysis grid")
        if root.attrs.get("crs") != grid.crs:
            raise ValueError(f"{p}: chunk CRS {root.attrs.get('crs')} differs from the analysis CRS {grid.crs} "
                             "(remove the store and rerun to recompute it)")
        extra = sorted(set(member_names(root)[0]) - set(PER_FLIGHT) - {"log1m_ir", "sum_ir", "fn", "group_ir"})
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
        if not groups:
            yield root["log1m_ir"][:], root["sum_ir"][:], table, dict(root.attrs)
            continue
        if "group_ir" not in root:
            raise ValueError(f"{p}: the store has no replicate grids (group_ir): it was written by an older uastpr; "
                             "remove it and rerun snakemake to recompute it")
        yield root["log1m_ir"][:], root["sum_ir"][:], table, dict(root.attrs), root["group_ir"][:]


class ChunkSums:
    """The running sums of a reduction over chunk stores (:func:`iter_chunks`), chunk by chunk in
    chunk order, so that memory holds the grids and one chunk whatever the number of flights:
    the product form's Σ log(1 − IR) and the sum form's grids, the replicate grids (G × grid),
    the flights' sums (:class:`uastpr.risk.indicators.FlightSums`), the chunks' kinds and
    estimators (``simulation.estimator`` of a Blom chunk, ``simulation.path_estimator`` of a
    path store; an older store's: histogram), the runs and the kernel's seconds."""

    def __init__(self, shape, ua_names):
        self.log_sum = np.zeros(shape)
        self.sum_ir = np.zeros(shape)
        self.group_ir = None
        self.kinds, self.estimators = set(), set()
        self.flights = FlightSums()
        self.runs_done, self.kernel_seconds = 0, 0.0
        self.ua_names = list(ua_names)

    def add(self, log1m, lin, table: pd.DataFrame, attrs: dict, groups) -> pd.DataFrame:
        """Add one chunk; returns its per-flight table with ``ua_name`` and ``cgrfh`` added."""
        self.log_sum += log1m
        self.sum_ir += lin
        if self.group_ir is None:
            self.group_ir = groups
        else:
            self.group_ir += groups
        self.kinds.add(attrs.get("kind"))
        self.estimators.add(attrs.get("estimator", "histogram"))
        table["ua_name"] = pd.Categorical.from_codes(table["ua_type"].to_numpy(), categories=self.ua_names)
        table["cgrfh"] = table["cgrf"] / (table["duration_s"] / 3600.0)
        self.flights.add(table)
        self.runs_done += int(attrs["runs_done"])
        self.kernel_seconds += float(attrs["seconds"])
        return table

    @property
    def ir(self) -> np.ndarray:
        """The annual IR grid (product form), 1 − exp(Σ log(1 − IR))."""
        return -np.expm1(self.log_sum)

    @property
    def estimator(self) -> str:
        """The estimator whose contour interval :func:`uastpr.risk.indicators.compute` takes: track if
        any store is."""
        return "track" if "track" in self.estimators else "histogram"


def write_ir_dataset(ir, sum_ir, grid, path, attrs: dict) -> None:
    """The annual IR as an xarray Dataset in Zarr with CF attributes (the grid's CRS as its grid mapping)."""
    import xarray as xr
    from pyproj import CRS as PCRS

    crs = PCRS.from_user_input(grid.crs)
    ds = xr.Dataset(
        {
            "individual_risk": (("y", "x"), ir, {
                "long_name": "annual individual risk", "units": "1 / year", "grid_mapping": "spatial_ref",
                "description": "probability per year that an unprotected person permanently at the location is "
                               "killed by a UAS ground crash, 1 - prod_i (1 - R_I^i)"}),
            "individual_risk_sum": (("y", "x"), sum_ir, {
                "long_name": "sum over flights of per-flight individual risk", "units": "1 / year",
                "grid_mapping": "spatial_ref"}),
            "spatial_ref": ((), 0, {**crs.to_cf(), "crs": grid.crs}),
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
        _write_manifest(tmp)
