"""The volume-aware planner (uastpr.planning.volume_plan): closed forms on two-path toys, the criteria
respected by its plans, and one candidate per OD pair giving back that fixed plan."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from uastpr.planning.volume_plan import (
    Candidates,
    fixed_max_volume,
    max_volume,
    over_limit,
    plan_area_search,
    plan_cgr,
    plan_ir,
    plan_volume_aware,
    potential_ir,
)

L = 1e-6


def _toy(a, b, cgrf=(1e-7, 3e-7)):
    """One OD pair, two paths: A reaches cell 0 only (a per flight), B cell 1 only (b per flight)."""
    ir = sp.csr_matrix(np.array([[a, 0.0, 0.0], [0.0, b, 0.0]]))
    return Candidates(od=[0, 0], name=["A", "B"], cgrf=np.array(cgrf), cgrf_var=np.zeros(2),
                      duration_s=np.array([600.0, 700.0]), length_m=np.array([3000.0, 3500.0]), ir=ir)


def test_two_path_split_has_its_closed_form():
    # w a = 2e-6: at most half the flights on the cheaper path A; w b = 1e-6: B alone is fine
    c = _toy(2e-9, 1e-9)
    p = plan_volume_aware(c, [1000.0], [0, 1])
    assert p.share == pytest.approx([0.5, 0.5], abs=1e-9)  # x* = min(1, L / (w a)), the rest on B
    assert p.ir[:2] == pytest.approx([1e-6, 0.5e-6], rel=1e-8)
    assert p.annual_cgr == pytest.approx(1000 * (0.5 * 1e-7 + 0.5 * 3e-7), rel=1e-12)
    # no limit binds: all on the path of least CGR
    p = plan_volume_aware(c, [100.0], [0, 1])
    assert p.share == pytest.approx([1.0, 0.0], abs=1e-9)


def test_largest_volume_has_its_closed_form():
    c = _toy(2e-9, 1e-9)
    p = max_volume(c, [1000.0], [0, 1], cgr_limit=1.0)
    # v w x a = L = v w (1 - x) b  =>  x = b / (a + b), v = L (a + b) / (w a b)
    assert p.share == pytest.approx([1 / 3, 2 / 3], rel=1e-7)
    assert p.volume == pytest.approx(L * 3e-9 / (1000 * 2e-18), rel=1e-7)
    assert p.ir[:2] == pytest.approx([L, L], rel=1e-6)
    # a binding CGR limit C: then v w a x = L and v w (x c_A + (1 - x) c_B) = C, so
    # x = L c_B / (C a + L (c_B - c_A)) and v = L / (w a x)
    C, w, a, ca, cb = 1.2e-4, 1000.0, 2e-9, 1e-7, 3e-7
    p = max_volume(c, [w], [0, 1], cgr_limit=C)
    x = L * cb / (C * a + L * (cb - ca))
    assert p.share[0] == pytest.approx(x, rel=1e-7)
    assert p.volume == pytest.approx(L / (w * a * x), rel=1e-7)
    assert p.annual_cgr == pytest.approx(C, rel=1e-7) and p.ir[0] == pytest.approx(L, rel=1e-7)


def test_fixed_plan_volume_is_the_tighter_criterion():
    assert fixed_max_volume(np.array([2e-7, 5e-7]), 1e-3, cgr_limit=1.645e-3) == pytest.approx(1.645)
    assert fixed_max_volume(np.array([2e-7, 5e-6]), 1e-3, cgr_limit=1.645e-3) == pytest.approx(0.2)


def _random_network(seed=3, n_od=6, per_od=3, cells=400):
    g = np.random.default_rng(seed)
    od = np.repeat(np.arange(n_od), per_od)
    dense = np.where(g.random((od.size, cells)) < 0.05, g.exponential(3e-10, (od.size, cells)), 0.0)
    return Candidates(od=od, name=np.array([f"c{k}" for k in range(od.size)]), cgrf=g.uniform(1e-8, 1e-7, od.size),
                      cgrf_var=np.zeros(od.size), duration_s=np.full(od.size, 600.0),
                      length_m=np.full(od.size, 3000.0), ir=sp.csr_matrix(dense)), g.uniform(500, 3000, n_od)


def test_plans_respect_the_criteria_when_they_can():
    c, w = _random_network()
    cells = np.arange(300)  # the last 100 cells are unpopulated: never constrained
    top = max_volume(c, w, cells, cgr_limit=plan_cgr(c, w, np.full(c.od.size, 1 / 3)) * 2)
    assert top.volume > 0
    # at 90 % of the largest volume the criteria can be met: the plan meets them
    p = plan_volume_aware(c, 0.9 * top.volume * w, cells, cgr_cap=plan_cgr(c, w, np.full(c.od.size, 1 / 3)) * 2)
    assert np.all(p.ir[cells] <= L * (1 + 1e-7))
    np.testing.assert_allclose(np.bincount(c.od, weights=p.share), 1.0, rtol=1e-12)
    assert np.all(p.share >= 0)
    # and its CGR is the least of such plans: no single-path plan meeting the limits does better
    assert p.annual_cgr <= plan_cgr(c, 0.9 * top.volume * w, top.share) * (1 + 1e-9)
    # above the largest volume some cell must exceed
    q = plan_volume_aware(c, 1.2 * top.volume * w, cells)
    assert np.max(q.ir[cells]) > L or q.annual_cgr > plan_cgr(c, w, np.full(c.od.size, 1 / 3)) * 2 * 1.2
    np.testing.assert_allclose(potential_ir(c, w) >= plan_ir(c, w, p.share), True)


def test_one_candidate_per_od_gives_back_the_fixed_plan():
    c, w = _random_network(per_od=1)
    p = plan_volume_aware(c, w, np.arange(300))
    np.testing.assert_array_equal(p.share, np.ones(c.od.size))
    np.testing.assert_allclose(p.ir, np.asarray(c.ir.T @ w).ravel(), rtol=1e-15)
    assert p.annual_cgr == pytest.approx(float(np.sum(w * c.cgrf)), rel=1e-15)


def test_bad_candidates_are_refused():
    with pytest.raises(ValueError, match="every OD index"):
        Candidates(od=[0, 2], name=["a", "b"], cgrf=np.zeros(2), cgrf_var=np.zeros(2), duration_s=np.ones(2),
                   length_m=np.ones(2), ir=sp.csr_matrix((2, 3)))
    with pytest.raises(ValueError, match="flights_per_year must be"):
        plan_volume_aware(_toy(1e-9, 1e-9), [1.0, 2.0], [0, 1])


def test_area_search_finds_the_two_path_split():
    # w a = 1.9e-6 and w b = 1.5e-6: either path alone puts its cell above L; x on A with
    # x a w ≤ L and (1 - x) b w ≤ L, i.e. 1/3 ≤ x ≤ 1/1.9: on the lattice of quarters, x = 1/2
    c = _toy(1.9e-9, 1.5e-9)
    for start in ([1.0, 0.0], [0.0, 1.0]):
        p = plan_area_search(c, [1000.0], [0, 1], 1.0, start=start)
        assert p.share == pytest.approx([0.5, 0.5], abs=1e-12)
        assert p.ir[:2] == pytest.approx([0.95e-6, 0.75e-6], rel=1e-12)
        assert over_limit(p.ir[:2], [1.0, 1.0]) == 0.0
        assert p.annual_cgr == pytest.approx(1000 * (0.5e-7 + 0.5 * 3e-7), rel=1e-12)


def test_area_search_keeps_the_cgr_cap():
    c = _toy(1.9e-9, 1.5e-9)
    # CGR(x) = 3e-4 - 2e-4 x: a cap of 1.6e-4 needs x ≥ 0.7, where cell 0 is above L (x = 3/4 or 1):
    # no move lowers the area, so the search stays on A (the least CGR)
    p = plan_area_search(c, [1000.0], [0, 1], 1.0, start=[1.0, 0.0], cgr_cap=1.6e-4)
    assert p.share == pytest.approx([1.0, 0.0], abs=1e-12)
    with pytest.raises(ValueError, match="above the cap"):
        plan_area_search(c, [1000.0], [0, 1], 1.0, start=[0.0, 1.0], cgr_cap=1.6e-4)
    # a residents cap of 50 with 100 residents in cell 1 and 10 in cell 0
    p = plan_area_search(c, [1000.0], [0, 1], 1.0, start=[1.0, 0.0], residents=[10.0, 100.0], residents_cap=50.0)
    assert p.share == pytest.approx([0.5, 0.5], abs=1e-12)


def test_area_search_on_a_network_keeps_every_cap():
    c, w = _random_network(per_od=3)
    w = 20 * w
    cells = np.arange(300)
    res = np.linspace(0.0, 5.0, 300)
    start = (np.arange(c.od.size) % 3 == 0).astype(float)
    ir0 = plan_ir(c, w, start)[cells]
    a0, r0, c0 = over_limit(ir0, np.ones(300)), over_limit(ir0, res), plan_cgr(c, w, start)
    assert a0 > 10
    p = plan_area_search(c, w, cells, 1.0, start=start, residents=res, cgr_cap=c0, residents_cap=r0)
    ir = p.ir[cells]
    assert over_limit(ir, np.ones(300)) < a0
    assert p.annual_cgr <= c0 * (1 + 1e-12) and over_limit(ir, res) <= r0 * (1 + 1e-12)
    np.testing.assert_allclose(np.bincount(c.od, weights=p.share), 1.0, rtol=1e-12)
    np.testing.assert_allclose(p.share * 4, np.round(p.share * 4), atol=1e-12)


def test_constrained_cells_are_the_populated_cells_outside_the_hub_zone():
    """IR is constrained only where people live, outside the hub zone: on a 5 × 5 grid of 10 m
    cells with residents along the top row and at the hub, the top row's five cells (20 m or
    more from the hub) are constrained, the hub's cell (inside 15 m) and the empty cells are not."""
    from uastpr.physics.grid import Grid
    from uastpr.planning.volume_plan import constrained_cells

    grid = Grid(0.0, 0.0, 50.0, 50.0, 10.0)
    pop = np.zeros(grid.shape)
    pop[0, :] = 1.0
    pop[2, 2] = 3.0
    np.testing.assert_array_equal(constrained_cells(pop, grid, [(25.0, 25.0)], 15.0), np.arange(5))
    np.testing.assert_array_equal(constrained_cells(pop, grid, [(5.0, 5.0)], 15.0), [0, 1, 2, 3, 4, 12])


@pytest.mark.parametrize("iterations", [1, 2, 3, 4])
def test_reweighting_keeps_a_cell_at_the_limit_there(iterations):
    """Iteratively reweighted L1 (weights 1 / (s_j / L + eps)): a cell that the first solve keeps at
    the limit (s = 0) gets the largest weight, so no later solve gives it up.  Toy: path A puts 10 L
    per flight share on cell 0, path B 2 L on each of cells 1 and 2; the least total exceedance is
    A's share 1/10 (cell 0 at the limit, cells 1, 2 at 0.8 L above), and every reweighted solve
    keeps it there."""
    ir = sp.csr_matrix(np.array([[10 * L, 0.0, 0.0], [0.0, 2 * L, 2 * L]]))
    c = Candidates(od=[0, 0], name=["A", "B"], cgrf=np.array([1e-7, 1e-7]), cgrf_var=np.zeros(2),
                   duration_s=np.array([600.0, 600.0]), length_m=np.array([3000.0, 3000.0]), ir=ir)
    plan = plan_volume_aware(c, [1.0], [0, 1, 2], iterations=iterations)
    np.testing.assert_allclose(plan.share, [0.1, 0.9], atol=1e-9)
    np.testing.assert_allclose(plan.ir, [L, 1.8 * L, 1.8 * L], rtol=1e-9)
