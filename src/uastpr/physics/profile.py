"""Nominal 4D flight profiles of a parcel-delivery round trip (Blom 2021 §5.5, Fig 4).

One leg (hub → destination outbound, destination → hub inbound) follows a horizontal
polyline and has five phases:

====  ==============  ====================================================================
code  phase           motion
====  ==============  ====================================================================
0     hover-ascent    straight up from 0 to the hover height at ``v_ascent``
1     cruise-climb    ``v_cruise`` along the path, ``+v_ascent`` up to the leg's cruise height
2     cruise          ``v_cruise`` along the path, level
3     cruise-descent  ``v_cruise`` along the path, ``-v_descent``, reaching the hover height
                      right above the end of the leg
4     hover-descent   straight down from the hover height to 0 at ``v_descent``
====  ==============  ====================================================================

The inbound leg uses codes 5–9 for the same phases, flies the reversed polyline without
payload and cruises ``inbound_extra_height_m`` higher.  A leg too short to reach its cruise
height peaks where climb and descent meet: with path length ``L`` the climb rises by
``Δh = L / (v_cruise (1/v_ascent + 1/v_descent))``.  Because the horizontal speed is
``v_cruise`` throughout phases 1–3, a leg lasts
``h_hover/v_ascent + L/v_cruise + h_hover/v_descent`` whatever its cruise height.
There is no dwell at the destination; the mass switches from ``m_UA + payload`` to
``m_UA`` at the instant of landing there.

Representation (for Numba kernels): the profile of every flight is a run of linear
segments in flat arrays — segment ``k`` starts at time ``t0[k]`` (s after take-off) at
position ``p0[k]`` (x, y in m of the analysis CRS, z in m above ground) and moves at constant
velocity ``v[k]`` (m/s) with mass ``mass[k]`` (kg) — and flight ``i`` owns segments
``seg_start[i] <= k < seg_end[i]``.  A phase is split at every polyline vertex it crosses,
so a phase may own several segments.  :func:`_state_at` evaluates a flight at a time by
binary search; :func:`reference_state` is an independent slow evaluation for tests.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import prange

from .._numba import jit, njit
from .ua import FlightHeights, UAType

#: Pieces of path shorter than this (m) are dropped: they would last < 1e-10 s.
_EPS_M = 1e-9

PHASES = (
    "hover-ascent",
    "cruise-climb",
    "cruise",
    "cruise-descent",
    "hover-descent",
)
"""Phase names by code (outbound ``code``, inbound ``code - 5``)."""

_UA_KEYS = ("mass_kg", "cruise_speed_ms", "ascent_speed_ms", "descent_speed_ms")
_PROFILE_KEYS = ("hover_height_m", "cruise_height_m", "inbound_extra_height_m")


@dataclass(frozen=True)
class Profiles:
    """Nominal profiles of ``n`` flights as piecewise-linear segments (see module doc).

    Arrays: ``t0`` (S,) s; ``p0`` (S, 3) m; ``v`` (S, 3) m/s; ``mass`` (S,) kg;
    ``phase`` (S,) int8 phase code; ``seg_start``, ``seg_end`` (n,) int64 segment range of
    each flight; ``duration`` (n,) s total nominal time T_i of the round trip;
    ``t_dest`` (n,) s time of landing at the destination (outbound duration).
    """

    t0: np.ndarray
    p0: np.ndarray
    v: np.ndarray
    mass: np.ndarray
    phase: np.ndarray
    seg_start: np.ndarray
    seg_end: np.ndarray
    duration: np.ndarray
    t_dest: np.ndarray

    @property
    def n_flights(self) -> int:
        return int(self.duration.size)

    def state_at(self, flight: int, t: float) -> tuple[float, ...]:
        """``(x, y, z, vx, vy, vz, mass)`` of ``flight`` at ``t`` s (0 <= t <= duration)."""
        return _state_at(
            self.t0, self.p0, self.v, self.mass,
            self.seg_start[flight], self.seg_end[flight], float(t),
        )


# ----------------------------------------------------------------------------- kernels


@njit
def _put(t0, p0, vel, mass, phase, k, write, t, x, y, z, vx, vy, vz, m, code):
    """Store segment ``k`` when ``write`` (the counting pass only advances ``k``)."""
    if write:
        t0[k] = t
        p0[k, 0] = x
        p0[k, 1] = y
        p0[k, 2] = z
        vel[k, 0] = vx
        vel[k, 1] = vy
        vel[k, 2] = vz
        mass[k] = m
        phase[k] = code
    return k + 1


@njit
def _leg(px, py, a, b, forward, t_leg, h_hover, h_cruise, vc, va, vd, m, code0,
         t0, p0, vel, mass, phase, k, write):
    """Emit the segments of one leg along vertices ``a..b-1`` (reversed unless ``forward``).

    Returns the next free segment index and the leg's duration (s).
    """
    n = b - a
    length = 0.0
    for q in range(a, b - 1):
        length += math.hypot(px[q + 1] - px[q], py[q + 1] - py[q])
    # Climb height: full cruise level, or the peak where climb and descent meet.
    dh = h_cruise - h_hover
    if vc * dh / va + vc * dh / vd > length:
        dh = length / (vc * (1.0 / va + 1.0 / vd))
    climb_end = vc * dh / va
    descent_start = max(length - vc * dh / vd, climb_end)
    h_peak = h_hover + dh
    t_hover_up = h_hover / va
    t_hover_down_start = t_leg + t_hover_up + length / vc

    if forward:
        i_first, i_last = a, b - 1
    else:
        i_first, i_last = b - 1, a
    if h_hover > 0.0:
        k = _put(t0, p0, vel, mass, phase, k, write, t_leg, px[i_first], py[i_first], 0.0,
                 0.0, 0.0, va, m, code0)

    arc = 0.0  # distance along the leg at the start of the current edge
    for q in range(n - 1):
        if forward:
            i0, i1 = a + q, a + q + 1
        else:
            i0, i1 = b - 1 - q, b - 2 - q
        ex = px[i1] - px[i0]
        ey = py[i1] - py[i0]
        le = math.hypot(ex, ey)
        if le > _EPS_M:
            ux = ex / le
            uy = ey / le
            for p in range(3):  # climb, cruise, descent intervals of arc length
                if p == 0:
                    lo, hi, vz = 0.0, climb_end, va
                elif p == 1:
                    lo, hi, vz = climb_end, descent_start, 0.0
                else:
                    lo, hi, vz = descent_start, length, -vd
                s0 = max(lo, arc)
                s1 = min(hi, arc + le)
                if s1 - s0 > _EPS_M:
                    if p == 0:
                        z = h_hover + s0 * va / vc
                    elif p == 1:
                        z = h_peak
                    else:
                        z = h_hover + (length - s0) * vd / vc
                    k = _put(t0, p0, vel, mass, phase, k, write,
                             t_leg + t_hover_up + s0 / vc,
                             px[i0] + ux * (s0 - arc), py[i0] + uy * (s0 - arc), z,
                             vc * ux, vc * uy, vz, m, code0 + 1 + p)
        arc += le

    if h_hover > 0.0:
        k = _put(t0, p0, vel, mass, phase, k, write, t_hover_down_start,
                 px[i_last], py[i_last], h_hover, 0.0, 0.0, -vd, m, code0 + 4)
    return k, t_hover_up + length / vc + h_hover / vd


@njit
def _flight(px, py, a, b, h_hover, h_out, h_in, vc, va, vd, m_out, m_in,
            t0, p0, vel, mass, phase, k, write):
    """Emit outbound then inbound segments of one flight; returns (k, t_dest, duration)."""
    k, d_out = _leg(px, py, a, b, True, 0.0, h_hover, h_out, vc, va, vd, m_out, 0,
                    t0, p0, vel, mass, phase, k, write)
    k, d_in = _leg(px, py, a, b, False, d_out, h_hover, h_in, vc, va, vd, m_in, 5,
                   t0, p0, vel, mass, phase, k, write)
    return k, d_out, d_out + d_in


@jit(parallel=True)
def _count_segments(px, py, vstart, h_hover, h_out, h_in, vc, va, vd):
    n = vstart.size - 1
    counts = np.empty(n, dtype=np.int64)
    f8 = np.empty(0)
    f83 = np.empty((0, 3))
    i1 = np.empty(0, dtype=np.int8)
    for i in prange(n):
        k, _, _ = _flight(px, py, vstart[i], vstart[i + 1], h_hover, h_out, h_in,
                          vc[i], va[i], vd[i], 0.0, 0.0, f8, f83, f83, f8, i1, 0, False)
        counts[i] = k
    return counts


@jit(parallel=True)
def _fill_segments(px, py, vstart, h_hover, h_out, h_in, vc, va, vd, m_out, m_in,
                   offsets, t0, p0, vel, mass, phase, t_dest, duration):
    for i in prange(vstart.size - 1):
        _, t_dest[i], duration[i] = _flight(
            px, py, vstart[i], vstart[i + 1], h_hover, h_out, h_in, vc[i], va[i], vd[i],
            m_out[i], m_in[i], t0, p0, vel, mass, phase, offsets[i], True)


#: Flights of at most this many segments find their segment by counting (see ``_state_at``).
_LINEAR_SEARCH_MAX = 16


@njit
def _segment_of(t0, s0, s1, t):
    """The segment of the flight owning ``[s0, s1)`` at time ``t``: the last one that starts at or
    before ``t`` (the first one if ``t`` precedes all), so at a segment boundary the later one."""
    if s1 - s0 <= _LINEAR_SEARCH_MAX:
        # the segments' start times do not decrease, so those at or before t are a prefix:
        # count them without a branch (a binary search mispredicts at random failure times)
        lo = s0
        for k in range(s0 + 1, s1):
            lo += t0[k] <= t
    else:
        lo = s0
        hi = s1 - 1
        while lo < hi:  # last k in [s0, s1) with t0[k] <= t
            mid = (lo + hi + 1) // 2
            if t0[mid] <= t:
                lo = mid
            else:
                hi = mid - 1
    return lo


@njit
def _state_at(t0, p0, v, mass, s0, s1, t):
    """State ``(x, y, z, vx, vy, vz, m)`` at time ``t`` of the flight owning ``[s0, s1)``.

    Uses the segment :func:`_segment_of` finds (the later one at a boundary, so the later
    segment's velocity and mass apply).  ``t`` is meant to lie in ``[0, T_i]``; outside it the
    end segments are extrapolated.
    """
    lo = _segment_of(t0, s0, s1, t)
    dt = t - t0[lo]
    return (
        p0[lo, 0] + v[lo, 0] * dt,
        p0[lo, 1] + v[lo, 1] * dt,
        p0[lo, 2] + v[lo, 2] * dt,
        v[lo, 0],
        v[lo, 1],
        v[lo, 2],
        mass[lo],
    )


# ----------------------------------------------------------------------------- public


def _check_heights(heights: FlightHeights) -> tuple[float, float, float]:
    if not isinstance(heights, FlightHeights):
        raise TypeError(f"heights must be a FlightHeights, got {type(heights).__name__}")
    h_hover, h_cruise, extra = (float(getattr(heights, key)) for key in _PROFILE_KEYS)
    if not (0.0 <= h_hover <= h_cruise and extra >= 0.0 and math.isfinite(h_cruise + extra)):
        raise ValueError(
            "heights need 0 <= hover_height_m <= cruise_height_m and "
            f"inbound_extra_height_m >= 0 (m), got {heights}"
        )
    return h_hover, h_cruise, h_cruise + extra


def _per_flight_ua(ua_params, ua_type, n: int) -> dict[str, np.ndarray]:
    """Per-flight arrays of the UA fields from one :class:`UAType` or a list of them and ``ua_type``."""
    if isinstance(ua_params, UAType):
        types = [ua_params]
        index = np.zeros(n, dtype=np.int64)
    else:
        types = list(ua_params)
        if ua_type is None:
            if len(types) != 1:
                raise ValueError("ua_type (one index per flight) is needed with several ua_params")
            index = np.zeros(n, dtype=np.int64)
        else:
            index = np.asarray(ua_type, dtype=np.int64)
            if index.shape != (n,) or (n and (index.min() < 0 or index.max() >= len(types))):
                raise ValueError(
                    f"ua_type must be {n} indices into the {len(types)} ua_params "
                    "(unserved flights, ua_type -1, have no profile)"
                )
    table = {}
    for key in _UA_KEYS:
        values = np.array([float(getattr(t, key)) for t in types])
        if not np.all(np.isfinite(values) & (values > 0)):
            raise ValueError(f"ua_params {key} must be finite and > 0, got {values.tolist()}")
        table[key] = values[index]
    return table


def _build(px, py, vstart, payloads, ua_params, heights, ua_type) -> Profiles:
    n = vstart.size - 1
    h_hover, h_out, h_in = _check_heights(heights)
    payloads = np.asarray(payloads, dtype=np.float64)
    if payloads.shape != (n,) or not np.all(np.isfinite(payloads) & (payloads >= 0)):
        raise ValueError(f"payloads must be {n} finite values >= 0 kg")
    ua = _per_flight_ua(ua_params, ua_type, n)
    vc, va, vd = ua["cruise_speed_ms"], ua["ascent_speed_ms"], ua["descent_speed_ms"]
    m_in = ua["mass_kg"]
    m_out = m_in + payloads

    counts = _count_segments(px, py, vstart, h_hover, h_out, h_in, vc, va, vd)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    s = int(offsets[-1])
    t0 = np.empty(s)
    p0 = np.empty((s, 3))
    vel = np.empty((s, 3))
    mass = np.empty(s)
    phase = np.empty(s, dtype=np.int8)
    t_dest = np.empty(n)
    duration = np.empty(n)
    _fill_segments(px, py, vstart, h_hover, h_out, h_in, vc, va, vd, m_out, m_in,
                   offsets, t0, p0, vel, mass, phase, t_dest, duration)
    return Profiles(t0, p0, vel, mass, phase, offsets[:-1].copy(), offsets[1:].copy(),
                    duration, t_dest)


def build_profiles(
    polylines: Sequence[np.ndarray],
    payloads: np.ndarray,
    ua_params: UAType | Sequence[UAType],
    heights: FlightHeights,
    ua_type: np.ndarray | None = None,
) -> Profiles:
    """Nominal round-trip profiles of flights along horizontal polylines.

    ``polylines[i]`` is an (n_i, 2) array (n_i >= 2) of x, y (m) from the hub to the
    destination; the inbound leg flies it in reverse.  ``payloads`` (kg) per flight.
    ``ua_params`` is one UA type (its ``mass_kg``, ``cruise_speed_ms``, ``ascent_speed_ms``,
    ``descent_speed_ms``) for every flight, or a list of them with ``ua_type`` giving each
    flight's index; ``heights`` the profile's hover and cruise heights.
    """
    arrays = [np.asarray(pl, dtype=np.float64) for pl in polylines]
    for i, pl in enumerate(arrays):
        if pl.ndim != 2 or pl.shape[0] < 2 or pl.shape[1] != 2 or not np.all(np.isfinite(pl)):
            raise ValueError(f"polylines[{i}] must be a finite (n >= 2, 2) array of x, y in m")
    vstart = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum([pl.shape[0] for pl in arrays], out=vstart[1:])
    xy = np.concatenate(arrays) if arrays else np.empty((0, 2))
    return _build(np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]), vstart,
                  payloads, ua_params, heights, ua_type)


#: The legs a route may fly (``operation.routes``): the delivery round trip, or one of its legs.
LEGS = ("round_trip", "outbound", "return")


def one_leg(prof: Profiles, leg: str) -> Profiles:
    """The profiles of ``prof`` (round trips) cut to one ``leg``: ``"outbound"`` (hub to
    destination with payload: the segments before ``t_dest``, duration ``t_dest``) or
    ``"return"`` (destination to hub, empty: the segments from ``t_dest`` on, their times shifted
    by ``−t_dest``, so that the leg starts at 0; ``t_dest`` 0); ``"round_trip"`` returns ``prof``."""
    if leg == "round_trip":
        return prof
    if leg not in LEGS:
        raise ValueError(f"leg must be one of {LEGS}, got {leg!r}")
    keep, starts, ends, shift = [], [], [], []
    n = 0
    for i in range(prof.n_flights):
        segs = np.arange(prof.seg_start[i], prof.seg_end[i])
        inbound = prof.t0[segs] >= prof.t_dest[i] - 1e-9
        segs = segs[~inbound] if leg == "outbound" else segs[inbound]
        keep.append(segs)
        shift.append(np.full(segs.size, 0.0 if leg == "outbound" else prof.t_dest[i]))
        starts.append(n)
        n += segs.size
        ends.append(n)
    idx = np.concatenate(keep) if keep else np.zeros(0, dtype=np.int64)
    t0 = prof.t0[idx] - (np.concatenate(shift) if shift else 0.0)
    if leg == "outbound":
        duration, t_dest = prof.t_dest.copy(), prof.t_dest.copy()
    else:
        duration, t_dest = prof.duration - prof.t_dest, np.zeros(prof.n_flights)
    return Profiles(np.ascontiguousarray(t0), prof.p0[idx].copy(), prof.v[idx].copy(), prof.mass[idx].copy(),
                    prof.phase[idx].copy(), np.array(starts, dtype=np.int64), np.array(ends, dtype=np.int64),
                    duration, t_dest)


def build_straight_profiles(
    hub_xy: tuple[float, float],
    dest_x: np.ndarray,
    dest_y: np.ndarray,
    payloads: np.ndarray,
    ua_params: UAType | Sequence[UAType],
    heights: FlightHeights,
    ua_type: np.ndarray | None = None,
) -> Profiles:
    """:func:`build_profiles` for straight hub → destination paths, without Python loops.

    ``hub_xy``: one hub (x, y) for every flight, or an (n, 2) array of each flight's hub."""
    dest_x = np.asarray(dest_x, dtype=np.float64)
    dest_y = np.asarray(dest_y, dtype=np.float64)
    if dest_x.ndim != 1 or dest_x.shape != dest_y.shape:
        raise ValueError("dest_x and dest_y must be 1-D arrays of equal length (m)")
    hub = np.asarray(hub_xy, dtype=np.float64)
    if hub.shape == (2,):
        hx, hy = float(hub[0]), float(hub[1])
    elif hub.shape == (dest_x.size, 2):
        hx, hy = hub[:, 0], hub[:, 1]
    else:
        raise ValueError(f"hub_xy must be (x, y) or one (x, y) per flight, shape {(dest_x.size, 2)}; got {hub.shape}")
    if not np.all(np.isfinite(dest_x) & np.isfinite(dest_y)) or not np.all(np.isfinite(hub)):
        raise ValueError("hub_xy, dest_x and dest_y must be finite (m)")
    n = dest_x.size
    px = np.empty((n, 2))
    py = np.empty((n, 2))
    px[:, 0], px[:, 1] = hx, dest_x
    py[:, 0], py[:, 1] = hy, dest_y
    vstart = np.arange(0, 2 * n + 1, 2, dtype=np.int64)
    return _build(px.ravel(), py.ravel(), vstart, payloads, ua_params, heights, ua_type)


# ----------------------------------------------------------------------------- reference


def reference_state(
    polyline: np.ndarray, payload: float, ua: UAType, heights: FlightHeights, t: float
) -> tuple[float, ...]:
    """Slow, phase-by-phase evaluation of one flight's ``(x, y, z, vx, vy, vz, mass)`` at ``t``.

    Written independently of the segment kernels (closed forms per phase) to test them.
    At a phase boundary the later phase applies, as in :func:`_state_at`.
    """
    h_hover, h_out, h_in = _check_heights(heights)
    vc, va, vd = (float(getattr(ua, key)) for key in _UA_KEYS[1:])
    pts = np.asarray(polyline, dtype=float)
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    leg_time = h_hover / va + length / vc + h_hover / vd
    if t < leg_time:
        leg_pts, h_cruise, m, tau = pts, h_out, float(ua.mass_kg) + payload, t
    else:
        leg_pts, h_cruise, m, tau = pts[::-1], h_in, float(ua.mass_kg), t - leg_time

    # Climb height: full if climb and descent distances fit in the leg, else where they meet.
    climb = min(h_cruise - h_hover, length / (vc * (1 / va + 1 / vd)))
    if tau < h_hover / va:
        x, y = leg_pts[0]
        return x, y, va * tau, 0.0, 0.0, va, m
    tau_h = tau - h_hover / va
    s = vc * tau_h
    if s >= length:
        x, y = leg_pts[-1]
        return x, y, h_hover - vd * (tau_h - length / vc), 0.0, 0.0, -vd, m
    # Position and direction along the polyline at arc length s.
    for p, q in zip(leg_pts[:-1], leg_pts[1:]):
        le = math.hypot(*(q - p))
        if s < le:
            u = (q - p) / le
            x, y = p + u * s
            break
        s -= le
    arc = vc * tau_h
    if arc < vc * climb / va:
        z, vz = h_hover + va * tau_h, va
    elif arc < length - vc * climb / vd:
        z, vz = h_hover + climb, 0.0
    else:
        z, vz = h_hover + vd * (length - arc) / vc, -vd
    return x, y, z, vc * u[0], vc * u[1], vz, m


# ----------------------------------------------------------------------------- waypoints


def leg_waypoints(
    polyline: np.ndarray, ua: UAType, heights: FlightHeights, inbound: bool = False
) -> dict[str, np.ndarray]:
    """The points where one leg's nominal profile changes: its vertices and phase changes.

    ``polyline`` (n >= 2, 2) x, y (m) from the hub to the destination; the inbound leg flies
    it reversed at the inbound cruise height.  Between two consecutive points the profile is
    a straight line in 3D (the horizontal speed is ``cruise_speed_ms`` and the vertical speed
    is constant within a phase), so a mission through these points at these heights flies
    the same track as :func:`build_profiles` (hover-ascent and hover-descent excepted: they
    are the vertical legs at the first and last point).  Returns arrays ``xy`` (m, 2) m,
    ``z_m`` (m,) height above ground at the point (``hover_height_m`` at both ends),
    ``arc_m`` (m,) distance along the leg, ``vertex`` (m,) bool, True at a polyline vertex,
    False at the top of climb or the start of descent where those fall between vertices.
    """
    h_hover, h_out, h_in = _check_heights(heights)
    h_cruise = h_in if inbound else h_out
    vc, va, vd = (float(getattr(ua, key)) for key in _UA_KEYS[1:])
    pts = np.asarray(polyline, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise ValueError("polyline must be a finite (n >= 2, 2) array of x, y in m")
    if inbound:
        pts = pts[::-1]
    vertex_arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    length = float(vertex_arc[-1])
    # as in _leg: full climb, or the peak where climb and descent meet on a short leg
    dh = min(h_cruise - h_hover, length / (vc * (1.0 / va + 1.0 / vd)))
    climb_end = vc * dh / va
    descent_start = max(length - vc * dh / vd, climb_end)
    extra = [s for s in (climb_end, descent_start)
             if _EPS_M < s < length - _EPS_M and np.min(np.abs(vertex_arc - s)) > _EPS_M]
    arc = np.concatenate([vertex_arc, np.unique(extra)])
    order = np.argsort(arc, kind="stable")
    arc = arc[order]
    vertex = np.concatenate([np.ones(len(vertex_arc), bool), np.zeros(len(np.unique(extra)), bool)])[order]
    xy = np.column_stack([np.interp(arc, vertex_arc, pts[:, 0]), np.interp(arc, vertex_arc, pts[:, 1])])
    xy[vertex] = pts  # vertices exactly, not interpolated
    z = h_hover + np.minimum.reduce([arc * va / vc, np.full(arc.shape, dh), (length - arc) * vd / vc])
    z = np.clip(z, h_hover, h_hover + dh)
    return {"xy": xy, "z_m": z, "arc_m": arc, "vertex": vertex}
