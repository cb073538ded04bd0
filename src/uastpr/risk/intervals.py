"""Monte Carlo intervals of the IR-grid indicators from the replicate groups (``docs/model.md`` §6.6, §6.9).

The G replicate grids of a simulation (:attr:`uastpr.risk.simulate.ChunkResult.group_ir`: group
g's Σ_i w_i R_I^i over its runs, the groups independent) give: per cell, the variance of the sum
form (:func:`cell_variance`) and the probability of lying above a level (:func:`p_above`); the SE
of a weighted count of cells above a level, cells independent or correlated by the smoothed
estimator's kernel (:func:`contour_se`, :func:`kernel_correlation`, :func:`bvn_cdf`) or, for the
track estimator's cells correlated along its footprints, by the delete-d jackknife of
half-samples (:func:`contour_jackknife`); the delete-one-group :func:`jackknife` of a smooth
statistic (IR max, :func:`ir_max_interval`).  :func:`level_se` picks the contour interval of an
estimator as :func:`uastpr.risk.indicators.compute` does.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .._numba import njit


def t95(df: int) -> float:
    """The 97.5 % quantile of Student's t with ``df`` degrees of freedom (a two-sided 95 % interval)."""
    from scipy.special import stdtrit  # scipy.stats.t.ppf's own function, without importing scipy.stats

    return float(stdtrit(df, 0.975))


def jackknife(stat, group_ir: np.ndarray) -> dict:
    """Delete-one-group jackknife of ``stat`` over G replicate grids (``docs/model.md`` §6.6).

    ``group_ir``: (G, nrows, ncols), group g's Σ_i w_i R_I^i over its runs (the groups sum to
    the full sum form); ``stat``: an IR grid → a 1-D array of statistics.  Replicate ``−g`` is
    the IR of the other G−1 groups, ``−expm1(−G/(G−1)·(S − S_g))`` with S = Σ_g S_g, so it
    holds (G−1)/G of every flight's runs.  Returns ``se`` = ((G−1)/G Σ_g (θ_{−g} − θ̄)²)^½,
    ``bias`` = (G−1)(θ̄ − θ(S)), ``df`` = G − 1 and ``replicates`` (G × statistics).  Valid for
    statistics smooth in the grid (IR max at a distinct peak); not for counts of cells above a
    level, whose SE it overstates (1.6× at G = 10, tested): those use :func:`cell_variance` or
    the delete-d :func:`contour_jackknife`.
    """
    G = int(group_ir.shape[0])
    if G < 2:
        raise ValueError("the jackknife needs at least two replicate groups")
    total = group_ir.sum(axis=0)
    full = np.asarray(stat(-np.expm1(-total)), dtype=float)
    thetas = np.array([stat(-np.expm1(-(total - group_ir[g]) * (G / (G - 1)))) for g in range(G)], dtype=float)
    mean = thetas.mean(axis=0)
    var = (G - 1) / G * np.sum((thetas - mean) ** 2, axis=0)
    return {"se": np.sqrt(var), "bias": (G - 1) * (mean - full), "df": G - 1, "replicates": thetas}


def cell_variance(group_ir: np.ndarray) -> np.ndarray:
    """Per cell, the Monte Carlo variance of the sum form S_j = Σ_g S_gj from the G independent
    groups: ``G/(G−1) Σ_g (S_gj − S_j/G)²`` (unbiased; one group's grid in memory at a time)."""
    G = int(group_ir.shape[0])
    if G < 2:
        raise ValueError("the cell variance needs at least two replicate groups")
    mean = group_ir.sum(axis=0) / G
    acc = np.zeros_like(mean)
    for g in range(G):
        acc += (group_ir[g] - mean) ** 2
    return G / (G - 1) * acc


def group_correlation(group_ir: np.ndarray, mask: np.ndarray, offsets) -> list[float]:
    """The replicate groups' correlation of two cells an offset (Δr, Δc) ≥ 0 apart, averaged over
    the cells j of ``mask`` (``docs/model.md`` §6.6: the check of :func:`kernel_correlation` on a
    run's own grids).  Per pair the sample correlation r of the G groups' values, corrected for
    its bias by Olkin and Pratt's r (1 + (1 − r²)/(2(G − 3))); pairs where a cell has no variance
    are left out.  One group's grid in memory at a time."""
    G = int(group_ir.shape[0])
    mean = group_ir.sum(axis=0) / G
    ny, nx = mask.shape
    ss = np.zeros(mask.shape)
    prods = [np.zeros(int(mask[:ny - dr, :nx - dc].sum())) for dr, dc in offsets]
    for g in range(G):
        d = group_ir[g] - mean
        ss += d * d
        for (dr, dc), acc in zip(offsets, prods):
            m = mask[:ny - dr, :nx - dc]
            acc += d[:ny - dr, :nx - dc][m] * d[dr:, dc:][m]
    out = []
    for (dr, dc), acc in zip(offsets, prods):
        m = mask[:ny - dr, :nx - dc]
        den = np.sqrt(ss[:ny - dr, :nx - dc][m] * ss[dr:, dc:][m])
        r = acc[den > 0] / den[den > 0]
        out.append(float(np.mean(r * (1.0 + (1.0 - r * r) / (2.0 * (G - 3))))) if r.size else math.nan)
    return out


def p_above(ir: np.ndarray, var_sum: np.ndarray, level: float, df: int) -> np.ndarray:
    """Per cell, the probability that the cell's estimate lies above ``level``: Student's t with
    ``df`` degrees of freedom at (IR_j − level)/SE_j, SE_j = (1 − IR_j)·√var_sum_j (the IR's
    derivative in the sum form); a cell with no variance is above or not, 1 or 0."""
    from scipy.special import stdtr  # scipy.stats.t.cdf's own function

    se = (1.0 - ir) * np.sqrt(var_sum)
    out = (ir > level).astype(float)
    pos = se > 0
    out[pos] = stdtr(df, (ir[pos] - level) / se[pos])
    return out


#: Smallest kernel correlation ρ(Δ) of two cells that :func:`contour_se` keeps (``docs/model.md`` §6.6).
RHO_MIN = 1e-4
#: Smallest p_j(1 − p_j) of a cell whose covariances with its neighbours :func:`contour_se` sums
#: (the t tails make most cells of a grid exceed 1e-12; leaving out those below 1e-9 changed no
#: SE by 0.2 % on a 1,600 × 1,800 grid, and halves the time).
Q_MIN = 1e-9


def kernel_correlation(sigma_m: float, cell_m: float) -> dict:
    """The correlation of two cells' smoothed estimates a cell offset Δ = (Δr, Δc) apart
    (``docs/model.md`` §6.6): ρ(Δ) = c(Δr) c(Δc) / c(0)², c(d) = ∫ w_0(u) w_d(u) du the overlap of
    the 1-D cell integrals w_d(u) = Φ(((d+1)h − u)/σ) − Φ((dh − u)/σ) of N(u, σ²) (h = ``cell_m``),
    in closed form the second difference c(d) = Ψ((d+1)h) − 2Ψ(dh) + Ψ((d−1)h) of
    Ψ(t) = tΦ(t/s) + sφ(t/s), s = σ√2.  Returns {Δ: ρ} over the offsets of one half-plane
    (Δr > 0, or Δr = 0 and Δc > 0) with ρ ≥ :data:`RHO_MIN`; empty for σ = 0 (the histogram)."""
    from scipy.special import ndtr  # Φ, as scipy.stats.norm.cdf computes it (importing scipy.stats costs ~0.6 s a job)

    if sigma_m <= 0.0:
        return {}
    s = sigma_m * math.sqrt(2.0)

    def psi(t):
        z = np.float64(t / s)
        return t * ndtr(z) + s * (np.exp(-z ** 2 / 2.0) / np.sqrt(2.0 * np.pi))  # φ as scipy.stats.norm.pdf

    def c(d):
        return psi((d + 1) * cell_m) - 2.0 * psi(d * cell_m) + psi((d - 1) * cell_m)

    ratio = [1.0]  # the 1-D ratios c(d)/c(0) while ≥ RHO_MIN
    while (r := float(c(len(ratio)) / c(0))) >= RHO_MIN:
        ratio.append(r)
    n = len(ratio)
    return {(dr, dc): float(ratio[dr] * ratio[abs(dc)])
            for dr in range(n) for dc in range(-n + 1, n)
            if (dr > 0 or dc > 0) and ratio[dr] * ratio[abs(dc)] >= RHO_MIN}


def bvn_cdf(x: np.ndarray, y: np.ndarray, rho: float) -> np.ndarray:
    """Φ₂(x, y; ρ) = P(X < x, Y < y) of a standard bivariate normal with correlation ``rho``
    (a scalar), elementwise: Genz's (2004) Gauss–Legendre forms of the Drezner–Wesolowsky
    integral (6, 12 or 20 points for |ρ| < 0.3, 0.75, else; |ρ| ≥ 0.925 by the expansion of
    1 − ρ²); within 2e-16 of scipy's ``multivariate_normal.cdf`` on random points."""
    from scipy.special import ndtr

    h = -np.asarray(x, dtype=float)
    k = -np.asarray(y, dtype=float)
    n = 6 if abs(rho) < 0.3 else 12 if abs(rho) < 0.75 else 20
    nodes, w = np.polynomial.legendre.leggauss(n)
    hk = h * k
    if abs(rho) < 0.925:
        hs = (h * h + k * k) / 2.0
        asr = math.asin(rho)
        bvn = np.zeros(np.broadcast(h, k).shape)
        for xi, wi in zip(nodes, w):
            sn = math.sin(asr * (1.0 + xi) / 2.0)
            bvn += wi * np.exp((sn * hk - hs) / (1.0 - sn * sn))
        return np.clip(bvn * asr / (4.0 * math.pi) + ndtr(-h) * ndtr(-k), 0.0, 1.0)
    if rho < 0:
        k = -k
        hk = -hk
    bvn = np.zeros(np.broadcast(h, k).shape)
    if abs(rho) < 1.0:
        a_s = (1.0 - rho) * (1.0 + rho)
        a = math.sqrt(a_s)
        bs = (h - k) ** 2
        c = (4.0 - hk) / 8.0
        d = (12.0 - hk) / 16.0
        e = -(bs / a_s + hk) / 2.0
        bvn = np.where(e > -100, a * np.exp(np.maximum(e, -100))
                       * (1.0 - c * (bs - a_s) * (1.0 - d * bs / 5.0) / 3.0 + c * d * a_s * a_s / 5.0), 0.0)
        b = np.sqrt(bs)
        sp = math.sqrt(2.0 * math.pi) * ndtr(-b / a)
        bvn = bvn - np.where(hk > -100, np.exp(-np.maximum(hk, -100) / 2.0) * sp * b
                             * (1.0 - c * bs * (1.0 - d * bs / 5.0) / 3.0), 0.0)
        a /= 2.0
        for xi, wi in zip(nodes, w):
            xs = (a * (1.0 + xi)) ** 2
            rs = math.sqrt(1.0 - xs)
            e = -(bs / xs + hk) / 2.0
            sp = 1.0 + c * xs * (1.0 + d * xs)
            ep = np.exp(-hk * xs / (2.0 * (1.0 + rs) ** 2)) / rs
            bvn = bvn + np.where(e > -100, a * wi * np.exp(np.maximum(e, -100)) * (ep - sp), 0.0)
        bvn = -bvn / (2.0 * math.pi)
    if rho > 0:
        bvn = bvn + ndtr(-np.maximum(h, k))
    else:
        bvn = -bvn + np.maximum(ndtr(-h) - ndtr(-k), 0.0)
    return np.clip(bvn, 0.0, 1.0)


def contour_se(ir: np.ndarray, var_sum: np.ndarray, level: float, df: int, weights: dict,
               rho: dict | None = None) -> dict:
    """Standard errors of Σ_j a_j 1[IR_j > level] for each array a of ``weights`` (cell areas,
    residents, masked to the service disc, …), p_j = :func:`p_above` (``docs/model.md`` §6.6).

    Without ``rho`` (the histogram: a run hits one cell) the cells' estimates are independent and
    Var = Σ_j a_j² p_j (1 − p_j).  With ``rho`` (:func:`kernel_correlation`, the smoothed
    estimator) the pairs of cells Δ apart add 2 Σ_j a_j a_{j+Δ} [Φ₂(z_j, z_{j+Δ}; ρ(Δ)) − p_j p_{j+Δ}]
    (a Gaussian copula, z_j = Φ⁻¹(p_j) the normal score of the t probability, :func:`bvn_cdf`),
    over the cells with p_j (1 − p_j) > :data:`Q_MIN` and their neighbours."""
    from scipy.special import ndtri

    p = p_above(ir, var_sum, level, df)
    q = p * (1.0 - p)
    var = {k: float(np.sum(q * np.asarray(a, dtype=float) ** 2)) for k, a in weights.items()}
    if rho:
        nrows, ncols = ir.shape
        flat = np.flatnonzero(q > Q_MIN)  # the crossing cells, row-major
        z = ndtri(p.ravel()[flat])
        pc = p.ravel()[flat]
        a = np.stack([np.broadcast_to(np.asarray(w, dtype=float), ir.shape).ravel()[flat] for w in weights.values()])
        col = flat % ncols
        index = np.full(ir.size, -1, dtype=np.int64)  # cell → its place among the crossing cells
        index[flat] = np.arange(flat.size)
        off = np.zeros(len(weights))
        for (dr, dc), r in rho.items():
            j = np.flatnonzero((flat < (nrows - dr) * ncols) & (col + dc >= 0) & (col + dc < ncols))
            k = index[flat[j] + dr * ncols + dc]
            j, k = j[k >= 0], k[k >= 0]
            off += (a[:, j] * a[:, k]) @ (bvn_cdf(z[j], z[k], r) - pc[j] * pc[k])
        var = {name: v + 2.0 * float(o) for (name, v), o in zip(var.items(), off)}
    return {k: math.sqrt(max(v, 0.0)) for k, v in var.items()}


def contour_keep(G: int) -> int:
    """The replicate groups each subset of :func:`contour_jackknife` keeps: half of them, ⌊G/2⌋."""
    return max(1, G // 2)


def contour_jackknife(group_ir: np.ndarray, levels, weights: dict, keep: int | None = None) -> dict:
    """SEs of Σ_j a_j 1[IR_j > level] for each level of ``levels`` and array a of ``weights``: the
    track estimator's contour interval (its cells correlated along the footprints), the delete-d
    jackknife over the G replicate grids (Shao and Wu 1989; ``docs/model.md`` §6.9).  Each subset S
    of m = ``keep`` groups (default :func:`contour_keep`; m = G − 1: :func:`jackknife`) gives the
    grid −expm1(−(G/m)·Σ_{g∈S} S_g) and θ_S; Var = m/(G − m)·mean_S (θ_S − θ̄)².  Half-samples move
    each cell as an independent Monte Carlo would; deleting one group moves it by ~σ/√G, flips only
    the cells that close to the level and overstates a count's SE (1.7× at G = 10, tests).  Only the
    cells whose subset grids can lie on both sides of a level are summed per subset (the others add
    one constant to every θ_S), compared in the sum form; sums in group order.  Returns {level:
    {name: se}}; t with G − 1 df."""
    G = int(group_ir.shape[0])
    m = contour_keep(G) if keep is None else int(keep)
    if G < 2 or not 1 <= m < G:
        raise ValueError(f"the delete-d jackknife needs G >= 2 groups and 1 <= keep < G (G = {G}, keep = {m})")
    flat = group_ir.reshape(G, -1)
    arrays = [np.broadcast_to(np.asarray(a, dtype=float), group_ir.shape[1:]).ravel() for a in weights.values()]
    subsets = np.array(list(itertools.combinations(range(G), m)), dtype=np.int64)
    scale = G / m
    # a subset's grid lies above the level where its sum form does, −expm1(−(G/m)·s) > level ⟺
    # (G/m)·s > −log1p(−level); every subset sum of a cell lies in [m·min_g, m·max_g], widened by
    # a margin far above the rounding of m additions
    low, high = G * flat.min(axis=0) * (1.0 - 1e-9), G * flat.max(axis=0) * (1.0 + 1e-9)
    out = {}
    for lv in levels:
        level_sum = -math.log1p(-lv)
        cand = np.flatnonzero((low <= level_sum) & (high > level_sum))
        v = np.ascontiguousarray(flat[:, cand])
        a = np.ascontiguousarray(np.stack([x[cand] for x in arrays])) if arrays else np.empty((0, cand.size))
        theta = _subset_thetas(v, a, subsets, scale, level_sum)
        var = m / (G - m) * np.mean((theta - theta.mean(axis=0)) ** 2, axis=0)
        out[lv] = {k: float(math.sqrt(x)) for k, x in zip(weights, var)}
    return out


@njit
def _block_sum(a, idx, lo, n):
    """NumPy's pairwise summation of a[idx[lo:lo + n]], a block of at most 128 (eight lanes;
    below 8, in order)."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[idx[i]]
        return res
    r0, r1, r2, r3 = a[idx[lo]], a[idx[lo + 1]], a[idx[lo + 2]], a[idx[lo + 3]]
    r4, r5, r6, r7 = a[idx[lo + 4]], a[idx[lo + 5]], a[idx[lo + 6]], a[idx[lo + 7]]
    i = lo + 8
    stop = lo + n - n % 8
    while i < stop:
        r0 += a[idx[i]]
        r1 += a[idx[i + 1]]
        r2 += a[idx[i + 2]]
        r3 += a[idx[i + 3]]
        r4 += a[idx[i + 4]]
        r5 += a[idx[i + 5]]
        r6 += a[idx[i + 6]]
        r7 += a[idx[i + 7]]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < lo + n:
        res += a[idx[i]]
        i += 1
    return res


@njit
def _pairwise_sum(a, idx, lo, n):
    """Σ a[idx[lo:lo + n]] in the order of NumPy's ``a[idx[lo:lo + n]].sum()``, its pairwise
    summation of a contiguous float64 array: blocks of at most 128 (:func:`_block_sum`), above
    that the two halves added, the first a multiple of 8; so a kernel's sum equals NumPy's bit
    for bit (tested).  The halving runs on an explicit stack: a cached Numba function must not
    call itself (numba#6061, a segfault on loading it)."""
    if n <= 128:
        return _block_sum(a, idx, lo, n)
    at = np.empty(64, dtype=np.int64)  # each open call's start, length, state and left half's sum
    size = np.empty(64, dtype=np.int64)
    stage = np.empty(64, dtype=np.int64)
    left = np.empty(64)
    at[0], size[0], stage[0] = lo, n, 0
    sp = 1
    val = 0.0
    done = False  # val holds a finished call's sum, to hand to the call below it
    while True:
        t = sp - 1
        if done:
            if stage[t] == 1:  # its left half: now the right
                left[t] = val
                stage[t] = 2
                half = size[t] // 2
                half -= half % 8
                at[sp], size[sp], stage[sp] = at[t] + half, size[t] - half, 0
                sp += 1
                done = False
            else:
                val = left[t] + val
                sp -= 1
                if sp == 0:
                    return val
            continue
        if size[t] <= 128:
            val = _block_sum(a, idx, at[t], size[t])
            sp -= 1
            if sp == 0:
                return val
            done = True
            continue
        half = size[t] // 2
        half -= half % 8
        stage[t] = 1
        at[sp], size[sp], stage[sp] = at[t], half, 0
        sp += 1


def array_sum(a: np.ndarray) -> float:
    """``a.sum()`` of a 1-D float64 array through :func:`_pairwise_sum` (its test's handle)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return float(_sum_all(a, np.arange(a.size)))


@njit
def _sum_all(a, idx):
    return 0.0 + _pairwise_sum(a, idx, 0, idx.size)


@njit
def _subset_thetas(v, a, subsets, scale, level_sum):
    """θ_S of :func:`contour_jackknife` for every subset S (a row of ``subsets``, in
    lexicographic order): Σ_{j: scale·Σ_{g∈S} v_gj > level_sum} a_xj for each row x of ``a``.
    The subset sums are taken in group order, each prefix shared by the subsets that start with
    it, and the sums over the cells above in NumPy's order: the values of the NumPy loop it
    replaced, bit for bit."""
    nsub, m = subsets.shape
    k, n = a.shape
    part = np.empty((max(m - 1, 1), n))
    above = np.empty(n, dtype=np.int64)
    theta = np.empty((nsub, k))
    prev = np.full(m, -1, dtype=np.int64)
    for q in range(nsub):
        d = 0
        while d < m - 1 and subsets[q, d] == prev[d]:
            d += 1
        for depth in range(d, m - 1):  # the prefix sums this subset does not share with the last
            g = subsets[q, depth]
            if depth == 0:
                for j in range(n):
                    part[0, j] = v[g, j]
            else:
                for j in range(n):
                    part[depth, j] = part[depth - 1, j] + v[g, j]
            prev[depth] = g
        g = subsets[q, m - 1]
        count = 0
        for j in range(n):  # every cell's index written, the count advanced past those above: no branch
            s = v[g, j] if m == 1 else part[m - 2, j] + v[g, j]
            above[count] = j
            count += scale * s > level_sum
        for x in range(k):
            theta[q, x] = 0.0 + _pairwise_sum(a[x], above, 0, count)
    return theta


def level_se(ir: np.ndarray, group_ir: np.ndarray, level: float, weights: dict, estimator: str = "histogram",
             var_sum: np.ndarray | None = None) -> tuple[dict, float]:
    """(SEs of Σ_j a_j 1[IR_j > level] for each array of ``weights``, the t quantile of their 95 %
    interval) as :func:`compute` makes them: :func:`contour_jackknife` for the track estimator,
    else :func:`contour_se` with independent cells (``var_sum``: :func:`cell_variance`, made here
    if not given) and 1.96."""
    G = int(group_ir.shape[0])
    if estimator == "track":
        return contour_jackknife(group_ir, [level], weights)[level], t95(G - 1)
    var_sum = cell_variance(group_ir) if var_sum is None else var_sum
    return contour_se(ir, var_sum, level, G - 1, weights), 1.96


def interval(value: float, se: float, t: float, hi: float = math.inf) -> list[float]:
    """value ± t·se, clipped to [0, hi] (a non-negative indicator)."""
    return [max(value - t * se, 0.0), min(value + t * se, hi)]


def ir_max_interval(ir_max: float, group_ir: np.ndarray) -> tuple[float, list[float], float]:
    """(SE, 95 % interval, t quantile) of IR max from the replicate grids: the delete-one-group
    :func:`jackknife` of the grid maximum, t with G − 1 degrees of freedom."""
    res = jackknife(lambda x: np.array([x.max()]), group_ir)
    t = t95(res["df"])
    se = float(res["se"][0])
    return se, interval(ir_max, se, t), t
