"""The estimator core: per-run scores and per-flight / per-path accumulators on plain arrays.

One module of over 600 lines, on purpose: the one home of every simulation's scoring (the
per-run scores, the footprints and the accumulators share the cell tables' layouts, the
replicate groups and the order in which runs are summed, which a split would write twice).

The Blom kernel (:func:`uastpr.risk.simulate._simulate`) draws and descends a batch of flights'
runs, then scores each flight here, inside its threads, from the rows of its run buffer:
:func:`_score_runs` (impact cell, P(F) with a glide's own crash area, CGRf's sums, FN by
:func:`_poisson_tails`), then the histogram's per-cell sums (:func:`_add_flight_cells`) or the
smoothed estimator's (:func:`_spread_runs`) into its per-thread cell table (``_CELL_*``),
whose IR terms take :func:`_log1m`.  ``crash_runs`` scores a single flight's runs the same way.

Every path-based result (He's ratio and sensitivity simulations, reused stored runs, the
operator's routes, the volume-aware surrogate and its Monte Carlo, the route profiles) scores
its crash runs here, from the arrays a He store keeps per run (``docs/model.md`` §6.9):

* ``run_path`` (the path index, runs in path then run order), ``run_cell`` (the flat cell of
  the drawn impact, −1 outside the grid), ``run_energy_j`` and ``run_area_factor`` (a glide's
  crash area over |A_i|; 1 otherwise), from which P(F) is computed
  (:func:`run_p_fatality`);
* the run's *footprint* (:data:`LINE_ARRAYS`, (5, n) by :func:`stored_lines`): the segment
  (x0, y0) → (x1, y1) of impact points that the run would have had if its failure had happened
  anywhere else in the profile segment it failed in, every other draw the same, and the place
  of its drawn impact on it (0 … 1; :func:`track_lines`): in a level constant-velocity segment
  the descent is a translation (flat ground, a horizontally uniform wind, a state that does not
  change along the segment), so the impact moves with the failure point; in every other segment
  (hover, climb, descent) the footprint is the drawn impact itself (x0 = x1, y0 = y1).

Two estimators (``simulation.path_estimator``):

``histogram`` (He's and Blom's): run k scores P(F_k) in the cell of its drawn impact.

``track`` (the default for paths): run k scores P(F_k)·ℓ_j / ℓ in every cell j that its piece of
footprint crosses (the footprint cut into pieces of about ``simulation.track_piece_m``,
:func:`_piece`), ℓ_j the piece's length in the cell and ℓ its length.  The failure time is
uniform over the path, so given the piece it falls in it is uniform over the piece, independent
of every other draw; the length fractions are the conditional expectation of the histogram's
score given the piece and the other draws (Rao–Blackwell): the same expectation, a variance no
larger.  A run with a point footprint (failing in a hover, climb or descent) scores P(F_k)·W_j
in the cells of N(s_k − δ_k, σ_H² I), δ_k its horizontal navigation error (recomputed from its
key, :func:`nav_errors`) and W_j the normal's exact cell integrals (:func:`_point_cells`, as the
Blom kernel's smoothed estimator): its conditional expectation given every other draw.  CGRf's
X_k = P(F_k)·Σ_j (ℓ_j/ℓ or W_j)·ρ_j by the same argument; FN and the runs outside the grid are
the drawn impact's, as by the histogram.

The accumulators (:class:`PathEstimator`) sum in a fixed order — per path in run order, per
(path, cell) in run order, per cell over paths in path order, per replicate bin in run order —
so the result does not depend on how the runs are cut into blocks, and the histogram's is bit
for bit that of the earlier NumPy estimator (``tests/naive.py``: ``estimate_from_runs``).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from ..physics import rng
from ..physics.fatality import _p_fatality_many, p_fatality
from ..physics.profile import _segment_of

#: Estimators of path simulations (``simulation.path_estimator``; docs/model.md §6.9).
PATH_ESTIMATORS = ("histogram", "track")
#: Replicate groups of the runs (docs/model.md §6.6); the same as the Blom kernel's.
N_GROUPS = 10
GROUP_KEY = 0x47524F5550  # "GROUP": the run index of the key that places a flight's runs in the groups
DRAW_FAILURE_TIME = 0
#: The first of a run's six state errors (draws 1–6, three normal pairs): draws 1 and 2 are the
#: horizontal navigation error's east and north deviates, which the track estimator integrates out
#: of the runs it scores as points (:func:`nav_errors`).
DRAW_STATE = 1
#: The per-run arrays of a He store (group ``runs``), with their dtypes: the footprint's ends
#: are ``run_line_x0`` … ``run_line_y1`` and ``run_line_at`` the drawn impact's place on it
#: (:func:`stored_lines` stacks them).
LINE_ARRAYS = ("run_line_x0", "run_line_y0", "run_line_x1", "run_line_y1", "run_line_at")
RUN_ARRAYS = {"run_path": np.int32, "run_cell": np.int64, "run_energy_j": np.float64,
              "run_area_factor": np.float64, **{k: np.float64 for k in LINE_ARRAYS}}


def stored_lines(runs, lo: int = 0, hi: int | None = None):
    """The footprints (5, n) of stored runs ``lo:hi`` (a mapping of the ``runs`` arrays), or None
    for a store written before they were kept."""
    if not all(k in runs for k in LINE_ARRAYS):
        return None
    return np.stack([np.asarray(runs[k][lo:hi], dtype=np.float64) for k in LINE_ARRAYS])


# ----------------------------------------------------------------------------- footprints


@njit
def _level(v, s):
    """Whether segment ``s`` is level cruise (no vertical speed, some horizontal): the segments
    whose runs the track estimator spreads along their footprints."""
    return v[s, 2] == 0.0 and (v[s, 0] != 0.0 or v[s, 1] != 0.0)


@njit
def _segment_end(t0, s, s1, duration):
    return t0[s + 1] if s + 1 < s1 else duration


@njit
def _track_lines(t0, v, s0, s1, duration, t, x, y, out):
    """Footprints (``out``: (5, n)) of runs failing at times ``t`` with impacts (``x``, ``y``)."""
    for q in range(t.size):
        s = _segment_of(t0, s0, s1, t[q])
        vx, vy = v[s, 0], v[s, 1]
        out[0, q], out[1, q], out[2, q], out[3, q], out[4, q] = x[q], y[q], x[q], y[q], 0.0
        if _level(v, s):
            end = _segment_end(t0, s, s1, duration)
            before = t[q] - t0[s]
            after = end - t[q]
            out[0, q] = x[q] - vx * before
            out[1, q] = y[q] - vy * before
            out[2, q] = x[q] + vx * after
            out[3, q] = y[q] + vy * after
            out[4, q] = min(max(before / (end - t0[s]), 0.0), 1.0) if end > t0[s] else 0.0


def track_lines(profiles, index: int, t, x, y) -> np.ndarray:
    """The footprints (5, n) of runs of flight ``index`` of ``profiles`` failing at times ``t``
    (s) with drawn impacts (``x``, ``y``) (m): in a level segment the segment of impact points of
    the same run failing anywhere in that segment, ``impact − v·(t − t_s) … impact + v·(t_e − t)``
    with the segment's velocity ``v`` and times [t_s, t_e), and the place of the drawn impact on
    it, (t − t_s)/(t_e − t_s) (row 4); elsewhere the impact point twice and 0."""
    t = np.ascontiguousarray(t, dtype=np.float64)
    out = np.empty((5, t.size))
    _track_lines(profiles.t0, profiles.v, int(profiles.seg_start[index]), int(profiles.seg_end[index]),
                 float(profiles.duration[index]), t, np.ascontiguousarray(x, dtype=np.float64),
                 np.ascontiguousarray(y, dtype=np.float64), out)
    return out


# ----------------------------------------------------------------------------- the navigation error

#: Half-width of the smoothed kernels in σ_H (the Blom kernel's ``simulation.estimator: smoothed``
#: and the track estimator's point runs): each axis keeps [−z σ_H, z σ_H], so the neglected mass of
#: a run is 1 − (1 − 2 Q(z))² = 1.2e-12 at z = 7.2 (Q the normal tail).
_SMOOTH_Z = 7.2
_INV_SQRT2 = 1.0 / math.sqrt(2.0)


@njit
def smooth_patch_cells(sigma_m, cell_m):
    """Most cells per axis that the smoothed kernel of one run covers."""
    if sigma_m <= 0.0:
        return 1
    return int(math.floor(2.0 * _SMOOTH_Z * sigma_m / cell_m)) + 2


@njit
def _axis_weights(u, lo_edge, cell, n, sigma, out):
    """Cell integrals of N(u, σ²) over cells ``[lo_edge + j·cell, lo_edge + (j+1)·cell)`` of an
    axis of ``n`` cells, kept within ``u ± _SMOOTH_Z σ``: writes them to ``out[0 .. m-1]`` and
    returns (first cell, m); m = 0 when the kept interval misses the axis.  σ = 0: the cell
    holding u, weight 1.  Each weight is a difference of normal tails Q(a) − Q(b) (a < b)."""
    if sigma <= 0.0:
        j = int(math.floor((u - lo_edge) / cell))
        if 0 <= j < n:
            out[0] = 1.0
            return j, 1
        return 0, 0
    h = _SMOOTH_Z * sigma
    j0 = max(int(math.floor((u - h - lo_edge) / cell)), 0)
    j1 = min(int(math.floor((u + h - lo_edge) / cell)), n - 1)
    if j1 < j0:
        return 0, 0
    inv = _INV_SQRT2 / sigma
    q_prev = 0.5 * math.erfc((lo_edge + j0 * cell - u) * inv)
    for j in range(j0, j1 + 1):
        q = 0.5 * math.erfc((lo_edge + (j + 1) * cell - u) * inv)
        out[j - j0] = q_prev - q
        q_prev = q
    return j0, j1 - j0 + 1


@njit
def _point_cells(ux, uy, sigma, nrows, ncols, xmin, ymax, cell, wx, wy, cells, frac):
    """The cells of N((``ux``, ``uy``), σ² I) and its integral over each (:func:`_axis_weights` on
    each axis, rows counted down from ``ymax``), into ``cells`` and ``frac`` (capacity ≥
    :func:`smooth_patch_cells`²); ``wx``, ``wy``: scratch.  Returns the number of cells."""
    c0, mx = _axis_weights(ux, xmin, cell, ncols, sigma, wx)
    # rows count down from ymax: the axis of −y from −ymax (the normal is symmetric), so that
    # cell j is row j, with the histogram's floor((ymax − y)/cell) at σ = 0
    r0, my = _axis_weights(-uy, -ymax, cell, nrows, sigma, wy)
    n = 0
    for a in range(my):
        base = (r0 + a) * ncols + c0
        for b in range(mx):
            v = wy[a] * wx[b]
            if v > 0.0:
                cells[n] = base + b
                frac[n] = v
                n += 1
    return n


@njit
def _nav_errors(seed, fid, k, sigma, point, dx, dy):
    for q in range(k.size):
        if point[q]:
            key = rng.run_key(seed, fid[q], k[q])
            dx[q] = sigma * rng.ndtri(rng.uniform(key, DRAW_STATE))
            dy[q] = sigma * rng.ndtri(rng.uniform(key, DRAW_STATE + 1))


def nav_errors(seed: int, flight_id, k, sigma_m: float, where=None) -> tuple[np.ndarray, np.ndarray]:
    """The horizontal navigation error (east, north; m) that the crash kernel drew for run ``k`` of
    flight ``flight_id`` (draws :data:`DRAW_STATE`, ``DRAW_STATE + 1`` of its key, times σ_H =
    ``sigma_m``), the same values bit for bit; only where ``where`` (default: every run), 0
    elsewhere."""
    fid = np.ascontiguousarray(flight_id, dtype=np.int64).ravel()
    kk = np.ascontiguousarray(k, dtype=np.int64).ravel()
    point = np.ones(kk.size, dtype=np.bool_) if where is None else np.ascontiguousarray(where, dtype=np.bool_).ravel()
    dx, dy = np.zeros(kk.size), np.zeros(kk.size)
    _nav_errors(np.uint64(seed), fid, kk, float(sigma_m), point, dx, dy)
    return dx, dy


@njit
def _failure_times(seed, flight_id, duration_s, first_run, n_runs, out):
    o = 0
    for i in range(flight_id.size):
        T = duration_s[i]
        for k in range(first_run[i], first_run[i] + n_runs[i]):
            out[o] = rng.uniform(rng.run_key(seed, flight_id[i], k), DRAW_FAILURE_TIME) * T
            o += 1


def failure_times(seed: int, flight_id, duration_s, n_runs, first_run=None) -> np.ndarray:
    """The failure times (s) the crash kernel draws, ``uniform(run_key(seed, id_i, k), 0)·T_i``,
    for runs ``first_run_i … first_run_i + K_i − 1`` of each path (default from 0), concatenated."""
    fid = np.atleast_1d(np.ascontiguousarray(flight_id, dtype=np.int64))
    T = np.atleast_1d(np.ascontiguousarray(duration_s, dtype=np.float64))
    K = np.atleast_1d(np.ascontiguousarray(n_runs, dtype=np.int64))
    k0 = np.zeros_like(K) if first_run is None else np.atleast_1d(np.ascontiguousarray(first_run, dtype=np.int64))
    if not (fid.shape == T.shape == K.shape == k0.shape) or fid.ndim != 1:
        raise ValueError("flight_id, duration_s, n_runs (and first_run) must be 1-D arrays of one length")
    if np.any(K < 0) or np.any(k0 < 0):
        raise ValueError("n_runs and first_run must be >= 0")
    out = np.empty(int(K.sum()))
    _failure_times(np.uint64(seed), fid, T, k0, K, out)
    return out


@njit
def _line_cells(x0, y0, x1, y1, nrows, ncols, xmin, ymax, cell, cells, frac):
    """The cells a segment crosses and the fraction of its length in each, into ``cells`` and
    ``frac`` (capacity ≥ :func:`_line_capacity`); parts outside the grid are dropped, so the
    fractions sum to the share inside.  Returns the number of pieces.  The crossings of the
    cell edges are taken in order along the segment by Amanatides and Woo's traversal (1987):
    from the cell of the entry point, step to the neighbour across whichever edge comes first."""
    dx = x1 - x0
    dy = y1 - y0
    # the parameters s in [0, 1] of the part inside the grid (Liang–Barsky)
    lo, hi = 0.0, 1.0
    xmax = xmin + ncols * cell
    ymin = ymax - nrows * cell
    for p, q in ((-dx, x0 - xmin), (dx, xmax - x0), (-dy, y0 - ymin), (dy, ymax - y0)):
        if p == 0.0:
            if q < 0.0:
                return 0
        else:
            r = q / p
            if p < 0.0:
                lo = max(lo, r)
            else:
                hi = min(hi, r)
    if lo >= hi:
        return 0
    # Amanatides and Woo's traversal from the entry point: the cell, the parameters of the next
    # vertical and horizontal cell edges crossed, and their steps
    xs = x0 + dx * lo
    ys = y0 + dy * lo
    col = int(math.floor((xs - xmin) / cell))
    row = int(math.floor((ymax - ys) / cell))
    col = min(max(col, 0), ncols - 1)
    row = min(max(row, 0), nrows - 1)
    if dx > 0.0:
        sx = (xmin + (col + 1) * cell - x0) / dx
        tx = cell / dx
        stx = 1
    elif dx < 0.0:
        sx = (xmin + col * cell - x0) / dx
        tx = -cell / dx
        stx = -1
    else:
        sx, tx, stx = math.inf, math.inf, 0
    if dy > 0.0:  # north: the row index falls
        sy = (ymax - row * cell - y0) / dy
        ty = cell / dy
        sty = -1
    elif dy < 0.0:
        sy = (ymax - (row + 1) * cell - y0) / dy
        ty = -cell / dy
        sty = 1
    else:
        sy, ty, sty = math.inf, math.inf, 0
    n = 0
    s = lo
    while True:
        e = min(sx, sy, hi)
        if e > s:
            c = row * ncols + col
            if n > 0 and cells[n - 1] == c:
                frac[n - 1] += e - s
            else:
                cells[n] = c
                frac[n] = e - s
                n += 1
            s = e
        if e >= hi:
            break
        if sx <= sy:
            col += stx
            sx += tx
            if col < 0 or col >= ncols:
                break
        else:
            row += sty
            sy += ty
            if row < 0 or row >= nrows:
                break
    return n


@njit
def _line_capacity(x0, y0, x1, y1, cell):
    """An upper bound of the pieces of :func:`_line_cells` for one segment."""
    return int(abs(x1 - x0) / cell + abs(y1 - y0) / cell) + 4


def line_cells(line, grid) -> tuple[np.ndarray, np.ndarray]:
    """(cells, fractions of the length) of one footprint ``line`` = (x0, y0, x1, y1) on ``grid``."""
    x0, y0, x1, y1 = (float(v) for v in line)
    cap = _line_capacity(x0, y0, x1, y1, float(grid.cell))
    cells, frac = np.empty(cap, dtype=np.int64), np.empty(cap)
    n = _line_cells(x0, y0, x1, y1, int(grid.nrows), int(grid.ncols), float(grid.xmin), float(grid.ymax),
                    float(grid.cell), cells, frac)
    return cells[:n], frac[:n]


# ----------------------------------------------------------------------------- scores


def run_p_fatality(run_energy_j, run_area_factor, fatality_a_j: float, fatality_b: float) -> np.ndarray:
    """P(F) of stored runs from their impact energies, times their crash area over |A_i|
    (``run_area_factor``; None: 1, bit for bit), as the kernel weights a glide's run."""
    pf = p_fatality(np.asarray(run_energy_j, dtype=float), fatality_a_j, fatality_b)
    return pf if run_area_factor is None else pf * np.asarray(run_area_factor, dtype=float)


def p_crash(failure_rate_per_h: float, duration_s) -> np.ndarray:
    """``P(e|i) = 1 − exp(−λ T_i)`` (Blom Step 2), λ per hour, T_i in seconds."""
    return -np.expm1(-failure_rate_per_h * np.asarray(duration_s, dtype=float) / 3600.0)


def point_density(run_cell, density) -> np.ndarray:
    """ρ (persons/m²) at each run's drawn impact: ``density`` (per flat cell) at ``run_cell``, 0
    outside the grid (cell −1); P(F)·this is the histogram's X of a run."""
    run_cell = np.asarray(run_cell, dtype=np.int64)
    inside = run_cell >= 0
    out = np.zeros(run_cell.size)
    out[inside] = np.asarray(density)[run_cell[inside]]
    return out


def cgrf_estimate(p_crash, planform_m2, shelter_probability: float, sum_x, sum_x2, n_runs):
    """``CGRf_i`` and its Monte Carlo variance from the sums Σ_k X_k, Σ_k X_k² of X = P(F)·ρ over
    the K_i runs: ``c·mean(X)`` and ``c²·s²_X / K_i``, c = P(e|i)|A_i|(1 − P(S))."""
    K = np.asarray(n_runs, dtype=float)
    c = p_crash * np.asarray(planform_m2, dtype=float) * (1.0 - shelter_probability)
    mean_x = sum_x / K
    var_x = np.where(K > 1, (sum_x2 - K * mean_x ** 2) / np.maximum(K - 1, 1), 0.0)
    return c * mean_x, c ** 2 * np.maximum(var_x, 0.0) / K


@njit
def _group_offset(seed, fid):
    """The replicate group of run 0 of flight ``fid`` (run k: ``(offset + k) mod N_GROUPS``)."""
    return min(int(rng.uniform(rng.run_key(seed, fid, GROUP_KEY), 0) * N_GROUPS), N_GROUPS - 1)


@njit
def _run_groups(seed, fids, ks):
    out = np.empty(fids.size, dtype=np.int64)
    for q in range(fids.size):
        out[q] = (_group_offset(seed, fids[q]) + ks[q]) % N_GROUPS
    return out


def run_group(seed: int, flight_id, k) -> np.ndarray:
    """The replicate group (0 … N_GROUPS−1) of run ``k`` of flight ``flight_id`` (arrays broadcast):
    a function of (seed, flight id, run index) only, so of no chunking or thread count."""
    f, kk = np.broadcast_arrays(np.asarray(flight_id, dtype=np.int64), np.asarray(k, dtype=np.int64))
    return _run_groups(np.uint64(seed), np.ascontiguousarray(f).ravel(), np.ascontiguousarray(kk).ravel()
                       ).reshape(f.shape)


#: Columns of the estimator's cell table (one row a cell, so that a run's updates of a cell share
#: its cache lines; a row is first written when a run reaches the cell): the population density
#: (persons/m²), the mark (p + 1 once path p touched the cell; 0 never), the open path's Σ P(F),
#: then the replicate groups' Σ w P(e)|A| P(F) / (|G| K).
_DENS, _MARK, _PATH_PF, _GROUP0 = 0, 1, 2, 3


@njit
def _add_path_runs(p, cell, pf, g, lines, track, piece_m, nrows, ncols, xmin, ymax, csize, coef_g, tab,
                   touched, nt, x_out, sums, scratch_c, scratch_f, layer, dens_layers, dens, sigma, dx, dy, wx, wy):
    """Add the runs of path ``p`` (``cell``, ``pf``, group ``g``, footprints ``lines`` used when
    ``track``) to the cell table ``tab`` (columns :data:`_DENS` …: the open path's per-cell
    Σ P(F), its cells listed in ``touched``, ``nt`` of them, and the replicate groups, ``coef_g``
    = w P(e)|A| / (|G| K) of the path); each run's X = P(F)·ρ into ``x_out`` and the path's
    sums into row p of ``sums`` (Σ X, Σ X², Σ P(F), runs outside the grid); ``piece_m``: the
    length of the pieces a footprint is cut into (:func:`_piece`).  ``layer``: per run, the
    column of ``dens_layers`` (cells, J) whose density ρ it meets (the time of day,
    ``docs/model.md`` §14), −1 for the table's :data:`_DENS`, which a cell takes from ``dens``
    (per flat cell) when first touched.  ``sigma`` > 0 (the track estimator's σ_H): a run scored
    as a point (its footprint a point) adds to the cells of N(impact − (``dx``, ``dy``), σ² I) by
    their integrals (:func:`_point_cells`; ``dx``, ``dy`` its navigation error, ``wx``, ``wy``
    scratch) instead of to its drawn impact's cell.  Returns the new ``nt``."""
    mk = p + 1.0
    sx, sx2, spf, nout = sums[p, 0], sums[p, 1], sums[p, 2], sums[p, 3]
    for q in range(cell.size):
        f = pf[q]
        term = coef_g * f
        gc = _GROUP0 + g[q]
        n = 0
        if track and (lines[0, q] != lines[2, q] or lines[1, q] != lines[3, q]):
            ax, ay, bx, by = _piece(lines[0, q], lines[1, q], lines[2, q], lines[3, q], lines[4, q], piece_m)
            n = _line_cells(ax, ay, bx, by, nrows, ncols, xmin, ymax, csize, scratch_c, scratch_f)
        elif sigma > 0.0:
            n = _point_cells(lines[0, q] - dx[q], lines[1, q] - dy[q], sigma, nrows, ncols, xmin, ymax, csize, wx, wy,
                             scratch_c, scratch_f)
        elif cell[q] >= 0:
            scratch_c[0] = cell[q]
            scratch_f[0] = 1.0
            n = 1
        rho = 0.0
        lay = layer[q]
        for j in range(n):
            c = scratch_c[j]
            fr = scratch_f[j]
            if tab[c, _MARK] == 0.0:  # no path touched the cell before
                tab[c, _DENS] = dens[c]
            rho += fr * (tab[c, _DENS] if lay < 0 else dens_layers[c, lay])
            if tab[c, _MARK] != mk:
                tab[c, _MARK] = mk
                touched[nt] = c
                nt += 1
            tab[c, _PATH_PF] += f * fr
            tab[c, gc] += term * fr
        x = f * rho
        x_out[q] = x
        sx += x
        sx2 += x * x
        spf += f
        if cell[q] < 0:
            nout += 1.0
    sums[p, 0], sums[p, 1], sums[p, 2], sums[p, 3] = sx, sx2, spf, nout
    return nt


@njit
def _add_rows(out, col, rows, values):
    """``out[rows[q], col] += values[q]`` in the order of q (``np.add.at`` on one column)."""
    for q in range(rows.size):
        out[rows[q], col] += values[q]


@njit
def _piece(x0, y0, x1, y1, at, piece_m):
    """The piece of the footprint (x0, y0) → (x1, y1) that holds its point ``at`` (0 … 1): the
    footprint cut into n = max(1, round(length / ``piece_m``)) equal pieces (``piece_m`` ≤ 0 or
    infinite: n = 1, the whole footprint)."""
    length = math.hypot(x1 - x0, y1 - y0)
    n = 1
    if piece_m > 0.0 and length > piece_m:
        n = max(1, int(math.floor(length / piece_m + 0.5)))
    if n == 1:
        return x0, y0, x1, y1
    j = min(int(at * n), n - 1)
    dx, dy = x1 - x0, y1 - y0
    return x0 + dx * (j / n), y0 + dy * (j / n), x0 + dx * ((j + 1) / n), y0 + dy * ((j + 1) / n)


@njit
def _close_path(coef_r, w, tab, touched, nt, log1m, lin, r_out):
    """Close the open path: per touched cell r = P(e)|A|/(|G| K)·Σ P(F) (``coef_r`` times it) into
    ``r_out``, ``w·log1p(−r)`` and ``w·r`` into the grids, its per-cell sums reset."""
    for q in range(nt):
        c = touched[q]
        r = coef_r * tab[c, _PATH_PF]
        r_out[q] = r
        tab[c, _PATH_PF] = 0.0
        log1m[c] += w * math.log1p(-r)
        lin[c] += w * r


@njit
def _max_capacity(lines, cell):
    cap = 1
    for q in range(lines.shape[1]):
        cap = max(cap, _line_capacity(lines[0, q], lines[1, q], lines[2, q], lines[3, q], cell))
    return cap


class PathEstimator:
    """Every estimate of a path simulation from its runs, taken block by block (memory does not
    grow with the run count): per path P(e|i), CGRf and its variance, FN (n = 1 … ``fn_max``),
    Σ P(F) and the runs outside the grid; the IR grids (``log1m_ir`` = Σ_i w_i log1p(−R_I^i),
    ``sum_ir`` = Σ_i w_i R_I^i) and, with ``flight_id``, the replicate grids ``group_ir``.

    :meth:`add` takes consecutive blocks of runs in path and run order (a path's runs may span
    blocks).  ``estimator``: one of :data:`PATH_ESTIMATORS` (``track`` needs the runs'
    footprints); ``piece_m``: its pieces' length; ``nav_sigma_h_m``: σ_H, which ``track`` integrates
    out of the runs it scores as points (it then needs ``flight_id`` and ``seed``, which recompute
    each run's navigation error, :func:`nav_errors`).  ``keep_cells``: keep each path's
    (cells, R_I^i) for :meth:`path_cell_ir` (the volume-aware surrogate).  ``populations``
    (J, rows, cols): the populations of the periods of the day (``docs/model.md`` §14);
    :meth:`add` then takes each run's period (``run_layer``) and its weight for the delivery
    profile (``run_weight``), and the result holds every path's CGRf, its variance and FN from
    each period's runs.  Memory: the cell table and the grids (7 + G floats and 1 int a cell; J
    more with ``populations``) and ~150 bytes a run of a block.
    """

    def __init__(self, n_paths: int, duration_s, n_runs, weight, planform_m2, population, grid, *,
                 failure_rate_per_h: float, fatality_a_j: float, fatality_b: float, shelter_probability: float,
                 fn_max: int, flight_id=None, seed: int = 0, estimator: str = "histogram", keep_cells: bool = False,
                 piece_m: float = 0.0, nav_sigma_h_m: float = 0.0, populations=None):
        if estimator not in PATH_ESTIMATORS:
            raise ValueError(f"path estimator '{estimator}' is not one of {', '.join(PATH_ESTIMATORS)}")
        self.estimator, self.track, self.piece_m = estimator, estimator == "track", float(piece_m)
        # the σ_H that the track estimator integrates out of its point runs (0: none, the histogram)
        self.sigma = float(nav_sigma_h_m) if self.track else 0.0
        if self.sigma < 0.0 or (self.sigma > 0.0 and flight_id is None):
            raise ValueError("the track estimator integrates the navigation error (nav_sigma_h_m ≥ 0) out of the "
                             "runs it scores as points: it needs the flight ids and the seed that drew them")
        self.n_paths, self.grid, self.seed, self.fn_max = int(n_paths), grid, seed, int(fn_max)
        self.T = np.asarray(duration_s, dtype=float)
        self.K = np.asarray(n_runs, dtype=float)
        self.Ki = np.asarray(n_runs, dtype=np.int64)
        self.w = np.asarray(weight, dtype=float)
        self.A = np.asarray(planform_m2, dtype=float)
        self.a, self.b, self.shelter = fatality_a_j, fatality_b, shelter_probability
        self.p_crash = p_crash(failure_rate_per_h, self.T)
        self.ncell = grid.nrows * grid.ncols
        self.dens = np.ascontiguousarray(np.asarray(population, dtype=float).ravel() / grid.cell_area)
        self.coef_r = self.p_crash * self.A / (grid.cell_area * self.K)
        self.coef_g = self.w * self.p_crash * self.A / (grid.cell_area * self.K)
        self.flight_id = None if flight_id is None else np.asarray(flight_id, dtype=np.int64)
        n = self.n_paths
        self.sums = np.zeros((n, 4))  # per path Σ X, Σ X², Σ P(F), runs outside the grid
        self.fn = np.zeros((n, self.fn_max))
        self.log1m, self.lin = np.zeros(self.ncell), np.zeros(self.ncell)
        # the cell table (columns _DENS …; untouched pages stay unallocated, ``reached`` marks the
        # rows written); without flight ids the runs go to one scratch group
        self.tab = np.zeros((self.ncell, _GROUP0 + (N_GROUPS if flight_id is not None else 1)))
        self.reached = np.zeros(self.ncell, dtype=bool)
        self.touched = np.empty(self.ncell, dtype=np.int64)
        self.nt = 0
        self.r_out = np.empty(self.ncell)
        self.seen = np.zeros(n, dtype=np.int64)  # runs added per path
        self.open = 0  # the path whose runs come next
        self.keep_cells = keep_cells
        self.cells: list[tuple[np.ndarray, np.ndarray]] = []
        self.layers, self.by_layer = np.zeros((1, 1)), None
        if populations is not None:
            stack = np.asarray(populations, dtype=float)
            if stack.ndim != 3 or stack.shape[1:] != grid.shape:
                raise ValueError(f"populations has shape {stack.shape}, expected (J, {grid.nrows}, {grid.ncols})")
            self.layers = np.ascontiguousarray(stack.reshape(stack.shape[0], -1).T / grid.cell_area)
            # per path and period: Σ X, Σ X² of the period's runs (X = 0 for the others), FN sums
            self.by_layer = np.zeros((n, stack.shape[0], 2))
            self.fn_by_layer = np.zeros((n, stack.shape[0], self.fn_max))

    def store_attrs(self) -> dict:
        """What a store records of the estimator that made its estimates (:func:`store_estimator`
        reads it back): ``estimator``, ``track_piece_m``, ``nav_sigma_h_m`` and ``seed``."""
        return {"estimator": self.estimator, "track_piece_m": self.piece_m, "nav_sigma_h_m": self.sigma,
                "seed": int(self.seed)}

    def add(self, run_path, run_cell, run_energy, run_area_factor=None, run_line=None, run_layer=None,
            run_weight=None) -> np.ndarray:
        """The next block of runs: path index, impact cell (−1 outside), energy (J), crash area
        over |A_i| (None: 1) and footprint (5, n; needed by ``track``) per run; with
        ``populations``, each run's period (``run_layer``) and weight (``run_weight``, None: 1),
        which multiplies its P(F) in the IR and CGRf and its FN terms.  Returns each run's
        X = P(F)·ρ (persons/m²; weighted), the term of its path's CGRf."""
        from scipy.special import pdtrc  # = scipy.stats.poisson.sf(n − 1, μ), without importing scipy.stats

        run_path = np.asarray(run_path, dtype=np.int64)
        run_cell = np.ascontiguousarray(run_cell, dtype=np.int64)
        if run_path.size == 0:
            return np.zeros(0)
        if run_path[0] < self.open or np.any(np.diff(run_path) < 0):
            raise ValueError("stored runs must be in path order to place them in the replicate groups")
        if self.track and run_line is None:
            raise ValueError("the track estimator needs the runs' footprints (run_line), which this store lacks: "
                             "re-simulate it, or set simulation.path_estimator: histogram")
        if (self.by_layer is None) != (run_layer is None) or (run_weight is not None and run_layer is None):
            raise ValueError("run_layer (and run_weight) go with the estimator's populations")
        pf = np.ascontiguousarray(run_p_fatality(run_energy, run_area_factor, self.a, self.b))
        lines = np.ascontiguousarray(run_line, dtype=np.float64) if self.track else np.zeros((5, 1))
        if run_layer is None:
            layer = np.full(run_path.size, -1, dtype=np.int64)
            mu = point_density(run_cell, self.dens) * (1.0 - self.shelter) * self.A[run_path] * pf
        else:
            layer = np.ascontiguousarray(run_layer, dtype=np.int64)
            if layer.shape != run_path.shape or layer.min() < 0 or layer.max() >= self.layers.shape[1]:
                raise ValueError(f"run_layer must hold one index into the {self.layers.shape[1]} populations a run")
            inside = run_cell >= 0
            rho = np.zeros(run_path.size)
            rho[inside] = self.layers[run_cell[inside], layer[inside]]
            mu = rho * (1.0 - self.shelter) * self.A[run_path] * pf
        v = None if run_weight is None else np.asarray(run_weight, dtype=float)
        pf = pf if v is None else np.ascontiguousarray(pf * v)
        hit = np.flatnonzero(mu > 0.0)  # P(N ≥ n) = 0 where μ = 0
        for n in range(1, self.fn_max + 1):
            tail = pdtrc(n - 1, mu[hit]) * (1.0 if v is None else v[hit])  # × 1.0: bit for bit
            _add_rows(self.fn, n - 1, run_path[hit], tail)
            if run_layer is not None:
                np.add.at(self.fn_by_layer[:, :, n - 1], (run_path[hit], layer[hit]), tail)
        paths, starts = np.unique(run_path, return_index=True)
        dx = dy = np.zeros(1)
        if self.flight_id is not None:
            first = np.repeat(starts - self.seen[paths], np.diff(np.append(starts, run_path.size)))
            k = np.arange(run_path.size) - first  # each run's index within its path
            g = run_group(self.seed, self.flight_id[run_path], k)
            if self.sigma > 0.0:
                point = (lines[0] == lines[2]) & (lines[1] == lines[3])
                dx, dy = nav_errors(self.seed, self.flight_id[run_path], k, self.sigma, point)
        else:
            g = np.zeros(run_path.size, dtype=np.int64)
        cap = _max_capacity(lines, float(self.grid.cell)) if self.track else 1
        patch = smooth_patch_cells(self.sigma, float(self.grid.cell))
        cap = max(cap, patch * patch)
        sc, sf = np.empty(cap, dtype=np.int64), np.empty(cap)
        wx, wy = np.empty(patch), np.empty(patch)
        x = np.empty(run_path.size)
        ends = np.append(starts[1:], run_path.size)
        kw = (int(self.grid.nrows), int(self.grid.ncols), float(self.grid.xmin), float(self.grid.ymax),
              float(self.grid.cell))
        for p, lo, hi in zip(paths, starts, ends):
            p = int(p)
            while self.open < p:  # paths without runs in between (K ≥ 1, so only on bad input)
                self._close()
            self.nt = _add_path_runs(p, run_cell[lo:hi], pf[lo:hi], g[lo:hi], lines[:, lo:hi] if self.track else lines,
                                     self.track, self.piece_m, *kw, float(self.coef_g[p]), self.tab, self.touched,
                                     self.nt, x[lo:hi], self.sums, sc, sf, layer[lo:hi], self.layers, self.dens,
                                     self.sigma, dx[lo:hi] if self.sigma > 0.0 else dx,
                                     dy[lo:hi] if self.sigma > 0.0 else dy, wx, wy)
            self.seen[p] += hi - lo
            if self.seen[p] > self.Ki[p]:
                raise ValueError(f"path {p}: more stored runs than its n_runs ({self.Ki[p]})")
            if self.seen[p] == self.Ki[p]:
                self._close()
        if run_layer is not None:
            np.add.at(self.by_layer[:, :, 0], (run_path, layer), x)
            np.add.at(self.by_layer[:, :, 1], (run_path, layer), x * x)
        return x

    def add_stored(self, runs, lo: int = 0, hi: int | None = None, run_layer=None, run_weight=None) -> np.ndarray:
        """:meth:`add` of stored runs ``lo:hi``: ``runs`` maps the names of :data:`RUN_ARRAYS` to
        arrays (a store's ``runs`` group); those an older store lacks are taken as 1 (area
        factor) or absent (footprints); ``run_layer``, ``run_weight`` as :meth:`add` takes them."""
        def get(k):
            return np.asarray(runs[k][lo:hi]) if k in runs else None

        return self.add(get("run_path"), get("run_cell"), get("run_energy_j"), get("run_area_factor"),
                        stored_lines(runs, lo, hi), run_layer, run_weight)

    def _close(self) -> None:
        p = self.open
        cells = np.sort(self.touched[:self.nt])
        self.touched[:self.nt] = cells  # each cell's grid terms in increasing cell order
        self.reached[cells] = True
        _close_path(float(self.coef_r[p]), float(self.w[p]), self.tab, self.touched, self.nt, self.log1m,
                    self.lin, self.r_out)
        if self.keep_cells:
            self.cells.append((cells.copy(), self.r_out[:self.nt].copy()))
        self.nt = 0
        self.open += 1

    def result(self) -> dict:
        """The estimates (every path's runs must have been added): ``p_crash``, ``cgrf``,
        ``cgrf_var``, ``fn``, ``log1m_ir``, ``sum_ir``, ``group_ir`` (None without flight ids),
        ``n_outside``, ``sum_pf``."""
        if self.open != self.n_paths or np.any(self.seen != self.Ki):
            raise ValueError(f"runs of {self.n_paths - self.open} of {self.n_paths} paths are missing")
        sx, sx2, sum_pf, n_outside = self.sums.T
        cgrf, cgrf_var = cgrf_estimate(self.p_crash, self.A, self.shelter, sx, sx2, self.K)
        fn = np.empty_like(self.fn)
        for n in range(self.fn_max):
            fn[:, n] = self.fn[:, n] * self.p_crash / self.K
        shape = self.grid.shape
        group = None
        if self.flight_id is not None:  # the groups' columns of the reached cells, 0 elsewhere
            idx = np.flatnonzero(self.reached)
            group = np.zeros((N_GROUPS, self.ncell))
            group[:, idx] = self.tab[idx, _GROUP0:].T
        by_layer = {}
        if self.by_layer is not None:  # CGRf_i = Σ_p CGRf_i,p: the mean over all K_i runs of X·1[run in p]
            J = self.by_layer.shape[1]
            pairs = [cgrf_estimate(self.p_crash, self.A, self.shelter, self.by_layer[:, j, 0], self.by_layer[:, j, 1],
                                   self.K) for j in range(J)]
            by_layer = {"cgrf_by_layer": np.stack([c for c, _ in pairs], axis=1),
                        "cgrf_var_by_layer": np.stack([v for _, v in pairs], axis=1),
                        "fn_by_layer": self.fn_by_layer * (self.p_crash / self.K)[:, None, None]}
        return {"p_crash": self.p_crash, "cgrf": cgrf, "cgrf_var": cgrf_var, "fn": fn, **by_layer,
                "log1m_ir": self.log1m.reshape(shape), "sum_ir": self.lin.reshape(shape),
                "group_ir": None if group is None else group.reshape(N_GROUPS, *shape),
                "n_outside": n_outside.astype(np.int64), "sum_pf": np.ascontiguousarray(sum_pf)}

    def path_cell_ir(self):
        """One flight's IR contribution R_I^i(j) per (path i, cell j) it reaches: ``(path, cell, r)``
        sorted by path then cell (needs ``keep_cells``)."""
        if not self.keep_cells:
            raise ValueError("path_cell_ir needs a PathEstimator made with keep_cells=True")
        if not self.cells:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
        up = np.concatenate([np.full(c.size, p, dtype=np.int64) for p, (c, _) in enumerate(self.cells)])
        return up, np.concatenate([c for c, _ in self.cells]), np.concatenate([r for _, r in self.cells])


def store_estimator(attrs, seed: int = 0) -> dict:
    """The keywords of :class:`PathEstimator` (``estimator``, ``piece_m``, ``nav_sigma_h_m``,
    ``seed``) that made a store's estimates, from its attributes (:meth:`PathEstimator.store_attrs`);
    a store written before an attribute was kept: the histogram, whole footprints, no
    navigation error integrated out, the caller's ``seed``."""
    a = dict(attrs)
    return {"estimator": a.get("estimator", "histogram"), "piece_m": float(a.get("track_piece_m", 0.0)),
            "nav_sigma_h_m": float(a.get("nav_sigma_h_m", 0.0)), "seed": int(a.get("seed", seed))}


def estimate_runs(run_path, run_cell, run_energy, n_paths: int, duration_s, n_runs, weight, planform_m2, population,
                  grid, *, failure_rate_per_h: float, fatality_a_j: float, fatality_b: float,
                  shelter_probability: float, fn_max: int, flight_id=None, seed: int = 0, run_area_factor=None,
                  run_line=None, estimator: str = "histogram", piece_m: float = 0.0,
                  nav_sigma_h_m: float = 0.0) -> dict:
    """:meth:`PathEstimator.result` of all the runs at once (arrays as :meth:`PathEstimator.add`
    takes them)."""
    est = PathEstimator(n_paths, duration_s, n_runs, weight, planform_m2, population, grid,
                        failure_rate_per_h=failure_rate_per_h, fatality_a_j=fatality_a_j, fatality_b=fatality_b,
                        shelter_probability=shelter_probability, fn_max=fn_max, flight_id=flight_id, seed=seed,
                        estimator=estimator, piece_m=piece_m, nav_sigma_h_m=nav_sigma_h_m)
    est.add(run_path, run_cell, run_energy, run_area_factor, run_line)
    return est.result()


# ----------------------------------------------------------------------------- the Blom kernel's flights

#: Columns of the Blom kernel's per-thread cell table (one row per grid cell, so that an impact
#: touches one cache line): persons in the cell; the current flight's Σ P(F) in the cell (zero
#: between flights); Σ_i w_i log1p(−R_I^i); Σ_i w_i R_I^i; then, from ``_CELL_GROUP`` on, the
#: N_GROUPS replicate grids Σ_i w_i R_I^i over the runs of each group (``ChunkResult.group_ir``).
_CELL_POP, _CELL_FLIGHT_PF, _CELL_LOG1M_IR, _CELL_SUM_IR = range(4)
_CELL_GROUP = 4
_CELL_COLS = _CELL_GROUP + N_GROUPS
_POISSON_TERMS = 30     # most terms beyond fn_max in a Poisson tail sum
_POISSON_BLOCK = 64    # runs per pass of the Poisson pmf recursion (its scratch stays in L1)
_INV = 1.0 / np.maximum(np.arange(200, dtype=np.float64), 1.0)  # 1/m, so the tail loop has no division


@njit
def _poisson_tails(mu, nm, fn, i, t):
    """Add ``Σ_k P(Poisson(mu[k]) >= n)`` over the first ``nm`` runs to ``fn[i, n-1]``, n = 1..fn_max.

    ``mu``: (≥ nm,) Poisson means; ``fn``: (n_flights, fn_max) accumulator, row ``i`` the flight's;
    ``t``: scratch of shape (≥ fn_max + ``_POISSON_TERMS`` + 1, B), any B ≥ 1 (the kernel's:
    ``_POISSON_BLOCK``): the runs are taken B at a time, so the scratch does not grow with K.

    n = 1 is ``−expm1(−μ)``; n ≥ 2 sums each run's pmf backwards from the largest term kept:
    terms beyond n = fn_max are added until, for the largest μ of the flight, they fall below
    1e-17 of the fn_max term (at most ``_POISSON_TERMS``), so the relative truncation error of
    every tail is below about 1e-16.  The pmf recursion runs over a block of runs at once, one
    term at a time (SIMD loops over the runs); every sum over the runs is taken in run order,
    so the result does not depend on B.
    """
    n_max = fn.shape[1]
    if nm == 0:
        return
    mu_max = 0.0
    for k in range(nm):
        mu_max = max(mu_max, mu[k])
    top = n_max
    ratio = 1.0
    while top < n_max + _POISSON_TERMS and ratio > 1e-17:
        top += 1
        ratio *= mu_max * _INV[top]
    if n_max == 1:
        top = 1
    acc = np.zeros(n_max + 1)  # acc[m]: Σ_k P(Poisson(μ_k) >= m), in run order
    s1 = 0.0
    B = t.shape[1]
    tail = t[0]
    for b0 in range(0, nm, B):
        nb = min(B, nm - b0)
        mb = mu[b0:b0 + nb]
        for j in range(nb):
            em = math.expm1(-mb[j])
            s1 -= em
            t[0, j] = 1.0 + em  # exp(-mu)
        for m in range(1, top + 1):
            inv = _INV[m]
            for j in range(nb):
                t[m, j] = t[m - 1, j] * mb[j] * inv
        for j in range(nb):
            tail[j] = 0.0
        for m in range(top, 1, -1):
            for j in range(nb):
                tail[j] += t[m, j]
            if m <= n_max:
                a = acc[m]
                for j in range(nb):
                    a += tail[j]
                acc[m] = a
    fn[i, 0] += s1
    for m in range(2, n_max + 1):
        fn[i, m - 1] += acc[m]


@njit
def _log1m(r):
    """``log1p(−r)`` for 0 ≤ r < 1; below 1e-4 its series to r⁴ (relative error < 2e-17)."""
    if r < 1e-4:
        return -r * (1.0 + r * (0.5 + r * (1.0 / 3.0 + r * 0.25)))
    return math.log1p(-r)


@njit
def _score_runs(model, grid, i, K, planform, population, x, y, vx, vy, vz, mass, mode, glide_area, glide, mu_row, o,
                impact_cell, p_fatal, fn, terms, energy, pf_work):
    """Impacts of the K descended runs of flight ``i`` of the Blom kernel (entries ``o .. o+K-1`` of
    the run rows: impact ``x``, ``y`` (m), velocity ``vx``, ``vy``, ``vz`` (m/s), ``mass`` (kg),
    descent ``mode`` and, for a run whose mode is ``glide``, its crash area ``glide_area`` (m²)).

    ``model``: the kernel's model tuple (fatality model, shelter probability); ``grid``: the
    kernel's grid tuple; ``planform``: |A_i| (m²); ``population``: persons per flat cell;
    fills ``impact_cell[o:o+K]`` (flat cell, -1 outside) and ``p_fatal[o:o+K]`` (P(F), for a glide times
    its crash area over |A_i|: the weight of the run in every estimator), adds the
    flight's FN sums to ``fn[i]`` (:func:`_poisson_tails`, scratch ``terms``), uses ``mu_row``,
    ``energy`` (≥ K) and ``pf_work`` ((3, ≥ K), for
    :func:`uastpr.physics.fatality._p_fatality_many`) as scratch.  Returns (n_outside, Σ P(F), Σ X, Σ X²)
    with X = P(F)·ρ.
    """
    fa, fb = model.fatality_a_j, model.fatality_b
    unshelt = 1.0 - model.shelter_probability
    nrows, ncols, xmin, ymax, cell = grid.nrows, grid.ncols, grid.xmin, grid.ymax, grid.cell
    mus = mu_row[o:o + K]
    nm = 0
    n_out = 0
    s_pf = 0.0
    s_x = 0.0
    s_x2 = 0.0
    area = cell * cell
    # pass 1: every run's cell (a SIMD loop), then its persons gathered into mus (overwritten by
    # pass 3) by a loop short enough that many cache misses into the cell table are in flight at once
    for k in range(o, o + K):
        xi = x[k]
        yi = y[k]
        col = int(math.floor((xi - xmin) / cell))
        row = int(math.floor((ymax - yi) / cell))
        inside = (0 <= col) & (col < ncols) & (0 <= row) & (row < nrows)
        impact_cell[k] = row * ncols + col if inside else -1
    for k in range(o, o + K):
        c = impact_cell[k]
        if c >= 0:
            mus[k - o] = population[c]
        else:
            n_out += 1
    # pass 2: impact energies, and their P(F) into p_fatal by the vectorised formula
    for k in range(o, o + K):
        vxk, vyk, vzk = vx[k], vy[k], vz[k]
        energy[k - o] = 0.5 * mass[k] * (vxk ** 2 + vyk ** 2 + vzk ** 2)
    _p_fatality_many(energy[:K], fa, fb, p_fatal[o:o + K], pf_work)
    # pass 3: a glide's own crash area, the CGRf sums and the Poisson means (into mus)
    for k in range(o, o + K):
        pf = p_fatal[k]
        if mode[k] == glide:  # a glide's crash area is its own (docs/model.md §5)
            pf *= glide_area[k] / planform
        persons = mus[k - o]
        p_fatal[k] = pf
        s_pf += pf
        if impact_cell[k] >= 0:
            dens = persons / area
            xk = pf * dens
            s_x += xk
            s_x2 += xk * xk
            mu = dens * unshelt * planform * pf
            if mu > 0.0:
                mus[nm] = mu
                nm += 1
    _poisson_tails(mus, nm, fn, i, terms)
    return n_out, s_pf, s_x, s_x2


@njit
def _spread_runs(model, grid, K, sums, population, x, y, x0, y0, xn, yn, o, p_fatal, coef, w, g, touched, wx, wy):
    """The smoothed estimator's per-cell sums of one flight's K descended runs of the Blom kernel
    (entries ``o .. o+K-1`` of the run rows, ``p_fatal`` from :func:`_score_runs`).

    Run k's impact without its horizontal navigation error, ``s_k − δ_k`` (``s_k`` = (``x``,
    ``y``); ``δ_k`` = the perturbed (``x0``, ``y0``) minus the nominal (``xn``, ``yn``) failure
    position), is the centre of N(·, σ_H² I); the run adds ``P(F_k)·W_kj`` to cell j's
    ``_CELL_FLIGHT_PF`` and ``w·coef·P(F_k)·W_kj`` to its replicate group's column (``g``: the
    column of run 0's group), ``W_kj`` the separable cell integrals (:func:`_axis_weights`).  The
    flight's ``log1p`` and sum terms are then added per cell touched, as :func:`_add_flight_cells`
    does (``coef`` = P(e|i)|A_i|/(|G| K_i), ``w`` the flight's weight w_i).  ``population``:
    persons per flat cell the flight meets.
    ``touched`` (≥ K·``smooth_patch_cells``² or the cell count), ``wx``, ``wy``
    (≥ ``smooth_patch_cells``): scratch.  Returns (Σ X, Σ X²) with X_k = P(F_k)·Σ_j W_kj ρ_j.
    """
    nrows, ncols, xmin, ymax, cell = grid.nrows, grid.ncols, grid.xmin, grid.ymax, grid.cell
    sigma = model.nav_sigma_h_m
    area = cell * cell
    wcoef = w * coef
    s_x = 0.0
    s_x2 = 0.0
    nt = 0
    for k in range(o, o + K):
        pf = p_fatal[k]
        if pf > 0.0:
            ux = x[k] - (x0[k] - xn[k])
            uy = y[k] - (y0[k] - yn[k])
            c0, mx = _axis_weights(ux, xmin, cell, ncols, sigma, wx)
            # rows count down from ymax: the axis of −y from −ymax (the normal is symmetric), so
            # that cell j is row j, with the histogram's floor((ymax − y)/cell) at σ_H = 0
            r0, my = _axis_weights(-uy, -ymax, cell, nrows, sigma, wy)
            wg = wcoef * pf
            dens = 0.0
            for a in range(my):
                base = (r0 + a) * ncols + c0
                pa = pf * wy[a]
                ga = wg * wy[a]
                for b in range(mx):
                    v = pa * wx[b]
                    if v > 0.0:
                        c = base + b
                        if sums[c, _CELL_FLIGHT_PF] == 0.0:
                            touched[nt] = c
                            nt += 1
                        sums[c, _CELL_FLIGHT_PF] += v
                        sums[c, g] += ga * wx[b]
                        dens += wy[a] * wx[b] * population[c]
            xk = pf * dens / area
            s_x += xk
            s_x2 += xk * xk
        g += 1
        if g == _CELL_COLS:
            g = _CELL_GROUP
    _close_flight(sums, touched, nt, coef, w)
    return s_x, s_x2


@njit
def _add_flight_cells(sums, impact_cell, p_fatal, o, K, coef, w, g, touched):
    """The histogram's per-cell sums of one flight's K runs of the Blom kernel (entries ``o ..
    o+K-1`` of ``impact_cell`` and ``p_fatal``, from :func:`_score_runs`) in its cell table
    ``sums``: each run's P(F) into its cell's ``_CELL_FLIGHT_PF`` and ``w·coef·P(F)`` into its
    replicate group's column (``g``: run 0's column, then one up per run, wrapping), then per cell
    touched R = ``coef``·Σ P(F), ``w·log1p(−R)`` and ``w·R`` into the grid columns, the flight's
    sums reset (``coef`` = P(e|i)|A_i|/(|G| K_i), ``w`` = w_i; ``touched`` (≥ K): scratch)."""
    wcoef = w * coef
    nt = 0
    for k in range(o, o + K):
        c = impact_cell[k]
        pf = p_fatal[k]
        if c >= 0 and pf > 0.0:
            if sums[c, _CELL_FLIGHT_PF] == 0.0:
                touched[nt] = c
                nt += 1
            sums[c, _CELL_FLIGHT_PF] += pf
            sums[c, g] += wcoef * pf
        g += 1
        if g == _CELL_COLS:
            g = _CELL_GROUP
    _close_flight(sums, touched, nt, coef, w)


@njit
def _close_flight(sums, touched, nt, coef, w):
    """Close a flight of the Blom kernel: per cell it touched (``touched[:nt]``) R = ``coef``·Σ P(F),
    ``w·log1p(−R)`` and ``w·R`` into the cell table's grid columns, its Σ P(F) reset."""
    for q in range(nt):
        c = touched[q]
        r = coef * sums[c, _CELL_FLIGHT_PF]
        sums[c, _CELL_FLIGHT_PF] = 0.0
        sums[c, _CELL_LOG1M_IR] += w * _log1m(r)
        sums[c, _CELL_SUM_IR] += w * r
