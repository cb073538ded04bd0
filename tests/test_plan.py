"""Risk-aware path planning (uastpr.planning.plan) on synthetic cities."""

from __future__ import annotations

import geopandas as gpd
import matplotlib.image
import numpy as np
import pytest
from scipy.ndimage import gaussian_filter
from skimage.graph import MCP_Geometric

from uastpr import CRS
from uastpr.outputs.figures import paths_by_ratio
from uastpr.physics.grid import Grid
from uastpr.planning import paths_io
from uastpr.planning import plan as P

RATIOS = P.HE_RATIOS  # 0:1, 1:4, 1:1, 4:1, 1:0 — increasing ω_r/ω_l
BG = 100.0  # persons/km², background of the disc city
DISC = 20_000.0  # persons/km² in the disc


def persons_per_cell(density_km2: np.ndarray, grid: Grid) -> np.ndarray:
    return density_km2 * grid.cell_area / 1e6


@pytest.fixture(scope="module")
def disc_city():
    """4 km × 3 km at 5 m: a dense disc (r = 400 m) midway between hub and destination."""
    grid = Grid(80000, 440000, 84000, 443000, 5.0)
    xx = grid.x_centres()[None, :]
    yy = grid.y_centres()[:, None]
    inside = np.hypot(xx - 82000, yy - 441500) <= 400
    pop = persons_per_cell(np.where(inside, DISC, BG), grid)
    return pop, grid, (81000.0, 441510.0), np.array([[83000.0, 441490.0]])


@pytest.fixture(scope="module")
def lognormal_city():
    """3 km × 3 km at 5 m: a smooth lognormal density field; 400 random destinations."""
    rng = np.random.default_rng(2022)
    grid = Grid(80000, 440000, 83000, 443000, 5.0)
    field = gaussian_filter(rng.normal(size=grid.shape), 25)
    pop = persons_per_cell(3000.0 * np.exp(1.2 * field / field.std()), grid)
    hub = (81512.3, 441487.9)
    dest = rng.uniform([80005, 440005], [82995, 442995], size=(400, 2))
    return pop, grid, hub, dest


@pytest.fixture(scope="module")
def lognormal_sweep(lognormal_city):
    pop, grid, hub, dest = lognormal_city
    return P.plan_sweep(pop, grid, hub, dest, RATIOS, service_radius_m=1500)


@pytest.fixture(scope="module")
def lognormal_planning(lognormal_city):
    pop, grid, hub, _ = lognormal_city
    density, pgrid = P.aggregate_population(pop, grid, 50.0)
    return density, pgrid, P.reference_density(density, pgrid, hub, 1500)


# --------------------------------------------------------------------------- ratios


def test_parse_ratio_forms():
    assert P.parse_ratio("1:4") == (1.0, 4.0)
    assert P.parse_ratio((4, 1)) == (4.0, 1.0)
    assert P.parse_ratio(" 0.5 : 2 ") == (0.5, 2.0)
    assert P.ratio_label((1, 4.0)) == "1:4"
    assert P.ratio_label("1:0") == "1:0"


@pytest.mark.parametrize("bad", ["-1:4", (1, -2), "0:0", (0, 0), "a:b", "1:2:3", (1, 2, 3), "1:inf"])
def test_parse_ratio_errors_name_the_ratio(bad):
    with pytest.raises(ValueError, match="ratio"):
        P.parse_ratio(bad)


def test_normalised_weights():
    assert sum(P.normalised_weights("1:4")) == pytest.approx(1.0, abs=1e-15)
    assert P.normalised_weights("1:4") == pytest.approx((0.2, 0.8))
    w_r, w_l = P.normalised_weights("1:0")
    assert w_l / w_r == pytest.approx(P.LENGTH_WEIGHT_FLOOR, rel=1e-12)
    assert P.normalised_weights("0:1") == (0.0, 1.0)


# --------------------------------------------------------------------------- planning grid


def test_aggregate_population_block_sums():
    grid = Grid(0, 0, 200, 100, 5.0)
    pop = np.random.default_rng(1).random(grid.shape)
    density, pgrid = P.aggregate_population(pop, grid, 50.0)
    assert pgrid.shape == (2, 4) and pgrid.bounds == grid.bounds
    assert density.sum() * pgrid.cell_area / 1e6 == pytest.approx(pop.sum(), rel=1e-12)
    assert density[1, 2] == pytest.approx(pop[10:20, 20:30].sum() / 2500e-6, rel=1e-12)
    uniform, _ = P.aggregate_population(np.ones(grid.shape), grid, 50.0)
    np.testing.assert_allclose(uniform, 40_000.0)  # 1 person per 25 m² = 40,000 per km²


@pytest.mark.parametrize("cell", [7.5, 30.0, 75.0])
def test_planning_cell_must_divide_the_extent(cell):
    grid = Grid(0, 0, 200, 100, 5.0)
    with pytest.raises(ValueError, match="planning cell"):
        P.aggregate_population(np.ones(grid.shape), grid, cell)


def test_reference_density_is_the_service_area_mean():
    pgrid = Grid(0, 0, 500, 500, 50.0)
    density = np.zeros(pgrid.shape)
    density[:, :5] = 1000.0  # west half populated
    centre = (250.0, 250.0)
    inside = pgrid.distance_from(*centre) <= 120
    assert P.reference_density(density, pgrid, centre, 120) == pytest.approx(density[inside].mean())
    assert P.reference_density(density, pgrid, centre) == pytest.approx(500.0)
    with pytest.raises(ValueError, match="no population"):
        P.reference_density(np.zeros(pgrid.shape), pgrid, centre, 120)
    skewed = np.zeros(pgrid.shape)
    skewed[:, :3] = 1000.0  # 30 % of the cells: the mean is 300, the median 0
    assert P.reference_density(skewed, pgrid, centre) == pytest.approx(300.0, rel=1e-12)


def test_cost_raster_is_the_normalised_weights_closed_form():
    """c = w_r rho / rho_ref + w_l per metre, w_r + w_l = 1: 1:4 over twice the reference
    density costs 0.2 * 2 + 0.8 = 1.2, over an empty cell 0.8."""
    density = np.array([[0.0, 500.0], [1000.0, 2500.0]])
    np.testing.assert_allclose(P.cost_raster(density, "1:4", 500.0), [[0.8, 1.0], [1.2, 1.8]], rtol=1e-12)
    np.testing.assert_allclose(P.cost_raster(density, "0:1", 500.0), 1.0)


def test_paths_do_not_depend_on_the_population_scale(lognormal_city):
    """The normalisation by ρ_ref makes a ratio mean the same for any total population."""
    pop, grid, hub, dest = lognormal_city
    a = P.plan_sweep(pop, grid, hub, dest[:50], ["1:1"], service_radius_m=1500)["1:1"]
    b = P.plan_sweep(pop * 37.0, grid, hub, dest[:50], ["1:1"], service_radius_m=1500)["1:1"]
    np.testing.assert_array_equal(a.coords()[1], b.coords()[1])
    np.testing.assert_allclose(b.risk_integral, 37.0 * a.risk_integral, rtol=1e-12)


# --------------------------------------------------------------------------- integrals and search


def test_line_integrals_match_fine_sampling(lognormal_planning):
    density, pgrid, _ = lognormal_planning
    rng = np.random.default_rng(5)
    lo, hi = [pgrid.xmin + 1, pgrid.ymin + 1], [pgrid.xmax - 1, pgrid.ymax - 1]
    xy = rng.uniform(lo, hi, size=(30, 2))
    offsets = np.array([0, 2, 5, 9, 10, 30])  # ragged, including a single point
    got = P.line_integrals(offsets, xy, density, pgrid)
    for i in range(len(offsets) - 1):
        pts = xy[offsets[i] : offsets[i + 1]]
        ref = 0.0
        for a, b in zip(pts[:-1], pts[1:]):
            t = (np.arange(200_000) + 0.5) / 200_000
            r, c = pgrid.rowcol(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
            ref += density[r, c].mean() * np.hypot(*(b - a))
        assert got[i] == pytest.approx(ref, rel=1e-4, abs=1e-9)


def test_search_cost_is_the_line_integral_and_bulk_equals_traceback(lognormal_planning, lognormal_city):
    density, pgrid, rho_ref = lognormal_planning
    hub = lognormal_city[2]
    cost = P.cost_raster(density, "1:1", rho_ref)
    hub_rc = tuple(int(v) for v in pgrid.rowcol(*hub))
    cells = np.random.default_rng(3).choice(density.size, size=300, replace=False)
    offsets, chains = P.cell_paths(cost, hub_rc, cells, pgrid.cell)
    mcp = MCP_Geometric(cost, fully_connected=True, sampling=(pgrid.cell, pgrid.cell))
    cumulative, _ = mcp.find_costs(starts=[hub_rc])
    for i in range(0, len(cells), 7):
        expected = [r * pgrid.ncols + c for r, c in mcp.traceback(np.unravel_index(cells[i], pgrid.shape))]
        np.testing.assert_array_equal(chains[offsets[i] : offsets[i + 1]], expected)
    row, col = np.divmod(chains, pgrid.ncols)
    centres = np.stack([pgrid.x_centres()[col], pgrid.y_centres()[row]], axis=1)
    np.testing.assert_allclose(P.line_integrals(offsets, centres, cost, pgrid), cumulative.ravel()[cells],
                               rtol=1e-12)


def test_waypoints_and_simplification_keep_the_cost(lognormal_planning, lognormal_city):
    """Dropping straight-run points keeps the polyline; Douglas–Peucker moves cost ≤ 1 %."""
    density, pgrid, rho_ref = lognormal_planning
    hub = lognormal_city[2]
    hub_rc = tuple(int(v) for v in pgrid.rowcol(*hub))
    ends = np.random.default_rng(4).choice(density.size, size=400, replace=False)
    for ratio in ["1:4", "1:1", "1:0"]:
        cost = P.cost_raster(density, ratio, rho_ref)
        offsets, chains = P.cell_paths(cost, hub_rc, ends, pgrid.cell)
        row, col = np.divmod(chains, pgrid.ncols)
        raster = np.stack([pgrid.x_centres()[col], pgrid.y_centres()[row]], axis=1)
        raster[offsets[:-1]] = hub  # the polyline starts at the hub point
        raster_cost = P.line_integrals(offsets, raster, cost, pgrid)
        w_off, w_xy = P._waypoints(offsets, chains, pgrid, hub)
        np.testing.assert_allclose(P.line_integrals(w_off, w_xy, cost, pgrid), raster_cost, rtol=1e-12)
        assert np.diff(w_off).sum() < 0.6 * np.diff(offsets).sum()
        s_off, s_xy = P._simplify(w_off, w_xy, cost, pgrid, 25.0, 0.01)
        change = np.abs(P.line_integrals(s_off, s_xy, cost, pgrid) / raster_cost - 1)
        assert change.max() <= 0.01
        assert np.all(np.diff(s_off) <= np.diff(w_off))
        np.testing.assert_array_equal(s_xy[s_off[:-1]], w_xy[w_off[:-1]])
        np.testing.assert_array_equal(s_xy[s_off[1:] - 1], w_xy[w_off[1:] - 1])


def test_bulk_plan_equals_plan_per_destination(lognormal_planning, lognormal_city):
    """Many destinations sharing cells, one search = one search per destination."""
    density, pgrid, rho_ref = lognormal_planning
    hub = lognormal_city[2]
    rng = np.random.default_rng(9)
    centres = rng.uniform([80600, 440600], [82400, 442400], size=(200, 2))
    dest = np.repeat(centres, 20, axis=0) + rng.uniform(-40, 40, size=(4000, 2))
    bulk = P.plan_paths(density, pgrid, hub, dest, "4:1", rho_ref)
    assert len(bulk.prefix_offsets) - 1 < len(np.unique(np.stack(pgrid.rowcol(*dest.T)), axis=1).T)
    for i in rng.choice(len(dest), size=40, replace=False):
        one = P.plan_paths(density, pgrid, hub, dest[i : i + 1], "4:1", rho_ref)
        np.testing.assert_array_equal(bulk.polyline(i), one.polyline(0))
        assert bulk.length_m[i] == pytest.approx(one.length_m[0], rel=1e-12)
        assert bulk.risk_integral[i] == pytest.approx(one.risk_integral[0], rel=1e-12)


# --------------------------------------------------------------------------- path properties


def test_paths_start_at_the_hub_and_end_at_the_destination(lognormal_sweep, lognormal_city):
    _, _, hub, dest = lognormal_city
    for ps in lognormal_sweep.values():
        offsets, xy = ps.coords()
        np.testing.assert_array_equal(xy[offsets[:-1]], np.broadcast_to(hub, dest.shape))
        np.testing.assert_array_equal(xy[offsets[1:] - 1], dest)
        np.testing.assert_array_equal(np.diff(offsets), ps.n_waypoints)
        assert ps.polyline(17).shape == (ps.n_waypoints[17], 2)


def test_ratio_0_1_is_the_straight_segment(lognormal_sweep, lognormal_city, lognormal_planning):
    _, _, hub, dest = lognormal_city
    density, pgrid, _ = lognormal_planning
    ps = lognormal_sweep["0:1"]
    straight = np.hypot(dest[:, 0] - hub[0], dest[:, 1] - hub[1])
    np.testing.assert_allclose(ps.length_m, straight, rtol=1e-12)
    assert np.all(ps.n_waypoints == 2)
    offsets = np.arange(0, 2 * len(dest) + 1, 2)
    xy = np.column_stack([np.broadcast_to(hub, dest.shape), dest]).reshape(-1, 2)
    np.testing.assert_allclose(ps.risk_integral, P.line_integrals(offsets, xy, density, pgrid) / 1000, rtol=1e-12)


def test_sweep_trades_length_for_risk(lognormal_sweep, lognormal_planning):
    """Mean length non-decreasing and mean risk non-increasing with ω_r/ω_l, and per destination.

    Per destination this is exact (every ratio chooses from the same candidate paths); the
    1e-12 relative slack is floating-point rounding of the costs only.
    """
    L = np.array([lognormal_sweep[r].length_m for r in RATIOS])
    R = np.array([lognormal_sweep[r].risk_integral for r in RATIOS])
    assert np.all(np.diff(L.mean(axis=1)) >= 0) and np.all(np.diff(R.mean(axis=1)) <= 0)
    assert R.mean(axis=1)[-1] < 0.6 * R.mean(axis=1)[0]  # risk-aware paths really detour
    assert L.mean(axis=1)[-1] > 1.1 * L.mean(axis=1)[0]
    assert np.all(np.diff(L, axis=0) >= -1e-12 * L[1:])
    assert np.all(np.diff(R, axis=0) <= 1e-12 * R[1:])


def test_ratio_1_0_has_the_least_risk_for_every_destination(lognormal_sweep, lognormal_planning):
    """R(1:0) ≤ R(P) + ε·(L(P) − L(1:0)), ε = LENGTH_WEIGHT_FLOOR·ρ_ref/1000 persons/km per m.

    1:0 minimises R + ε·L (its vanishing length weight, in persons/km), so it may carry at most
    ε per metre it saves; rounding adds 1e-12 relative.
    """
    _, _, rho_ref = lognormal_planning
    eps = P.LENGTH_WEIGHT_FLOOR * rho_ref / 1000.0
    best = lognormal_sweep["1:0"]
    for r in RATIOS[:-1]:
        other = lognormal_sweep[r]
        slack = eps * np.maximum(other.length_m - best.length_m, 0) + 1e-12 * other.risk_integral
        assert np.all(best.risk_integral <= other.risk_integral + slack)
    assert np.mean(best.risk_integral < lognormal_sweep["0:1"].risk_integral) > 0.8


def test_single_ratio_plan_is_never_worse_than_straight(lognormal_planning, lognormal_city):
    density, pgrid, rho_ref = lognormal_planning
    _, _, hub, dest = lognormal_city
    for ratio in ["1:4", "1:0"]:
        w_r, w_l = P.normalised_weights(ratio)
        ps = P.plan_paths(density, pgrid, hub, dest, ratio, rho_ref)
        line = P.plan_paths(density, pgrid, hub, dest, "0:1", rho_ref)
        g = w_r * 1000 * ps.risk_integral / rho_ref + w_l * ps.length_m
        g_line = w_r * 1000 * line.risk_integral / rho_ref + w_l * line.length_m
        assert np.all(g <= g_line)


def test_disc_city_1_0_flies_around_the_disc(disc_city):
    pop, grid, hub, dest = disc_city
    sweep = P.plan_sweep(pop, grid, hub, dest, RATIOS)
    line, detour = sweep["0:1"], sweep["1:0"]
    # The straight path crosses ~800 m of disc; 1:0 only overflies background density.
    assert line.risk_integral[0] == pytest.approx((DISC * 0.8 + BG * 1.2) * 1.0, rel=0.05)
    assert detour.risk_integral[0] == pytest.approx(BG * detour.length_m[0] / 1000, rel=1e-12)
    assert 2100 < detour.length_m[0] < np.pi * 500 + 1000 + 100
    xy = detour.polyline(0)
    assert np.all(np.hypot(xy[:, 0] - 82000, xy[:, 1] - 441500) > 400)


def test_disc_city_1_0_planned_alone_flies_around_the_disc(disc_city):
    """plan_paths of 1:0 by itself (no sweep to borrow a detour from): a zero length weight is
    the floor, not a straight segment, so the path avoids the disc."""
    pop, grid, hub, dest = disc_city
    density, pgrid = P.aggregate_population(pop, grid, 50.0)
    alone = P.plan_paths(density, pgrid, hub, dest, "1:0", P.reference_density(density, pgrid, hub))
    assert alone.risk_integral[0] == pytest.approx(BG * alone.length_m[0] / 1000, rel=1e-12)
    assert alone.length_m[0] > 2100


# --------------------------------------------------------------------------- errors


def test_errors(lognormal_planning, lognormal_city):
    density, pgrid, rho_ref = lognormal_planning
    _, _, hub, dest = lognormal_city
    with pytest.raises(ValueError, match="hub"):
        P.plan_paths(density, pgrid, (79000.0, 441000.0), dest, "1:1", rho_ref)
    with pytest.raises(ValueError, match=r"1 destination.*#2 at \(83000\.0, 441000\.0\)$"):
        P.plan_paths(density, pgrid, hub, [dest[0], dest[1], (83000.0, 441000.0)], "1:1", rho_ref)
    with pytest.raises(ValueError, match="'-1:1'"):
        P.plan_paths(density, pgrid, hub, dest, "-1:1", rho_ref)
    with pytest.raises(ValueError, match="0:0"):
        P.plan_paths(density, pgrid, hub, dest, (0, 0), rho_ref)
    with pytest.raises(ValueError, match="reference density"):
        P.plan_paths(density, pgrid, hub, dest, "1:1", 0.0)


# --------------------------------------------------------------------------- output


def test_geodataframe_and_geopackage(lognormal_sweep, tmp_path):
    gdf = paths_io.paths_to_geodataframe(lognormal_sweep, dest_ids=np.arange(400) + 1000)
    assert gdf.crs == CRS and len(gdf) == 5 * 400
    assert list(gdf.columns) == ["dest_id", "ratio", "length_m", "risk_integral", "n_waypoints", "geometry"]
    assert sorted(set(gdf["ratio"])) == sorted(RATIOS)
    np.testing.assert_allclose(gdf.geometry.length, gdf["length_m"], rtol=1e-12)
    row = gdf[(gdf["ratio"] == "1:1") & (gdf["dest_id"] == 1017)].iloc[0]
    np.testing.assert_array_equal(np.asarray(row.geometry.coords), lognormal_sweep["1:1"].polyline(17))
    out = tmp_path / "paths.gpkg"
    paths_io.write_paths_gpkg(gdf, out)
    back = gpd.read_file(out, layer="paths", engine="pyogrio")
    assert back.crs == CRS and len(back) == len(gdf)
    np.testing.assert_allclose(back["risk_integral"], gdf["risk_integral"])


def test_plot_paths_writes_a_figure(lognormal_sweep, lognormal_city, tmp_path):
    pop, grid, hub, _ = lognormal_city
    out = tmp_path / "paths.png"
    lines = {r: [ps.polyline(i) for i in range(len(ps))] for r, ps in lognormal_sweep.items()}
    paths_by_ratio(pop, grid, lines, hub, out, label="synthetic", max_paths=100)
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 500 and image.shape[1] > 1000


def test_plot_paths_draws_a_dollar_label_as_written(lognormal_sweep, lognormal_city, tmp_path):
    pop, grid, hub, _ = lognormal_city
    out = tmp_path / "paths.png"
    ps = lognormal_sweep["1:1"]
    paths_by_ratio(pop, grid, {"1:1": [ps.polyline(i) for i in range(len(ps))]}, hub, out, label=r"Delft $\alpha_$",
                   max_paths=20)
    assert matplotlib.image.imread(out).shape[0] > 300
