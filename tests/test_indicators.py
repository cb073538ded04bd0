"""Indicators, chunk stores and the reduction against hand computations on small tables.

Weights other than 1 (He paths), durations other than an hour and probabilities far from 0
make every factor of the estimators (docs/model.md §6) visible: w² in the standard errors,
T² in the CGRfh error, the product form of R_FN, the strict and inclusive bounds of the
contours and the service disc.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from uastpr.physics.grid import Grid
from uastpr.risk import store
from uastpr.risk.indicators import CGRFH_THRESHOLD, FlightSums, compute
from uastpr.risk.intervals import jackknife

GRID = Grid(0.0, 0.0, 100.0, 60.0, 5.0)  # 20 columns, 12 rows
HUB = (52.5, 32.5)                       # a cell centre


def _table():
    return pd.DataFrame({
        "weight": [1.0, 250.0, 40.0],
        "duration_s": [900.0, 1800.0, 5400.0],
        "cgrf": [2e-9, 5e-8, 3e-7],
        "cgrf_var": [1e-19, 4e-17, 9e-16],
        "n_runs": [900, 1800, 5400],
        "n_outside": [0, 3, 9],
        "fn_ge_1": [0.1, 0.002, 0.3],
        "fn_ge_2": [0.01, 0.0, 0.05],
    })


def test_annual_cgr_cgrfh_and_their_errors_by_hand():
    t = _table()
    w, T, cgrf, var = (t[c].to_numpy() for c in ("weight", "duration_s", "cgrf", "cgrf_var"))
    h = T / 3600.0
    res = compute(np.zeros(GRID.shape), t, np.ones(GRID.shape), GRID, HUB, 20.0)
    cgr = float(np.sum(w * cgrf))
    se = math.sqrt(float(np.sum(w * w * var)))
    assert res["n_flights"] == pytest.approx(291.0, rel=1e-15, abs=0) and res["n_paths"] == 3
    assert res["annual_cgr"] == pytest.approx(cgr, rel=1e-14, abs=0)
    assert res["annual_cgr_se"] == pytest.approx(se, rel=1e-14, abs=0)
    np.testing.assert_allclose(res["annual_cgr_ci95"], [cgr - 1.96 * se, cgr + 1.96 * se], rtol=1e-14)
    fh = cgrf / h
    mean = float(np.sum(w * fh) / w.sum())
    se_fh = math.sqrt(float(np.sum(w * w * var / h ** 2))) / w.sum()
    assert res["cgrfh_mean"] == pytest.approx(mean, rel=1e-14, abs=0)
    np.testing.assert_allclose(res["cgrfh_mean_ci95"], [mean - 1.96 * se_fh, mean + 1.96 * se_fh], rtol=1e-14)
    assert res["cgrfh_max"] == pytest.approx(fh.max(), rel=1e-15, abs=0)
    above = fh > CGRFH_THRESHOLD
    assert res["cgrfh_share_above_1e-6"] == pytest.approx(w[above].sum() / w.sum(), rel=1e-15, abs=0)
    assert res["flight_hours"] == pytest.approx(float(np.sum(w * h)), rel=1e-15, abs=0)
    assert res["runs_outside_raster_share"] == pytest.approx(12 / 8100, rel=1e-15, abs=0)
    # the FN limit line C/n^α summed over n: C ζ(2) = 10⁻³ π²/6 (Blom Eq. (3.5)), unrounded
    assert res["annual_cgr_threshold"] == pytest.approx(1e-3 * math.pi ** 2 / 6, rel=1e-15, abs=0)
    assert res["annual_cgr_ratio_to_threshold"] == pytest.approx(cgr / (1e-3 * math.pi ** 2 / 6), rel=1e-14, abs=0)


def test_fn_curve_is_the_weighted_product_form():
    t = _table()
    w = t["weight"].to_numpy()
    res = compute(np.zeros(GRID.shape), t, np.ones(GRID.shape), GRID, HUB, 20.0)
    for n, col in ((1, "fn_ge_1"), (2, "fn_ge_2")):
        p = t[col].to_numpy()
        want = 1.0 - np.prod((1.0 - p) ** w)
        assert res["fn"][n - 1] == {"n": n, "r_fn": pytest.approx(want, rel=1e-12, abs=0)}
    assert res["fn_sum_linear"] == pytest.approx(float(np.sum(w[:, None] * t[["fn_ge_1", "fn_ge_2"]].to_numpy())),
                                                 rel=1e-14, abs=0)
    sums = FlightSums()  # chunk by chunk, the same curve
    sums.add(t.iloc[:2])
    sums.add(t.iloc[2:])
    chunked = compute(np.zeros(GRID.shape), sums, np.ones(GRID.shape), GRID, HUB, 20.0)
    for a, b in zip(chunked["fn"], res["fn"]):
        assert a["r_fn"] == pytest.approx(b["r_fn"], rel=1e-14, abs=0)


def test_contours_count_cells_strictly_above_a_level_and_the_disc_inclusively():
    """IR exactly at a level is not above it; a cell centre exactly at the service radius is in
    the disc (docs/model.md §6.5)."""
    ir = np.zeros(GRID.shape)
    pop = np.zeros(GRID.shape)
    r0, c0 = 5, 10                    # the hub's cell: centre (52.5, 32.5)
    ir[r0, c0] = 1e-6                 # exactly the lowest level: not above it
    ir[r0, c0 + 2] = 2e-6             # 10 m east: on the 10 m service radius
    ir[r0 + 1, c0 + 3] = 5e-5         # outside the disc
    pop[r0, c0], pop[r0, c0 + 2], pop[r0 + 1, c0 + 3] = 7.0, 3.0, 11.0
    res = compute(ir, _table(), pop, GRID, HUB, 10.0)
    # cells with centre within 10 m: lattice points i² + j² <= 4 → 13 cells
    assert res["service_area_km2"] == pytest.approx(13 * 25.0 / 1e6, rel=1e-15, abs=0)
    assert res["residents_in_service_area"] == 10.0
    lvl6, lvl5, lvl4 = res["contours"]
    assert lvl6["area_km2"] == pytest.approx(2 * 25.0 / 1e6, rel=1e-15, abs=0) and lvl6["residents"] == 14.0
    assert lvl6["area_share"] == pytest.approx(1 / 13, rel=1e-15, abs=0)
    assert lvl6["residents_share"] == pytest.approx(3 / 10, rel=1e-15, abs=0)
    assert lvl5["area_km2"] == pytest.approx(25.0 / 1e6, rel=1e-15, abs=0) and lvl5["area_share"] == 0.0
    assert lvl4["area_km2"] == 0.0
    # the low levels count every cell above them, the 1e-6 cell included
    l8, l7 = res["contours_low"]
    assert (l8["level"], l7["level"]) == (1e-8, 1e-7)
    assert l8["area_km2"] == l7["area_km2"] == pytest.approx(3 * 25.0 / 1e6, rel=1e-15, abs=0)
    assert l8["residents"] == 21.0 and l7["residents_share"] == pytest.approx(1.0, rel=1e-15, abs=0)
    assert res["ir_max"] == 5e-5 and res["ir_max_xy"] == [67.5, 27.5]
    assert res["ir_max_distance_from_hub_m"] == pytest.approx(math.hypot(15.0, 5.0), rel=1e-15, abs=0)


class _Chunk:
    """The fields of a ChunkResult that store.write_chunk reads."""

    def __init__(self, ids, fn_max=3, seed=0):
        r = np.random.default_rng(seed)
        n = len(ids)
        self.flight_id = np.asarray(ids, dtype=np.int64)
        self.weight = r.uniform(1, 5, n)
        self.duration_s = r.uniform(300, 900, n)
        self.p_crash = r.uniform(1e-5, 1e-4, n)
        self.n_runs = np.ceil(self.duration_s).astype(np.int64)
        self.n_outside = np.zeros(n, dtype=np.int64)
        self.sum_pf = r.uniform(1, 9, n)
        self.cgrf = r.uniform(1e-9, 1e-7, n)
        self.cgrf_var = r.uniform(1e-20, 1e-18, n)
        self.fn = np.sort(r.uniform(0, 1e-6, (n, fn_max)), axis=1)[:, ::-1].copy()
        self.log1m_ir = -r.uniform(0, 1e-5, GRID.shape)
        self.sum_ir = -self.log1m_ir
        self.group_ir = np.moveaxis(r.dirichlet(np.ones(10), size=GRID.shape), -1, 0) * self.sum_ir  # 10 replicates
        self.runs_done = int(self.n_runs.sum())
        self.seconds = 0.5


def test_chunk_tables_name_fn_columns_from_one(tmp_path):
    chunk = _Chunk([4, 2, 9])
    store.write_chunk(chunk, tmp_path / "c.zarr", GRID)
    (log1m, lin, table, attrs), = list(store.iter_chunks([tmp_path / "c.zarr"], GRID))
    assert [c for c in table.columns if c.startswith("fn_")] == ["fn_ge_1", "fn_ge_2", "fn_ge_3"]
    order = np.argsort(chunk.flight_id)
    np.testing.assert_array_equal(table["flight_id"], [2, 4, 9])
    np.testing.assert_array_equal(table["fn_ge_1"], chunk.fn[order, 0])
    np.testing.assert_array_equal(table["fn_ge_3"], chunk.fn[order, 2])
    np.testing.assert_array_equal(log1m, chunk.log1m_ir)
    np.testing.assert_array_equal(lin, chunk.sum_ir)
    assert attrs["runs_done"] == chunk.runs_done


def test_chunks_sharing_one_flight_are_refused(tmp_path):
    store.write_chunk(_Chunk(range(0, 20)), tmp_path / "a.zarr", GRID)
    store.write_chunk(_Chunk(range(19, 30), seed=1), tmp_path / "b.zarr", GRID)
    store.write_chunk(_Chunk(range(20, 30), seed=1), tmp_path / "c.zarr", GRID)
    assert len(list(store.iter_chunks([tmp_path / "a.zarr", tmp_path / "c.zarr"], GRID))) == 2
    with pytest.raises(ValueError, match="overlap"):
        list(store.iter_chunks([tmp_path / "a.zarr", tmp_path / "b.zarr"], GRID))


def test_reduction_of_chunks_by_hand(tmp_path):
    """reduce_simulation: IR = −expm1(Σ chunks' log1m_ir), the IR-sum layer Σ chunks' sum_ir,
    the table's cgrfh = CGRf / (T / 3600 s), and the indicators of the concatenated table."""
    from uastpr.io import read_json, read_raster, write_raster
    from uastpr.stages.indicators import reduce_simulation

    chunks = [_Chunk(range(0, 5), seed=3), _Chunk(range(5, 12), seed=4), _Chunk(range(12, 14), seed=5)]
    paths = []
    for k, c in enumerate(chunks):
        paths.append(tmp_path / f"c{k}.zarr")
        store.write_chunk(c, paths[-1], GRID, extra={"ua_type": np.zeros(c.flight_id.size, dtype=np.int8)})
    pop = np.full(GRID.shape, 2.0)
    write_raster(tmp_path / "pop.tif", pop, GRID, units="persons per cell", description="test")
    out = {k: tmp_path / f for k, f in (("ir_tif", "ir.tif"), ("ir_zarr", "ir.zarr"), ("table", "t.parquet"),
                                        ("indicators", "ind.json"), ("contours", "c.gpkg"))}
    cfg = {"seed": 1, "scenario": {"hub_xy": list(HUB)}, "ua_types": [{"name": "small"}]}
    reduce_simulation(paths, tmp_path / "pop.tif", cfg, 20.0, out)
    ir = -np.expm1(sum(c.log1m_ir for c in chunks))
    np.testing.assert_allclose(read_raster(out["ir_tif"])[0], ir, rtol=1e-15, atol=0)
    ds = store.open_store(out["ir_zarr"])
    np.testing.assert_allclose(ds["individual_risk"][:], ir, rtol=1e-15, atol=0)
    np.testing.assert_allclose(ds["individual_risk_sum"][:], sum(c.sum_ir for c in chunks), rtol=1e-15, atol=0)
    table = pd.read_parquet(out["table"])
    cgrf = np.concatenate([c.cgrf for c in chunks])
    T = np.concatenate([c.duration_s for c in chunks])
    np.testing.assert_allclose(table["cgrfh"], cgrf / (T / 3600.0), rtol=1e-15)
    res = read_json(out["indicators"])
    w = np.concatenate([c.weight for c in chunks])
    assert res["annual_cgr"] == pytest.approx(float(np.sum(w * cgrf)), rel=1e-13, abs=0)
    assert res["n_runs"] == sum(c.runs_done for c in chunks)
    # the intervals of the IR-grid indicators come from the chunks' replicate grids, summed
    groups = sum(c.group_ir for c in chunks)
    jk = jackknife(lambda x: np.array([x.max()]), groups)
    assert res["ir_max_se"] == pytest.approx(float(jk["se"][0]), rel=1e-12, abs=0)
    assert res["replicates"]["groups"] == 10
