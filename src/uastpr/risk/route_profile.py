"""Risk profile of a route: the share of its CGRf contributed per 100 m of track.

The crash estimator of a path (:mod:`uastpr.risk.simulate`) is
``CGRf = P(e)|A|(1 − P(S))/K · Σ_k X_k`` with ``X_k = P(F_k) ρ(s_k)`` over its K runs.  Run
k fails at ``t_k = u_k T`` (draw :data:`uastpr.risk.simulate.DRAW_FAILURE_TIME` of its key), at
distance ``d_k`` from the hub along the route: the nominal profile's horizontal distance
flown by ``t_k`` (:func:`track_distance`), folded back on the inbound leg (the round trip
flies the same track twice; ``d`` runs from 0 at the hub to the route length ``L`` at the
destination).  Bin b = ``[b·Δ, (b+1)·Δ)`` (Δ = 100 m; the last bin ends at L) then gets

* its CGRf contribution ``c_b = P(e)|A|(1 − P(S))/K · Σ_{k: d_k ∈ b} X_k`` (Σ_b c_b = CGRf);
* its share ``s_b = Σ_{k ∈ b} X_k / Σ_k X_k`` (Σ_b s_b = 1), a ratio estimator with the
  delta-method standard error ``se(s_b)² = Σ_k (X_k (1[k ∈ b] − s_b))² / (Σ_k X_k)²``.

Hover ascent and descent happen above the hub and the destination (d = 0 and d = L), so the
first and last bins hold their runs; in level cruise over a uniform population the profile
is flat (tested).

The runs are a He simulation's stored runs (``sim.zarr``: path, impact cell and energy of
every run, the crash kernel's :func:`uastpr.risk.simulate.crash_runs` per path), so nothing is
re-simulated: the failure time is recomputed from the run's key
(:func:`uastpr.risk.estimator.failure_times`), the fatality probability from the stored energy
(:func:`uastpr.risk.estimator.run_p_fatality`).
"""

from __future__ import annotations

import numpy as np

from .estimator import cgrf_estimate, failure_times, point_density, run_p_fatality

#: Bin length (m) of the profile along the track.
BIN_M = 100.0
#: Columns of :func:`route_profiles` (one row per route and bin).
PROFILE_COLUMNS = ("route_id", "ratio", "dest_id", "bin_start_m", "bin_end_m", "n_runs", "share", "share_se",
                   "cgrf", "cgrf_route")


def track_distance(profiles, index: int, t) -> np.ndarray:
    """Distance (m) from the hub along the route of flight ``index`` at times ``t`` (s): the
    horizontal distance flown by then on the outbound leg, ``2L − flown`` on the inbound one,
    clipped to [0, L] with ``L`` the horizontal length of the outbound leg."""
    s0, s1 = int(profiles.seg_start[index]), int(profiles.seg_end[index])
    t0 = profiles.t0[s0:s1]
    speed = np.hypot(profiles.v[s0:s1, 0], profiles.v[s0:s1, 1])
    T = float(profiles.duration[index])
    dt = np.diff(np.append(t0, T))
    start = np.concatenate([[0.0], np.cumsum(speed * dt)[:-1]])
    t = np.asarray(t, dtype=float)
    k = np.clip(np.searchsorted(t0, t, side="right") - 1, 0, t0.size - 1)
    flown = start[k] + speed[k] * (t - t0[k])
    t_dest = float(profiles.t_dest[index])
    kd = int(np.clip(np.searchsorted(t0, t_dest, side="right") - 1, 0, t0.size - 1))
    L = float(start[kd] + speed[kd] * (t_dest - t0[kd]))
    d = np.where(t < t_dest, flown, 2.0 * L - flown)
    return np.clip(d, 0.0, L)


def bin_edges(length_m: float, bin_m: float = BIN_M) -> np.ndarray:
    """Bin edges ``0, Δ, 2Δ, …, L`` (m) of a route of length ``length_m`` (the last bin may be short)."""
    if not length_m > 0 or not bin_m > 0:
        raise ValueError(f"length_m and bin_m must be > 0 m, got {length_m}, {bin_m}")
    n = max(1, int(np.ceil(length_m / bin_m - 1e-9)))
    return np.append(np.arange(n) * bin_m, length_m)


def profile_of_runs(distance_m, x, length_m: float, *, p_crash: float, planform_m2: float,
                    shelter_probability: float, bin_m: float = BIN_M) -> dict[str, np.ndarray]:
    """The risk profile of one path from its K runs: ``distance_m`` (K,) along the track, ``x``
    (K,) = P(F)·ρ (persons/m²) at impact.  Returns per bin ``bin_start_m``, ``bin_end_m``,
    ``n_runs``, ``share``, ``share_se`` and ``cgrf`` (module doc); ``cgrf_route`` = Σ_b cgrf."""
    d = np.asarray(distance_m, dtype=float)
    x = np.asarray(x, dtype=float)
    if d.shape != x.shape or d.ndim != 1 or d.size == 0:
        raise ValueError("distance_m and x must be 1-D arrays of the same non-zero length (one value per run)")
    edges = bin_edges(length_m, bin_m)
    nb = edges.size - 1
    b = np.clip(np.searchsorted(edges, d, side="right") - 1, 0, nb - 1)
    K = d.size
    sx_b = np.bincount(b, weights=x, minlength=nb)
    sx2_b = np.bincount(b, weights=x * x, minlength=nb)
    total = float(x.sum())
    one = np.ones(nb)
    cgrf_b, _ = cgrf_estimate(p_crash * one, planform_m2 * one, shelter_probability, sx_b, sx2_b, K * one)
    cgrf_route, _ = cgrf_estimate(np.array([p_crash]), np.array([planform_m2]), shelter_probability,
                                  np.array([total]), np.array([float(np.sum(x * x))]), np.array([float(K)]))
    if total > 0:
        share = sx_b / total
        # Σ_k (X_k (1[k∈b] − s_b))² = Σ_{k∈b} X_k² (1 − 2 s_b) + s_b² Σ_k X_k²
        var = (sx2_b * (1.0 - 2.0 * share) + share**2 * float(np.sum(x * x))) / total**2
        se = np.sqrt(np.maximum(var, 0.0))
    else:
        share = np.zeros(nb)
        se = np.zeros(nb)
    return {"bin_start_m": edges[:-1], "bin_end_m": edges[1:], "n_runs": np.bincount(b, minlength=nb),
            "share": share, "share_se": se, "cgrf": cgrf_b, "cgrf_route": np.full(nb, float(cgrf_route[0]))}


def route_profiles(profiles, route_ids, dest_ids, ratio: str, length_m, run_path, run_cell, run_energy_j,
                   flight_id, duration_s, n_runs, planform_m2, population, grid, *, seed: int,
                   failure_rate_per_h: float, fatality_a_j: float, fatality_b: float, shelter_probability: float,
                   bin_m: float = BIN_M, run_area_factor=None):
    """The risk profiles of every path of a He simulation (columns :data:`PROFILE_COLUMNS`).

    ``profiles``: the paths' nominal profiles (:func:`uastpr.physics.profile.build_profiles`, path
    order of the store); ``route_ids``, ``dest_ids``, ``length_m`` per path; ``run_path``,
    ``run_cell``, ``run_energy_j``: the stored runs (path index, flat impact cell or −1,
    impact energy J), in path order and run order within a path; ``flight_id``,
    ``duration_s``, ``n_runs``, ``planform_m2``: the store's per-path arrays; ``population``
    persons per cell on ``grid``; the model keys and ``run_area_factor`` as in
    :class:`uastpr.risk.estimator.PathEstimator`.  Each run's X is the
    histogram's, that of its drawn impact, whatever ``simulation.path_estimator``: a bin collects
    the runs failing in it, and the track estimator's X of a run averages the density over its
    whole piece of segment.
    """
    import pandas as pd

    from .estimator import p_crash as p_crash_of

    run_path = np.asarray(run_path, dtype=np.int64)
    run_cell = np.asarray(run_cell, dtype=np.int64)
    n = len(route_ids)
    K = np.asarray(n_runs, dtype=np.int64)
    T = np.asarray(duration_s, dtype=float)
    if profiles.n_flights != n or K.size != n or T.size != n:
        raise ValueError(f"{n} routes, {profiles.n_flights} profiles, {K.size} paths in the store: expected one each")
    if not np.allclose(profiles.duration, T, rtol=1e-12, atol=1e-9):
        i = int(np.argmax(np.abs(profiles.duration - T)))
        raise ValueError(f"path {i} (route {route_ids[i]}): profile duration {profiles.duration[i]:.6f} s, the "
                         f"store's {T[i]:.6f} s: the profiles are not those the runs were simulated on")
    counts = np.bincount(run_path, minlength=n)
    if counts.size != n or not np.array_equal(counts, K) or np.any(np.diff(run_path) < 0):
        raise ValueError("stored runs must be in path order with n_runs runs per path")
    t = failure_times(seed, flight_id, T, K)
    pf = run_p_fatality(run_energy_j, run_area_factor, fatality_a_j, fatality_b)
    x = pf * point_density(run_cell, np.asarray(population, dtype=float).ravel() / grid.cell_area)
    pc = p_crash_of(failure_rate_per_h, T)
    first = np.concatenate([[0], np.cumsum(K)])
    parts = []
    for i in range(n):
        sl = slice(first[i], first[i + 1])
        d = track_distance(profiles, i, t[sl])
        prof = profile_of_runs(d, x[sl], float(length_m[i]), p_crash=float(pc[i]), planform_m2=float(planform_m2[i]),
                               shelter_probability=shelter_probability, bin_m=bin_m)
        nb = prof["share"].size
        parts.append(pd.DataFrame({"route_id": [route_ids[i]] * nb, "ratio": ratio, "dest_id": int(dest_ids[i]),
                                   **prof}))
    return pd.concat(parts, ignore_index=True)[list(PROFILE_COLUMNS)]
