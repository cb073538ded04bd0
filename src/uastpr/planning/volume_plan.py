"""Volume-aware risk-aware planning: paths and splits of each OD pair's flights that keep the
annual IR at or below a limit wherever people live and the annual CGR at or below a cap.

He et al. (2022) plan one path per OD pair with a fixed risk-weight ratio and find that no ratio
meets both societal criteria at high volume. Here each OD pair ``d`` (``w_d`` flights a year)
may spread its flights over candidate paths ``c`` (shares ``x_c ≥ 0``, ``Σ_{c ∈ d} x_c = 1``).
For each candidate, its own crash runs give one flight's IR contribution ``r_c(j)`` per cell
(Blom Eq. (4.4), :meth:`uastpr.risk.estimator.PathEstimator.path_cell_ir`) and its CGRf; with the sum form of the
annual IR (within O(IR²) of the product form), the plan's annual IR and CGR are linear in ``x``::

    IR_j(x) = Σ_c w_{d(c)} x_c r_c(j),        CGR(x) = Σ_c w_{d(c)} x_c CGRf_c.

:func:`plan_volume_aware` solves, with HiGHS (``scipy.optimize.linprog``):

1. minimise the exceedance ``Σ_j a_j s_j`` subject to ``IR_j(x) − s_j ≤ L`` for every
   constrained cell (populated, outside the hub zone), ``CGR(x) ≤ cap``, the shares; with
   ``a_j = 1`` first, then reweighted ``a_j = 1 / (s_j / L + ε)`` (iteratively reweighted L1, a
   standard surrogate for the number of cells above the limit, i.e. the area);
2. then, with the exceedance of each cell held at its stage-1 value, minimise ``CGR(x)``.

Cells that no choice of paths can push above ``L`` (``Σ_d w_d max_{c ∈ d} r_c(j) ≤ L``) are
dropped from the programme: they hold for every ``x``.  :func:`max_volume` finds the largest
factor ``v`` on every ``w_d`` for which some ``x`` meets both criteria exactly (a linear
programme in ``(x, u = 1/v)``, solved over the binding cells by constraint generation); and
:func:`fixed_max_volume` the same for one fixed plan (the ratios).

The programme sees the candidates' own Monte Carlo estimates, so its IR is an in-sample
surrogate; the pipeline reports the plan's indicators from an independent crash Monte Carlo of
the chosen paths (``docs/model.md`` §9.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

#: Annual IR limit wherever people live (Blom Step 8, He Table 1).
IR_LIMIT = 1e-6


@dataclass
class Candidates:
    """Candidate paths: ``od`` (n,) the OD index of each (0 … n_od − 1), ``name`` (n,) a label
    (e.g. the ratio it was planned with), per flight ``cgrf`` and ``cgrf_var`` (its Monte Carlo
    variance), ``duration_s``, ``length_m``, and ``ir`` (n × cells, CSR): one flight's IR
    contribution per cell."""

    od: np.ndarray
    name: np.ndarray
    cgrf: np.ndarray
    cgrf_var: np.ndarray
    duration_s: np.ndarray
    length_m: np.ndarray
    ir: sp.csr_matrix

    def __post_init__(self):
        self.od = np.asarray(self.od, dtype=np.int64)
        n = self.od.size
        for name in ("name", "cgrf", "cgrf_var", "duration_s", "length_m"):
            a = np.asarray(getattr(self, name))
            if a.shape != (n,):
                raise ValueError(f"Candidates.{name} has shape {a.shape}, expected ({n},)")
            setattr(self, name, a)
        self.ir = sp.csr_matrix(self.ir)
        if self.ir.shape[0] != n:
            raise ValueError(f"Candidates.ir has {self.ir.shape[0]} rows for {n} candidates")
        if n and (self.od.min() < 0 or np.setdiff1d(np.arange(self.od.max() + 1), self.od).size):
            raise ValueError("every OD index 0 … n_od − 1 needs at least one candidate")

    @property
    def n_od(self) -> int:
        return int(self.od.max()) + 1 if self.od.size else 0


@dataclass
class Plan:
    """A solved plan: ``share`` (n_candidates,) of each OD pair's flights on each candidate;
    its surrogate ``ir`` (cells,) annual IR (sum form), ``annual_cgr``; the ``volume`` factor on
    the flights it was planned for; ``status`` and ``message`` of the solver."""

    share: np.ndarray
    ir: np.ndarray
    annual_cgr: float
    volume: float
    status: int
    message: str


def _od_matrix(cands: Candidates) -> sp.csr_matrix:
    """The (n_od × n) 0/1 matrix of Σ_{c ∈ d} x_c."""
    n = cands.od.size
    return sp.csr_matrix((np.ones(n), (cands.od, np.arange(n))), shape=(cands.n_od, n))


def _weights(cands: Candidates, flights_per_year) -> np.ndarray:
    w = np.asarray(flights_per_year, dtype=float)
    if w.shape != (cands.n_od,) or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError(f"flights_per_year must be (n_od,) = ({cands.n_od},) finite values >= 0")
    return w[cands.od]


def potential_ir(cands: Candidates, flights_per_year) -> np.ndarray:
    """``Σ_d w_d max_{c ∈ d} r_c(j)`` per cell: the largest annual IR any plan can give a cell."""
    w = np.asarray(flights_per_year, dtype=float)
    out = np.zeros(cands.ir.shape[1])
    for d in range(cands.n_od):
        rows = np.flatnonzero(cands.od == d)
        out += w[d] * np.asarray(cands.ir[rows].max(axis=0).todense()).ravel()
    return out


def constrained_cells(population: np.ndarray, grid, hubs, hub_zone_m: float) -> np.ndarray:
    """Flat indices of the cells where people live (population > 0) outside ``hub_zone_m`` of every hub."""
    return np.flatnonzero((np.asarray(population) > 0).ravel() & (grid.distance_from_hubs(hubs) > hub_zone_m).ravel())


def plan_ir(cands: Candidates, flights_per_year, share) -> np.ndarray:
    """The surrogate annual IR per cell (sum form) of a plan."""
    return np.asarray(cands.ir.T @ (_weights(cands, flights_per_year) * np.asarray(share, dtype=float))).ravel()


def plan_cgr(cands: Candidates, flights_per_year, share) -> float:
    """The annual CGR of a plan from the candidates' CGRf."""
    return float(np.sum(_weights(cands, flights_per_year) * np.asarray(share, dtype=float) * cands.cgrf))


def _solve(c, A_ub, b_ub, A_eq, b_eq, bounds):
    return linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")


def plan_volume_aware(cands: Candidates, flights_per_year, cells, *, ir_limit: float = IR_LIMIT,
                      cgr_cap: float | None = None, iterations: int = 3, eps: float = 0.05) -> Plan:
    """The volume-aware plan (module docstring): least exceedance of ``ir_limit`` in ``cells``
    (flat indices), then least annual CGR, with ``CGR ≤ cgr_cap`` (None: no cap).  Raises
    ``ValueError`` when the cap cannot be met by any plan."""
    n = cands.od.size
    wc = _weights(cands, flights_per_year)
    cells = np.asarray(cells, dtype=np.int64)
    pot = potential_ir(cands, flights_per_year)[cells]
    rows = cells[pot > ir_limit]  # the only cells any plan can push above the limit
    A = (cands.ir[:, rows].T @ sp.diags(wc)).tocsr() / ir_limit  # (m × n): IR / L
    m = rows.size
    E = _od_matrix(cands)
    cgr = wc * cands.cgrf
    bounds = [(0.0, 1.0)] * n + [(0.0, None)] * m
    blocks, b_ub = [sp.hstack([A, -sp.eye(m)])], [np.ones(m)]
    if cgr_cap is not None:
        blocks.append(sp.hstack([sp.csr_matrix(cgr[None, :]), sp.csr_matrix((1, m))]))
        b_ub.append([cgr_cap])
    A_ub, b_ub = sp.vstack(blocks).tocsr(), np.concatenate(b_ub)
    A_eq = sp.hstack([E, sp.csr_matrix((E.shape[0], m))])
    b_eq = np.ones(E.shape[0])
    a = np.ones(m)
    res = None
    for _ in range(max(1, iterations)):
        res = _solve(np.r_[np.zeros(n), a], A_ub, b_ub, A_eq, b_eq, bounds)
        if res.status != 0:
            raise ValueError(f"volume-aware plan: stage 1 failed ({res.message}); is the CGR cap {cgr_cap} "
                             "below every plan's annual CGR?")
        s = res.x[n:]
        a = 1.0 / (s + eps)
    s = res.x[n:]
    # stage 2: each cell's exceedance at most its stage-1 value, least annual CGR
    bounds2 = [(0.0, 1.0)] * n + [(0.0, float(v) * (1 + 1e-9) + 1e-12) for v in s]
    res2 = _solve(np.r_[cgr, np.zeros(m)], A_ub, b_ub, A_eq, b_eq, bounds2)
    if res2.status == 0:
        res = res2
    x = np.clip(res.x[:n], 0.0, 1.0)
    x /= (E @ x)[cands.od]  # the shares of each OD pair sum to 1 exactly
    return Plan(share=x, ir=plan_ir(cands, flights_per_year, x), annual_cgr=plan_cgr(cands, flights_per_year, x),
                volume=1.0, status=int(res.status), message=str(res.message))


def max_volume(cands: Candidates, flights_per_year, cells, *, ir_limit: float = IR_LIMIT, cgr_limit: float,
               max_rounds: int = 20) -> Plan:
    """The largest volume factor ``v`` on every OD pair's flights for which some plan meets both
    ``IR ≤ ir_limit`` in ``cells`` and ``CGR ≤ cgr_limit``, and that plan (its ``ir`` and
    ``annual_cgr`` at ``v``): minimise ``u = 1/v`` subject to ``IR_j(x) ≤ L u``, ``CGR(x) ≤ C u``,
    over the cells that bind, added by constraint generation until no cell of ``cells`` exceeds."""
    n = cands.od.size
    wc = _weights(cands, flights_per_year)
    cells = np.asarray(cells, dtype=np.int64)
    pot = potential_ir(cands, flights_per_year)[cells]
    order = cells[np.argsort(-pot)]
    active = order[: min(order.size, 2000)]
    E = _od_matrix(cands)
    A_eq = sp.hstack([E, sp.csr_matrix((E.shape[0], 1))])
    b_eq = np.ones(E.shape[0])
    cgr = wc * cands.cgrf
    res = None
    for _ in range(max_rounds):
        A = (cands.ir[:, active].T @ sp.diags(wc)).tocsr() / ir_limit
        A_ub = sp.vstack([sp.hstack([A, -sp.csr_matrix(np.ones((active.size, 1)))]),
                          sp.csr_matrix(np.r_[cgr / cgr_limit, -1.0][None, :])])
        res = _solve(np.r_[np.zeros(n), 1.0], A_ub, np.zeros(active.size + 1), A_eq, b_eq,
                     [(0.0, 1.0)] * n + [(0.0, None)])
        if res.status != 0:
            raise ValueError(f"maximum volume: {res.message}")
        x, u = res.x[:n], res.x[n]
        ir = plan_ir(cands, flights_per_year, x)[cells]
        over = cells[ir > ir_limit * u * (1 + 1e-7)]
        new = np.setdiff1d(over, active)
        if new.size == 0:
            break
        active = np.union1d(active, new)
    x = np.clip(res.x[:n], 0.0, 1.0)
    x /= (E @ x)[cands.od]
    v = 1.0 / res.x[n] if res.x[n] > 0 else np.inf
    return Plan(share=x, ir=v * plan_ir(cands, flights_per_year, x),
                annual_cgr=v * plan_cgr(cands, flights_per_year, x), volume=float(v), status=int(res.status),
                message=str(res.message))


def fixed_max_volume(ir_cells: np.ndarray, annual_cgr: float, *, ir_limit: float = IR_LIMIT,
                     cgr_limit: float) -> float:
    """The largest volume factor at which one fixed plan (annual IR ``ir_cells`` over the
    constrained cells and annual CGR at the base volume, both linear in the volume) meets both
    criteria: ``min(L / max_j IR_j, C / CGR)``."""
    top = float(np.max(ir_cells)) if np.size(ir_cells) else 0.0
    return min(ir_limit / top if top > 0 else np.inf, cgr_limit / annual_cgr if annual_cgr > 0 else np.inf)


def candidates_from_stores(stores, grid, model: dict, lengths=None):
    """Candidates from He simulation stores, one per plan (e.g. the five ratios): each OD pair may
    fly any store's path.  ``stores``: mapping name → store path (one store's paths are one
    candidate each); ``model``: the estimators' model keywords (failure rate, fatality model:
    :func:`uastpr.settings.estimator_model`);
    ``lengths``: mapping name → (paths,) lengths (m) in store order (else 0).  The candidates'
    CGRf is the store's own; each store's IR per path and cell is
    the estimator core's (:class:`uastpr.risk.estimator.PathEstimator`) with the store's own
    ``estimator`` and the runs' crash areas, so the surrogate's IR summed over a store's paths is
    that store's IR.

    Returns ``(Candidates, flights_per_year (n_od,), dest_id (n_od,), path (n,))``: the OD
    pairs are the stores' ``flight_id`` (the destination ids), sorted; ``path`` is each
    candidate's path index in its store.  Every store must hold the same OD pairs with the same
    flights a year."""
    from ..risk import store
    from ..risk.estimator import PathEstimator, store_estimator, stored_lines

    blocks, od, name, cgrf, var, dur, length, index = [], [], [], [], [], [], [], []
    dest = weight = None
    ncell = grid.nrows * grid.ncols
    for label, path in stores.items():
        s = store.open_store(path)
        fid, w = s["flight_id"][:], s["weight"][:]
        order = np.argsort(fid, kind="stable")
        if dest is None:
            dest, weight = fid[order], w[order]
        elif not (np.array_equal(dest, fid[order]) and np.allclose(weight, w[order], rtol=1e-12)):
            raise ValueError(f"{path}: its OD pairs or flights a year differ from the first store's")
        run = {k: s["runs"][k][:] for k in s["runs"]}
        T, K, A = s["duration_s"][:], s["n_runs"][:], s["planform_m2"][:]
        # the store's own estimator on its own runs: the surrogate's IR is the store's IR, path by path
        est = PathEstimator(T.size, T, K, w, A, np.zeros(grid.shape), grid,  # IR only: no population needed
                            failure_rate_per_h=model["failure_rate_per_h"], fatality_a_j=model["fatality_a_j"],
                            fatality_b=model["fatality_b"], shelter_probability=0.0, fn_max=1, flight_id=fid,
                            **store_estimator(s.attrs), keep_cells=True)
        est.add(run["run_path"], run["run_cell"], run["run_energy_j"], run.get("run_area_factor"), stored_lines(run))
        up, uc, rr = est.path_cell_ir()
        blocks.append(sp.csr_matrix((rr, (up, uc)), shape=(T.size, ncell)))
        od.append(np.searchsorted(dest, fid))
        name += [label] * T.size
        cgrf.append(s["cgrf"][:])
        var.append(s["cgrf_var"][:])
        dur.append(T)
        length.append(np.zeros(T.size) if lengths is None else np.asarray(lengths[label], dtype=float))
        index.append(np.arange(T.size))
    c = Candidates(od=np.concatenate(od), name=np.array(name), cgrf=np.concatenate(cgrf),
                   cgrf_var=np.concatenate(var), duration_s=np.concatenate(dur), length_m=np.concatenate(length),
                   ir=sp.vstack(blocks).tocsr())
    return c, weight, dest, np.concatenate(index)


def over_limit(ir_cells: np.ndarray, weights: np.ndarray, ir_limit: float = IR_LIMIT) -> float:
    """``Σ_j a_j 1[IR_j > ir_limit]`` over the constrained cells (``a``: cell areas, residents …)."""
    return float(np.sum(np.asarray(weights, dtype=float)[np.asarray(ir_cells) > ir_limit]))


def plan_area_search(cands: Candidates, flights_per_year, cells, cell_area, *, start, residents=None,
                     ir_limit: float = IR_LIMIT, cgr_cap: float | None = None, residents_cap: float | None = None,
                     cgr_price: float = 0.0, steps: int = 4, max_sweeps: int = 100) -> Plan:
    """The plan of least area above ``ir_limit`` in ``cells`` by local search on the area itself
    (not a convex surrogate), with ``CGR ≤ cgr_cap`` and the residents above the limit
    ``≤ residents_cap`` (None: no constraint).

    ``cell_area`` (m², a scalar or per cell of ``cells``), ``residents`` (per cell of ``cells``);
    ``start``: the feasible initial shares (e.g. a fixed ratio's plan).  A move shifts ``k/steps``
    (k = 1, 2, …) or all of one candidate's share of an OD pair to another of its candidates; each sweep takes,
    OD pair by OD pair, the move that lowers the area most (ties: the CGR), keeping the
    constraints; it stops when a sweep moves nothing.  With ``cgr_price`` > 0 (area units per
    unit of annual CGR) a move is scored by ``Δarea + cgr_price · ΔCGR``: a sweep over prices
    without caps traces the candidates' area–CGR front.  Shares stay on the lattice ``k/steps``
    when ``start`` is on it.  Raises ``ValueError`` when ``start`` breaks a constraint.
    """
    wc = _weights(cands, flights_per_year)
    cells = np.asarray(cells, dtype=np.int64)
    a = np.broadcast_to(np.asarray(cell_area, dtype=float), cells.shape)
    res = np.zeros(cells.size) if residents is None else np.asarray(residents, dtype=float)
    x = np.asarray(start, dtype=float).copy()
    R = (sp.diags(wc) @ cands.ir[:, cells]).tocsr()  # (n × m): annual IR per unit share
    ir = np.asarray(R.T @ x).ravel()
    cgr_c = wc * cands.cgrf
    cgr = float(cgr_c @ x)
    over = ir > ir_limit
    res_over = float(res[over].sum())
    tol = 1e-12
    if cgr_cap is not None and cgr > cgr_cap * (1 + 1e-12):
        raise ValueError(f"the start's annual CGR {cgr:.4g} is above the cap {cgr_cap:.4g}")
    if residents_cap is not None and res_over > residents_cap * (1 + 1e-12):
        raise ValueError(f"the start's residents above the limit {res_over:.4g} exceed the cap {residents_cap:.4g}")
    # per OD pair: its candidates and their IR on the union of the cells they reach (dense)
    ods = []
    for d in range(cands.n_od):
        rows = np.flatnonzero(cands.od == d)
        sub = R[rows]
        u = np.unique(sub.indices)
        ods.append((rows, u, sub[:, u].toarray(), a[u], res[u]))
    status, msg = 0, "no improving move"
    sweep = 0
    for sweep in range(max_sweeps):  # noqa: B007 (reported in the message)
        moved = 0
        for rows, u, M, au, ru in ods:
            base = ir[u]
            best = None
            for ia, ca in enumerate(rows):
                if x[ca] <= tol:
                    continue
                # every lattice amount up to the whole share (a plateau of equal area can take
                # two steps to cross)
                amounts = [k / steps for k in range(1, steps + 1) if k / steps < x[ca] - tol] + [x[ca]]
                for ib, cb in enumerate(rows):
                    if ib == ia:
                        continue
                    diff = M[ib] - M[ia]
                    nz = np.flatnonzero(diff)  # only these cells change
                    b, dn, an, rn = base[nz], diff[nz], au[nz], ru[nz]
                    was = b > ir_limit
                    a_was, r_was = float(an[was].sum()), float(rn[was].sum())
                    for delta in amounts:
                        d_cgr = delta * (cgr_c[cb] - cgr_c[ca])
                        if cgr_cap is not None and cgr + d_cgr > cgr_cap * (1 + 1e-12):
                            continue
                        new = b + delta * dn
                        now = new > ir_limit
                        d_area = float(an[now].sum()) - a_was
                        d_res = float(rn[now].sum()) - r_was
                        if residents_cap is not None and res_over + d_res > residents_cap * (1 + 1e-12):
                            continue
                        score = d_area + cgr_price * d_cgr
                        key = (score, d_cgr)
                        if (score < -tol or (abs(score) <= tol and d_cgr < -1e-15 * max(cgr, 1e-300))) and (
                                best is None or key < best[0]):
                            best = (key, ca, cb, delta, u[nz], new, d_res)
            if best is not None:
                (_, d_cgr), ca, cb, delta, where, new, d_res = best
                x[ca] -= delta
                x[cb] += delta
                ir[where] = new
                cgr += d_cgr
                res_over += d_res
                moved += 1
        if moved == 0:
            break
    else:
        status, msg = 1, f"stopped after {max_sweeps} sweeps"
    x = np.clip(x, 0.0, 1.0)
    x /= (_od_matrix(cands) @ x)[cands.od]
    return Plan(share=x, ir=plan_ir(cands, flights_per_year, x), annual_cgr=plan_cgr(cands, flights_per_year, x),
                volume=1.0, status=status, message=f"{msg} ({sweep + 1} sweeps)")
