"""Damaged Zarr stores stop the reading job, naming the store, the array and the chunk.

Zarr reads a chunk file that is not there as its fill value, so without the manifest a deleted
chunk of ``cgrf`` or ``log1m_ir`` reads as zero risk and the reduction succeeds.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from conftest import REPO, snakemake
from uastpr.physics.grid import Grid
from uastpr.risk import store
from uastpr.risk.simulate import ChunkResult

QUICK = REPO / "config" / "quick.yaml"
C = store.GRID_CHUNK
N = 12 * C // 5   # 2.4 C cells a side: 3 x 3 grid chunks
GRID = Grid(0.0, 0.0, 5.0 * N, 5.0 * N, 5.0)


def _result(n=50, ids=None) -> ChunkResult:
    """A synthetic chunk: risk in grid tiles (0, 0) and (1, 1) only, so the other tiles are not written."""
    r = np.random.default_rng(5)
    log1m = np.zeros(GRID.shape)
    log1m[10:200, 20:100] = -r.uniform(1e-9, 1e-7, (190, 80))
    log1m[C + 44:C + 144, C + 44:C + 244] = -r.uniform(1e-9, 1e-7, (100, 200))
    return ChunkResult(flight_id=np.arange(n) if ids is None else ids, weight=np.ones(n),
                       duration_s=r.uniform(60, 600, n), p_crash=r.uniform(1e-6, 1e-4, n),
                       n_runs=np.full(n, 40), n_outside=np.zeros(n, dtype=np.int64), sum_pf=r.uniform(0, 40, n),
                       cgrf=r.uniform(1e-9, 1e-7, n), cgrf_var=r.uniform(1e-20, 1e-18, n),
                       fn=r.uniform(0, 1e-7, (n, 3)), log1m_ir=log1m, sum_ir=-log1m, runs_done=40 * n, seconds=1.5)


@pytest.fixture
def chunk(tmp_path):
    p = tmp_path / "chunk_0.zarr"
    store.write_chunk(_result(), p, GRID, extra={"ua_type": np.zeros(50, dtype=np.int8)}, attrs={"chunk": 0})
    return p


def _raises(p, node, key):
    """The reduction's reader stops on ``p`` with a StoreIntegrityError naming store, array and chunk."""
    with pytest.raises(store.StoreIntegrityError) as info:
        list(store.iter_chunks([p], GRID))
    msg = str(info.value)
    assert str(p) in msg and f"'{node}'" in msg and f"'{key}'" in msg, msg
    assert f"Remove {p} and rerun snakemake" in msg
    assert (node, key) in [(n, k) for n, _, k, _ in info.value.problems]
    assert isinstance(info.value, ValueError)
    return info.value


def test_intact_store_reads_back_and_its_manifest_lists_every_file(chunk):
    (chunk / ".snakemake_timestamp").touch()         # Snakemake's mark on a finished directory() output
    manifest = store.verify_store(chunk)
    assert manifest["format"] == "uastpr-zarr-manifest" and manifest["version"] == 1
    nodes = manifest["nodes"]
    assert nodes["/"]["node_type"] == "group" and set(nodes["/"]["files"]) == {"zarr.json"}
    assert set(nodes["log1m_ir"]["files"]) == {"zarr.json", "c/0/0", "c/1/1"}   # the empty tiles are not written
    assert set(nodes["cgrf"]["files"]) == {"zarr.json", "c/0"}
    assert "c/0" not in nodes["n_outside"]["files"]                            # all zero: not written either
    files = sum(len(v["files"]) for v in nodes.values())
    assert files == sum(1 for f in chunk.rglob("*") if f.is_file()) - 2     # all but the manifest and timestamp
    meta = nodes["cgrf"]["files"]["c/0"]
    assert meta["size"] == (chunk / "cgrf/c/0").stat().st_size and len(meta["sha256"]) == 64
    (log1m, _, table, attrs), = store.iter_chunks([chunk], GRID)
    res = _result()
    np.testing.assert_array_equal(log1m, res.log1m_ir)
    np.testing.assert_array_equal(table["cgrf"], res.cgrf)
    assert attrs["chunk"] == 0 and attrs["runs_done"] == 2000
    assert store.member_names(store.open_store(chunk))[0] == sorted([*store.PER_FLIGHT, "fn", "log1m_ir",
                                                                     "sum_ir", "ua_type"])


def test_deleted_per_flight_chunk_stops_the_reduction(chunk):
    (chunk / "cgrf/c/0").unlink()
    err = _raises(chunk, "cgrf", "c/0")
    assert "missing" in str(err)


def test_deleted_grid_tile_stops_the_reduction(chunk):
    (chunk / "log1m_ir/c/1/1").unlink()
    _raises(chunk, "log1m_ir", "c/1/1")


def test_altered_chunk_bytes_stop_the_reduction(chunk):
    f = chunk / "sum_ir/c/0/0"
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF                     # same size, one byte changed
    f.write_bytes(bytes(data))
    err = _raises(chunk, "sum_ir", "c/0/0")
    assert "SHA-256" in str(err)


def test_truncated_chunk_stops_the_reduction(chunk):
    f = chunk / "flight_id/c/0"
    f.write_bytes(f.read_bytes()[:7])
    err = _raises(chunk, "flight_id", "c/0")
    assert "truncated" in str(err)


def test_altered_metadata_stops_the_reduction(chunk):
    meta = json.loads((chunk / "cgrf/zarr.json").read_text())
    meta["fill_value"] = 1.0
    (chunk / "cgrf/zarr.json").write_text(json.dumps(meta))
    _raises(chunk, "cgrf", "zarr.json")


def test_stray_chunk_stops_the_reduction(chunk):
    (chunk / "log1m_ir/c/2").mkdir()                # row 2 of tiles was all zero: nothing written
    shutil.copy(chunk / "log1m_ir/c/0/0", chunk / "log1m_ir/c/2/2")
    err = _raises(chunk, "log1m_ir", "c/2/2")
    assert "not in the manifest" in str(err)


def test_missing_manifest_stops_the_reduction(chunk):
    (chunk / "manifest.json").unlink()              # an older uastpr's store, or a writer that did not finish
    with pytest.raises(store.StoreIntegrityError, match="no manifest.json") as info:
        list(store.iter_chunks([chunk], GRID))
    assert str(chunk) in str(info.value) and f"Remove {chunk} and rerun snakemake" in str(info.value)


def test_chunk_that_does_not_decode_names_store_array_and_chunk(chunk):
    """A chunk whose bytes match the manifest but fail in the codec (here: truncated, then re-listed)."""
    f = chunk / "log1m_ir/c/1/1"
    f.write_bytes(f.read_bytes()[:100])
    store._write_manifest(chunk)
    with pytest.raises(store.StoreIntegrityError, match="cannot be decoded") as info:
        list(store.iter_chunks([chunk], GRID))
    msg = str(info.value)
    assert str(chunk) in msg and "'log1m_ir'" in msg and "'c/1/1'" in msg, msg
    assert store.open_store(chunk)["sum_ir"][:5, :5].shape == (5, 5)   # the other arrays still read


def test_runs_group_of_a_he_store_is_verified(tmp_path):
    """The He reuse jobs read ``runs`` through open_store: its chunks are in the manifest too."""
    p = tmp_path / "sim.zarr"
    runs = {"run_path": np.repeat(np.arange(50, dtype=np.int32), 40), "run_cell": np.arange(2000),
            "run_energy_j": np.linspace(1.0, 300.0, 2000)}
    store.write_chunk(_result(), p, GRID, runs=runs)
    root = store.open_store(p)
    np.testing.assert_array_equal(root["runs"]["run_cell"][:], runs["run_cell"])
    assert store.verify_store(p)["nodes"]["runs"]["node_type"] == "group"
    (p / "runs/run_energy_j/c/0").unlink()
    with pytest.raises(store.StoreIntegrityError) as info:
        store.open_store(p)
    assert str(p) in str(info.value) and "'runs/run_energy_j'" in str(info.value) and "'c/0'" in str(info.value)


def test_ir_dataset_has_a_manifest(tmp_path):
    p = tmp_path / "ir.zarr"
    ir = -np.expm1(_result().log1m_ir)
    store.write_ir_dataset(ir, ir, GRID, p, {"label": "t"})
    np.testing.assert_array_equal(store.open_store(p)["individual_risk"][:], ir)
    tile = sorted((p / "individual_risk/c").rglob("*"))[-1]
    key = tile.relative_to(p / "individual_risk").as_posix()
    tile.unlink()
    with pytest.raises(store.StoreIntegrityError, match=f"array 'individual_risk', chunk '{key}'"):
        store.open_store(p)


@pytest.mark.slow
def test_deleted_chunk_fails_the_rerun_reduction_and_leaves_nothing_trusted(tmp_path):
    """config/quick.yaml: a deleted cgrf chunk of chunk 0 fails ``-R reduce_blom`` and leaves no indicators."""
    args = ("--cores", "2", "--configfile", str(QUICK), "-d", str(tmp_path))
    snakemake(*args, "blom2021")
    res = tmp_path / "results/quick/blom2021"
    outputs = [res / f for f in ("ir.tif", "ir.zarr", "flight_risk.parquet", "indicators.json", "ir_contours.gpkg")]
    assert all(p.exists() for p in outputs)
    (res / "sim/chunk_0.zarr/cgrf/c/0").unlink()
    proc = snakemake(*args, "-R", "reduce_blom", "blom2021", check=False)
    assert proc.returncode != 0
    log = (tmp_path / "logs/reduce_blom/quick.log").read_text()
    for text in (log, proc.stdout + proc.stderr):
        assert "StoreIntegrityError" in text
        assert "results/quick/blom2021/sim/chunk_0.zarr" in text and "array 'cgrf', chunk 'c/0'" in text, text
    # Snakemake removed the failed job's outputs (the old ones too): nothing is left to trust
    assert [p.name for p in outputs if p.exists()] == []
    plan = snakemake("-n", *args[2:], "blom2021")
    assert "reduce_blom" in plan.stdout + plan.stderr


# ---------------------------------------------------------------- stores that know what made them


def _stamped(tmp_path, cfg, name="chunk_0.zarr"):
    p = tmp_path / name
    token = store.set_job_config(cfg)
    try:
        store.write_chunk(_result(), p, GRID, extra={"ua_type": np.zeros(50, dtype=np.int8)},
                          attrs={"chunk": 0, "kind": "blom2021"})
    finally:
        store.reset_job_config(token)
    return p


CFG = {"seed": 7, "model": {"failure_rate_per_h": 3.42e-4, "shelter": 0.9}, "ua_types": [{"name": "small"}]}


def test_a_store_records_its_config_seed_and_kernel_version(tmp_path):
    from uastpr.risk.simulate import KERNEL_VERSION

    p = _stamped(tmp_path, CFG)
    made = store.store_attrs(p)["provenance"]
    assert made["config"] == CFG and made["seed"] == 7 and made["kernel_version"] == KERNEL_VERSION
    assert len(made["config_sha256"]) == 64
    store.check_provenance(p, CFG)  # the same config: accepted
    store.verify_store(p)           # and the provenance is under the manifest


@pytest.mark.parametrize("change, line", [
    ({"model": {"failure_rate_per_h": 1e-3, "shelter": 0.9}},
     "config key 'model.failure_rate_per_h': store 0.000342, this run 0.001"),
    ({"seed": 8}, "seed: store 7, this run 8"),
    ({"ua_types": [{"name": "large"}]}, "config key 'ua_types[0].name': store 'small', this run 'large'"),
])
def test_a_store_of_another_config_or_seed_is_refused_naming_store_key_and_values(tmp_path, change, line):
    p = _stamped(tmp_path, CFG)
    with pytest.raises(store.StoreProvenanceError) as info:
        store.check_provenance(p, {**CFG, **change})
    msg = str(info.value)
    assert msg.startswith(f"{p}: the store was made by another run") and line in msg, msg
    assert f"Remove {p} and rerun snakemake" in msg


def test_a_store_of_another_kernel_version_is_refused(tmp_path, monkeypatch):
    from uastpr.risk import simulate

    p = _stamped(tmp_path, CFG)
    monkeypatch.setattr(simulate, "KERNEL_VERSION", "1999.01-1")
    with pytest.raises(store.StoreProvenanceError, match=r"kernel version: store '.+', this code '1999.01-1'"):
        store.check_provenance(p, CFG)


def test_a_store_that_records_nothing_is_refused(chunk):
    with pytest.raises(store.StoreProvenanceError, match="does not record the configuration, seed and kernel"):
        store.check_provenance(chunk, CFG)


def test_a_rule_that_reads_stores_must_say_what_it_expects(tmp_path):
    from uastpr.stages import check_input_stores

    p = _stamped(tmp_path, CFG)
    check_input_stores("reduce_blom", {"chunks": [str(p)], "population": "x.tif"}, CFG)
    with pytest.raises(RuntimeError, match="gives no store_cfg param"):
        check_input_stores("reduce_blom", {"chunks": [str(p)]}, None)
    with pytest.raises(store.StoreProvenanceError):
        check_input_stores("reduce_blom", {"chunks": [str(p)]}, {**CFG, "seed": 1})


def _restamp(path, **changes):
    """Change the provenance a store records and rewrite its manifest (as another version of the
    code would have written it)."""
    meta = json.loads((path / "zarr.json").read_text())
    meta["attributes"]["provenance"].update(changes)
    (path / "zarr.json").write_text(json.dumps(meta))
    (path / store.MANIFEST).unlink()
    store._write_manifest(path)


INDICATORS = "results/quick/blom2021/indicators.json"


@pytest.mark.slow
def test_a_chunk_store_of_another_config_seed_or_kernel_fails_the_rerun_reduction(tmp_path):
    """config/quick.yaml with 3,000 Blom flights in three chunks (the checks do not depend on the
    count): chunk 0 replaced by the chunk of another failure rate, chunk 1 by that of another
    seed, chunk 2 restamped by another kernel version: each fails ``reduce_blom`` naming the
    store and what differs, and leaves no indicators."""
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    small = tmp_path / "small.yaml"
    small.write_text("demand:\n  blom:\n    n_flights: 3000\nsimulation:\n  chunk_size_flights: 1000\n")
    snakemake("--cores", "2", "--configfile", str(QUICK), str(small), "-d", str(a), INDICATORS)
    for wd, overlay in ((b, "model:\n  failure_rate_per_h: 0.001\n"), (c, "seed: 1\n")):
        (tmp_path / f"{wd.name}.yaml").write_text(overlay)
        snakemake("--cores", "2", "--configfile", str(QUICK), str(small), str(tmp_path / f"{wd.name}.yaml"), "-d",
                  str(wd), "results/quick/blom2021/sim/chunk_0.zarr", "results/quick/blom2021/sim/chunk_1.zarr")
    sim = "results/quick/blom2021/sim"
    indicators = a / INDICATORS
    cases = [(b / sim / "chunk_0.zarr", "chunk_0.zarr", "config key 'model.failure_rate_per_h': store 0.001, this "
              "run 0.000342"),
             (c / sim / "chunk_1.zarr", "chunk_1.zarr", "seed: store 1, this run 20210526"),
             (None, "chunk_2.zarr", "kernel version: store '1999.01-1', this code")]
    for source, name, line in cases:
        good = tmp_path / f"good_{name}"
        shutil.copytree(a / sim / name, good)
        shutil.rmtree(a / sim / name)
        if source is None:
            shutil.copytree(good, a / sim / name)
            _restamp(a / sim / name, kernel_version="1999.01-1")
        else:
            shutil.copytree(source, a / sim / name)
        # the target before -R, which would take it as one more rule to force
        proc = snakemake("--cores", "1", "--configfile", str(QUICK), str(small), "-d", str(a), INDICATORS, "-R",
                         "reduce_blom", check=False)
        out = proc.stdout + proc.stderr
        assert proc.returncode != 0, out
        assert "StoreProvenanceError" in out and f"{sim}/{name}: the store was made by another run" in out, out
        assert line in out, out
        assert "simulate_blom_chunk" not in out  # refused as it is, not silently recomputed
        assert not indicators.exists()
        shutil.rmtree(a / sim / name)
        shutil.copytree(good, a / sim / name)
    snakemake("--cores", "2", "--configfile", str(QUICK), str(small), "-d", str(a), INDICATORS, "-R", "reduce_blom")
    assert indicators.exists()
