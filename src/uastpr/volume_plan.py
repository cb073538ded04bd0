"""Volume-aware risk-aware planning: paths and splits of each OD pair's flights that keep the
annual IR at or below a limit wherever people live and the annual CGR at or below a cap.

He et al. (2022) plan one path per OD pair with a fixed risk-weight ratio and find that no ratio
meets both societal criteria at high volume. Here each OD pair ``d`` (``w_d`` flights a year)
may spread its flights over candidate paths ``c`` (shares ``x_c ≥ 0``, ``Σ_{c ∈ d} x_c = 1``).
For each candidate, its own crash runs give one flight's IR contribution ``r_c(j)`` per cell
(Blom Eq. (4.4), :func:`uastpr.reuse.path_cell_ir`) and its CGRf; with the sum form of the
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
