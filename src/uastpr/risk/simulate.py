"""Crash Monte Carlo (Blom et al. 2021 Steps 2–7 and 9–14) over a chunk of flights.

One module of over 600 lines, on purpose: the crash kernel is one Numba pipeline over one run
buffer (draws, failure state, descent lanes, scoring, the replicate grids) whose stages agree
on its layout; the descent itself is :mod:`uastpr.physics.descent`, the path estimators
:mod:`uastpr.risk.estimator`.

For flight (or shared OD path) ``i`` with nominal duration ``T_i``:

* ``P(e|i) = 1 − exp(−λ T_i)`` (Step 2) and ``K_i = ceil(T_i · runs_per_second)`` runs, or a
  fixed ``K`` (Step 3);
* run ``k`` draws, from the counter-based key ``rng.run_key(seed, flight_id, k)``:
  draw 0 the failure time ``t = u·T_i``; draws 1–6 three normal pairs for the position
  errors (σ_H, σ_H, σ_V) and velocity errors (σ_H^v, σ_H^v, σ_V^v) added to the nominal state
  (altitude clamped at 0); draws 7, 8, … normal pairs for ``C_D ~ N(mean, sd)``, redrawn
  below ``cd_min`` (pairs 7–38, then from 41 on); for shared OD paths draw 40 the wind hour.
  The failure state descends ballistically (:mod:`uastpr.physics.descent`) to the ground; the
  impact energy ``½ m ‖v‖²`` uses the mass at the failure time (payload outbound, none
  inbound) and gives ``P(F|E)`` (:mod:`uastpr.physics.fatality`).
* estimators (``docs/model.md``), with ``ρ(s)`` persons per m² of the cell holding the impact:

  - ``R_I^i(j) = P(e|i)·|A_i| / (|G| K_i) · Σ_k 1[s_k ∈ G_j] P(F_k)``, accumulated over the
    chunk as ``Σ_i w_i log1p(−R_I^i(j))`` and ``Σ_i w_i R_I^i(j)`` (``w_i`` = flights a year
    flying path ``i``: 1 for Blom flights, the OD pair's flight count for He paths);
  - ``CGRf_i = P(e|i)|A_i|(1 − P(S))/K_i · Σ_k P(F_k) ρ(s_k)``, with the within-flight sample
    variance of ``X_k = P(F_k) ρ(s_k)`` giving its Monte Carlo variance
    ``(P(e|i)|A_i|(1 − P(S)))² · s²_X / K_i``;
  - ``P{n_F^i ≥ n} = P(e|i)/K_i · Σ_k P(Poisson(μ_k) ≥ n)``, ``μ_k = ρ(s_k)(1 − P(S))|A_i| P(F_k)``,
    for n = 1 … fn_max.
  - the replicate grids: ``Σ_i w_i R_I^i`` over the runs of each of ``N_GROUPS`` groups, run k of
    flight i in group ``run_group(seed, i, k)`` (``docs/model.md`` §6.6), for the intervals of
    the IR-grid indicators.

With ``estimator="smoothed"`` (``docs/model.md`` §6.7) the IR sums, the replicate grids and the
CGRf sums score each run by the exact cell integrals ``W_j`` of N(s_k − δ_k, σ_H² I) (δ_k the
run's horizontal navigation error, which only shifts the impact) instead of the impact's cell,
and ``ρ(s_k)`` by ``Σ_j W_j ρ_j`` (:func:`_spread_runs`); the draws, the FN sums and the outside
count are the histogram's.

Runs landing outside the population raster meet no population and are counted.

Per-flight results depend only on (seed, flight id, inputs): the same whatever the chunk
size, job order or thread count.  The kernel draws the runs of a batch of whole flights
(about ``_BATCH_RUNS`` runs), descends them in one call of the SIMD descent kernel (its lanes
stay full across flights; each descent's result does not depend on its neighbours), then
scores each flight: impact cell, P(F), CGRf sums, the FN tails (one SIMD pass over the
flight's runs per Poisson term) and the flight's per-cell P(F) sums, kept in its block's
row per cell next to the population and the grid sums, so that an impact touches one
cache line.  The chunk's grids are sums over flights done in
``n_blocks`` contiguous blocks (``simulate_chunk``'s ``blocks``, by default one per thread), each
summed in its own table, then added in block order: the same bits whatever the number of threads
working on the blocks; changing the number of blocks changes only their rounding (about 1e-16
relative).

Kernel interface: the jitted kernels take named tuples, made by the public wrappers —
:class:`KernelModel` (the :class:`ModelParams` fields the kernel reads, same names and units),
:class:`KernelFlights` (per-flight arrays), :class:`KernelSegments` (the profile segments),
:class:`KernelWind` (the wind hours drawn per run), :class:`KernelGrid` (the grid) and
:class:`KernelOut` (per-flight outputs) — and two buffers indexed by named constants: the run
buffer (rows ``_RUN_*``, one column per run) and the per-block cell table (columns
``_CELL_*``, one row per grid cell).
"""

from __future__ import annotations

import logging
import math
import time
from collections import namedtuple
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import NamedTuple

import numba
import numpy as np

from .._numba import jit, njit
from ..physics import rng
from ..physics.descent import _descend_many, _shear_table
from ..physics.descent_modes import LETHAL_ENERGY_J, _glide_descend, _gliding_critical_area, _parachute_descend
from ..physics.fatality import p_fatality
from ..physics.profile import _state_at
from ..physics.ua import UAType
from .estimator import (  # noqa: F401
    _CELL_COLS,
    _CELL_GROUP,
    _CELL_LOG1M_IR,
    _CELL_POP,
    _CELL_SUM_IR,
    _POISSON_BLOCK,
    _POISSON_TERMS,
    DRAW_FAILURE_TIME,
    DRAW_STATE,
    GROUP_KEY,
    N_GROUPS,
    _add_flight_cells,
    _axis_weights,
    _group_offset,
    _score_runs,
    _spread_runs,
    cgrf_estimate,
    p_crash,
    run_group,
    smooth_patch_cells,
)

#: The version of the crash kernel and the estimators that fill a store: change it whenever the
#: runs a seed gives, or what a store holds, change. Every store records it
#: (:func:`uastpr.risk.store.provenance`) and a reader refuses a store of another version.
KERNEL_VERSION = "2026.12-2"

log = logging.getLogger(__name__)

#: Draw indices of a run (part of the reproducibility contract).
DRAW_CD = 7             # 7, 8, then 9, 10, ... while redrawing (skipping DRAW_WIND_HOUR)
DRAW_WIND_HOUR = 40
#: Replicate groups of the runs (docs/model.md §6.6): run k of flight i is in group
#: (o_i + k) mod N_GROUPS, o_i = ⌊N_GROUPS · uniform(run_key(seed, i, GROUP_KEY), 0)⌋ (``run_group``);
#: the draw of the failure time, ``DRAW_FAILURE_TIME`` (0); both owned by the estimator core.

_BATCH_RUNS = 4096     # runs descended per call of the descent kernel (whole flights)

#: Rows of the run buffer (one column per run): the perturbed failure state (m, m/s), the drag
#: factor k = C_D A ρ / (2 m) (1/m), the mass (kg) and the wind at the reference height (m/s),
#: filled by ``_draw_runs``; the impact (m, s, m/s), filled by ``_descend_buffer`` in the column
#: order of ``_descend_many``'s output; the Poisson means of ``_score_runs`` (scratch).
_RUN_X0, _RUN_Y0, _RUN_Z0, _RUN_VX0, _RUN_VY0, _RUN_VZ0 = range(6)
_RUN_KDRAG, _RUN_MASS, _RUN_WIND_U, _RUN_WIND_V = 6, 7, 8, 9
_RUN_X, _RUN_Y, _RUN_T, _RUN_VX, _RUN_VY, _RUN_VZ = range(10, 16)
_RUN_MU = 16
#: the nominal (unperturbed) horizontal failure position (m), for the smoothed estimator
_RUN_XN, _RUN_YN = 17, 18
#: the run's descent mode (``MODE_*``) and its parameters (``_draw_runs``): for a parachute the
#: canopy's drag factor (1/m), the deployment time and the inflation time (s after the failure)
#: and the minimum effective height (m); for a glide the airspeed (m/s), the glide ratio, the
#: span (m) and the friction coefficient; then a glide's crash area (m², ``_descend_buffer``; unused
#: for the other modes, whose crash area is |A_i|)
_RUN_MODE, _RUN_M1, _RUN_M2, _RUN_M3, _RUN_M4, _RUN_AREA = 19, 20, 21, 22, 23, 24
_RUN_ROWS = 25
#: Columns of padding after a run buffer's ``cap`` columns: with 4,096 columns (``_BATCH_RUNS``) the
#: rows would lie 32 KiB apart, so a run's value in every row would map to the same set of the
#: L1 cache and evict one another; 8 more columns (64 bytes) put consecutive rows in consecutive sets.
_RUN_PAD = 8
#: Descent modes of a run (docs/model.md §4.4): a ballistic fall (Blom), a parachute descent, a
#: glide; a run whose parachute fails to deploy, or opens too late or too low to act, falls
#: ballistically and keeps the ballistic descent (its own codes, for the diagnostics).
MODE_BALLISTIC, MODE_PARACHUTE, MODE_GLIDE, MODE_CHUTE_FAILED, MODE_CHUTE_LATE = 0, 1, 2, 3, 4
MODE_NAMES = {MODE_BALLISTIC: "ballistic", MODE_PARACHUTE: "parachute", MODE_GLIDE: "gliding",
              MODE_CHUTE_FAILED: "parachute failed to deploy", MODE_CHUTE_LATE: "parachute not effective"}
#: Draw indices of the descent mode (far above the C_D candidates' 7, 8, …, which no run reaches):
#: the mode, whether the parachute deploys, its deployment delay; drawn only for a UA type with
#: more than the ballistic mode, so a type's runs do not depend on another type's modes.
DRAW_MODE = 0x4D4F4445  # "MODE"
DRAW_DEPLOY = DRAW_MODE + 1
DRAW_DELAY = DRAW_MODE + 2
#: Columns of a flight's mode table (``ua_modes``): the probabilities of the parachute and the
#: glide (ballistic: the rest); the parachute's C_D·A (m²), deployment delay bounds (s, uniform),
#: inflation time (s), deployment failure probability and minimum effective height (m); the
#: glide's airspeed (m/s), glide ratio, span (m) and friction coefficient.
(_MODE_P_CHUTE, _MODE_P_GLIDE, _MODE_CANOPY_CDA, _MODE_DELAY_LO, _MODE_DELAY_HI, _MODE_INFLATE, _MODE_FAIL,
 _MODE_MIN_H, _MODE_GLIDE_SPEED, _MODE_GLIDE_RATIO, _MODE_SPAN, _MODE_FRICTION) = range(12)
_MODE_COLS = 12


@dataclass(frozen=True)
class ModelParams:
    """The numbers the kernel needs, from the ``model`` and ``wind`` config sections (built by
    :func:`uastpr.settings.model_params`)."""

    failure_rate_per_h: float
    runs_per_second: float
    runs_per_flight: int | None
    nav_sigma_h_m: float
    nav_sigma_v_m: float
    vel_sigma_h_ms: float
    vel_sigma_v_ms: float
    cd_mean: float
    cd_sd: float
    cd_min: float
    gravity_ms2: float
    air_density_kgm3: float
    fatality_a_j: float
    fatality_b: float
    shelter_probability: float
    shear_exponent: float
    wind_speed_factor: float = 1.0
    fn_max: int = 10
    wind_ref_height_m: float = 120.0

    def n_runs(self, duration_s: np.ndarray) -> np.ndarray:
        if self.runs_per_flight is not None:
            return np.full(duration_s.shape, int(self.runs_per_flight), dtype=np.int64)
        return np.maximum(np.ceil(duration_s * self.runs_per_second - 1e-9), 1).astype(np.int64)

    def p_crash(self, duration_s: np.ndarray) -> np.ndarray:
        return p_crash(self.failure_rate_per_h, duration_s)


def ua_areas(ua_types: Sequence[UAType], ua_index) -> tuple[np.ndarray, np.ndarray]:
    """Frontal (drag) and planform (crash) areas (m²) of each flight's UA type, ``ua_index``
    indexing ``ua_types``."""
    frontal = np.array([u.frontal_area_m2 for u in ua_types])[ua_index]
    planform = np.array([u.planform_area_m2 for u in ua_types])[ua_index]
    return frontal, planform


def mode_row(ua: UAType) -> np.ndarray:
    """The mode table row (``_MODE_*`` columns) of a UA type: the probabilities of its parachute
    and its glide (ballistic: the rest), and the numbers of the modes it may fly."""
    row = np.zeros(_MODE_COLS)
    row[_MODE_P_CHUTE] = float(ua.p_parachute)
    row[_MODE_P_GLIDE] = float(ua.p_gliding)
    if row[_MODE_P_CHUTE] > 0:
        pc = ua.parachute
        if pc is None:
            raise ValueError(f"UA type '{ua.name}' flies a parachute descent but has no parachute")
        lo, hi = (float(d) for d in pc.deploy_delay_s)
        row[[_MODE_CANOPY_CDA, _MODE_DELAY_LO, _MODE_DELAY_HI, _MODE_INFLATE, _MODE_FAIL, _MODE_MIN_H]] = (
            pc.canopy_cd_area_m2, lo, hi, pc.inflation_s, pc.failure_probability, pc.min_height_m)
    if row[_MODE_P_GLIDE] > 0:
        g = ua.glide
        if g is None or ua.characteristic_dimension_m is None:
            raise ValueError(f"UA type '{ua.name}' glides but has no glide block or characteristic_dimension_m")
        row[[_MODE_GLIDE_SPEED, _MODE_GLIDE_RATIO, _MODE_SPAN, _MODE_FRICTION]] = (
            g.airspeed_ms, g.glide_ratio, ua.characteristic_dimension_m, g.friction_coefficient)
    return row


def ua_modes(ua_types: Sequence[UAType], ua_index) -> np.ndarray:
    """Each flight's mode table row (:func:`mode_row` of its UA type, ``ua_index`` indexing
    ``ua_types``), (n, ``_MODE_COLS``)."""
    table = np.array([mode_row(u) for u in ua_types]).reshape(len(ua_types), _MODE_COLS)
    return np.ascontiguousarray(table[np.asarray(ua_index, dtype=np.int64)])


#: ModelParams fields used by the wrappers before the kernel: P(e|i) and K_i per flight
#: (:class:`KernelFlights`), the wind scaled by ``wind_speed_factor``.
_WRAPPER_FIELDS = ("failure_rate_per_h", "runs_per_second", "runs_per_flight", "wind_speed_factor")

#: The kernel's view of :class:`ModelParams`: every other field under its own name and unit
#: (made by :func:`_kernel_model`), plus ``shear_table = descent._shear_table(shear_exponent,
#: wind_ref_height_m)``.  Derived from the dataclass, so a new model parameter reaches the
#: kernel's type unless it is listed in ``_WRAPPER_FIELDS``.
KernelModel = namedtuple("KernelModel", [*(f.name for f in fields(ModelParams) if f.name not in _WRAPPER_FIELDS),
                                         "shear_table"])


class KernelFlights(NamedTuple):
    """Per-flight arrays of shape (n,) for the kernel: flight (or OD path) ``i``."""

    flight_id: np.ndarray        # int64, keys the random draws with the seed
    weight: np.ndarray           # w_i, flights a year flying the path (1 for a Blom flight)
    seg_start: np.ndarray        # int64, the flight owns profile segments seg_start <= k < seg_end
    seg_end: np.ndarray          # int64
    duration_s: np.ndarray       # T_i (s)
    n_runs: np.ndarray           # K_i, int64
    p_crash: np.ndarray          # P(e|i)
    frontal_area_m2: np.ndarray  # A of the drag factor
    planform_area_m2: np.ndarray  # |A_i| of the estimators
    wind_u_ms: np.ndarray        # wind at the reference height, east (m/s), unless drawn per run
    wind_v_ms: np.ndarray        # north
    modes: np.ndarray            # (n, _MODE_COLS) the descent modes of the flight's UA type (ua_modes)
    pop_layer: np.ndarray        # int64, the column of ``pop_layers`` its runs meet; -1: the one population


class KernelSegments(NamedTuple):
    """The linear profile segments of every flight (:class:`uastpr.physics.profile.Profiles`)."""

    t0: np.ndarray    # (S,) start time (s after take-off)
    p0: np.ndarray    # (S, 3) start position (m)
    v: np.ndarray     # (S, 3) velocity (m/s)
    mass: np.ndarray  # (S,) mass (kg)


class KernelWind(NamedTuple):
    """Wind hours for He's shared OD paths: with ``per_run`` each run draws hour h (draw
    ``DRAW_WIND_HOUR``) and meets (``u_ms[h]``, ``v_ms[h]``) at the reference height; without,
    each flight has its own wind (:class:`KernelFlights`) and the arrays are unused."""

    per_run: bool
    u_ms: np.ndarray  # (n_hours,) east (m/s), already times wind_speed_factor
    v_ms: np.ndarray  # (n_hours,) north


class KernelGrid(NamedTuple):
    """The grid of :class:`uastpr.physics.grid.Grid` (north-up; row 0 at ``ymax``); flat cell index
    ``row * ncols + col``."""

    nrows: int
    ncols: int
    xmin: float  # west edge (m)
    ymax: float  # north edge (m)
    cell: float  # side of a cell (m)


class KernelOut(NamedTuple):
    """Per-flight outputs of the kernel (flight i in row i)."""

    n_outside: np.ndarray  # (n,) int64, runs impacting outside the grid
    sum_pf: np.ndarray     # (n,) Σ_k P(F_k)
    sum_x: np.ndarray      # (n,) Σ_k X_k, X = P(F)·ρ
    sum_x2: np.ndarray     # (n,) Σ_k X_k²
    fn: np.ndarray         # (n, fn_max) P{n_F^i >= n}, n = 1 .. fn_max


def _kernel_model(params: ModelParams) -> KernelModel:
    """The kernel's view of ``params`` (floats as float, ``fn_max`` as int: one compiled type)."""
    values = {f: float(getattr(params, f)) for f in KernelModel._fields if f not in ("fn_max", "shear_table")}
    return KernelModel(**values, fn_max=int(params.fn_max),
                       shear_table=_shear_table(params.shear_exponent, params.wind_ref_height_m))


def _kernel_grid(grid) -> KernelGrid:
    """The kernel's view of a :class:`uastpr.physics.grid.Grid`."""
    return KernelGrid(int(grid.nrows), int(grid.ncols), float(grid.xmin), float(grid.ymax), float(grid.cell))


def _kernel_wind(params: ModelParams, wind_hours_uv) -> KernelWind:
    """Wind hours (n×2, u and v at the reference height) times ``wind_speed_factor``; None: per flight."""
    if wind_hours_uv is None:
        return KernelWind(False, np.zeros(1), np.zeros(1))
    hours = np.ascontiguousarray(wind_hours_uv, dtype=np.float64) * params.wind_speed_factor
    if hours.ndim != 2 or hours.shape[1] != 2 or hours.shape[0] == 0:
        raise ValueError("wind_hours_uv must be a non-empty (n_hours, 2) array of u, v at 120 m")
    return KernelWind(True, np.ascontiguousarray(hours[:, 0]), np.ascontiguousarray(hours[:, 1]))


def _kernel_segments(profiles) -> KernelSegments:
    """The segment arrays of a :class:`uastpr.physics.profile.Profiles` (the flights index them)."""
    return KernelSegments(profiles.t0, profiles.p0, profiles.v, profiles.mass)


@dataclass
class ChunkResult:
    """Per-flight arrays and the chunk's grids (see the module docstring)."""

    flight_id: np.ndarray
    weight: np.ndarray
    duration_s: np.ndarray
    p_crash: np.ndarray
    n_runs: np.ndarray
    n_outside: np.ndarray
    sum_pf: np.ndarray
    cgrf: np.ndarray
    cgrf_var: np.ndarray
    fn: np.ndarray            # (n_flights, fn_max): P{n_F^i >= n}
    log1m_ir: np.ndarray      # grid: Σ_i w_i log1p(−R_I^i)
    sum_ir: np.ndarray        # grid: Σ_i w_i R_I^i
    runs_done: int
    seconds: float
    #: (N_GROUPS, nrows, ncols): Σ_i w_i R_I^i restricted to the runs of each replicate group
    #: (:func:`run_group`), the terms P(e|i)|A_i|/(|G| K_i)·P(F_k) of the runs in the group: the
    #: groups add up to ``sum_ir`` (to rounding).  None only for results made without groups.
    group_ir: np.ndarray | None = None


#: Rows of the run buffer that :func:`_draw_runs` uses as scratch before the descent writes them:
#: the uniforms of draws 0–6 and 7, and the central normal formula of draws 1–7.
_SCRATCH_U = (_RUN_X, _RUN_Y, _RUN_T, _RUN_VX, _RUN_VY, _RUN_VZ, _RUN_MU, _RUN_M1)
_SCRATCH_E7 = _RUN_M2


@njit
def _draw_runs(model, seed, flights, i, segments, wind, runs, o, k0=0):
    """Failure states of the K_i runs of flight ``i`` into columns ``o .. o+K_i-1`` of ``runs``
    (with ``k0``: runs ``k0 .. k0+K_i-1``, ``K_i = flights.n_runs[i]``, as :func:`crash_runs` takes
    a long flight's runs in blocks).

    ``model``: :class:`KernelModel` (σ's, C_D distribution, air density); ``seed``: uint64;
    ``flights``: :class:`KernelFlights` (id, segments, T_i, K_i, frontal area, wind of flight i);
    ``segments``: :class:`KernelSegments`; ``wind``: :class:`KernelWind`; ``runs``: the run
    buffer, rows ``_RUN_X0 .. _RUN_WIND_V`` written (and the mode rows, see :func:`_draw_mode`).

    Three passes over the runs, each run's values those of the one-run-at-a-time recipe of the
    module docstring bit for bit: two branch-free loops that vectorise (the keys
    ``rng.run_key(seed, fid, k) = hash2(rng.flight_key(seed, fid), k)`` and the uniforms of draws 0–7 into
    scratch rows, then the central formula of the inverse normal CDF of draws 1–7), and one loop
    per run (a tail deviate by its own formula, the failure state, the C_D redraws, the mode and
    the wind hour, with the key made again only where a draw beyond 7 is needed).
    """
    sh, sv = model.nav_sigma_h_m, model.nav_sigma_v_m
    svh, svv = model.vel_sigma_h_ms, model.vel_sigma_v_ms
    cd_mean, cd_sd, cd_min = model.cd_mean, model.cd_sd, model.cd_min
    rho_air = model.air_density_kgm3
    fid = flights.flight_id[i]
    s0, s1 = flights.seg_start[i], flights.seg_end[i]
    T = flights.duration_s[i]
    frontal = flights.frontal_area_m2[i]
    wind_u, wind_v = flights.wind_u_ms[i], flights.wind_v_ms[i]
    t0, p0, vel, mass = segments.t0, segments.p0, segments.v, segments.mass
    hours_u, hours_v = wind.u_ms, wind.v_ms
    per_run_wind = wind.per_run
    mt = flights.modes[i]
    mixed = mt[_MODE_P_CHUTE] + mt[_MODE_P_GLIDE] > 0.0
    nk = flights.n_runs[i]
    fkey = rng.flight_key(seed, fid)
    u0, u1, u2, u3 = runs[_SCRATCH_U[0], o:o + nk], runs[_SCRATCH_U[1], o:o + nk], \
        runs[_SCRATCH_U[2], o:o + nk], runs[_SCRATCH_U[3], o:o + nk]
    u4, u5, u6, u7 = runs[_SCRATCH_U[4], o:o + nk], runs[_SCRATCH_U[5], o:o + nk], \
        runs[_SCRATCH_U[6], o:o + nk], runs[_SCRATCH_U[7], o:o + nk]
    e1, e2, e3 = runs[_RUN_X0, o:o + nk], runs[_RUN_Y0, o:o + nk], runs[_RUN_Z0, o:o + nk]
    e4, e5, e6 = runs[_RUN_VX0, o:o + nk], runs[_RUN_VY0, o:o + nk], runs[_RUN_VZ0, o:o + nk]
    e7 = runs[_SCRATCH_E7, o:o + nk]
    for k in range(nk):  # SIMD: the keys and the uniforms of draws 0–7
        key = rng.hash2(fkey, np.uint64(k0 + k))
        u0[k] = rng.uniform(key, DRAW_FAILURE_TIME)
        u1[k] = rng.uniform(key, DRAW_STATE)
        u2[k] = rng.uniform(key, DRAW_STATE + 1)
        u3[k] = rng.uniform(key, DRAW_STATE + 2)
        u4[k] = rng.uniform(key, DRAW_STATE + 3)
        u5[k] = rng.uniform(key, DRAW_STATE + 4)
        u6[k] = rng.uniform(key, DRAW_STATE + 5)
        u7[k] = rng.uniform(key, DRAW_CD)
    for k in range(nk):  # SIMD: the central formula of every normal deviate of draws 1–7
        e1[k] = rng.ndtri_central(u1[k])
        e2[k] = rng.ndtri_central(u2[k])
        e3[k] = rng.ndtri_central(u3[k])
        e4[k] = rng.ndtri_central(u4[k])
        e5[k] = rng.ndtri_central(u5[k])
        e6[k] = rng.ndtri_central(u6[k])
        e7[k] = rng.ndtri_central(u7[k])
    for k in range(nk):
        c = o + k
        t = u0[k] * T
        x, y, z, vx, vy, vz, m = _state_at(t0, p0, vel, mass, s0, s1, t)
        n1, n2, n3 = rng.ndtri_of(u1[k], e1[k]), rng.ndtri_of(u2[k], e2[k]), rng.ndtri_of(u3[k], e3[k])
        n4, n5, n6 = rng.ndtri_of(u4[k], e4[k]), rng.ndtri_of(u5[k], e5[k]), rng.ndtri_of(u6[k], e6[k])
        c1 = rng.ndtri_of(u7[k], e7[k])
        runs[_RUN_X0, c] = x + sh * n1
        runs[_RUN_Y0, c] = y + sh * n2
        runs[_RUN_XN, c] = x
        runs[_RUN_YN, c] = y
        runs[_RUN_Z0, c] = max(z + sv * n3, 0.0)
        runs[_RUN_VX0, c] = vx + svh * n4
        runs[_RUN_VY0, c] = vy + svh * n5
        runs[_RUN_VZ0, c] = vz + svv * n6
        cd = cd_mean + cd_sd * c1
        key = np.uint64(0)
        if cd < cd_min or mixed or per_run_wind:
            key = rng.hash2(fkey, np.uint64(k0 + k))
        if cd < cd_min:  # the rest of pair 7-8, then pairs 9-10, … (skipping the wind hour's draw 40)
            cd = cd_mean + cd_sd * rng.normal(key, DRAW_CD + 1)
            d = DRAW_CD + 2
            while cd < cd_min:
                a1, a2 = rng.normal_pair(key, d)
                cd = cd_mean + cd_sd * a1
                if cd >= cd_min:
                    break
                cd = cd_mean + cd_sd * a2
                d += 2
                if d == DRAW_WIND_HOUR - 1:  # the 17th pair would share draw 40 with the wind hour
                    d = DRAW_WIND_HOUR + 1
        runs[_RUN_KDRAG, c] = cd * frontal * rho_air / (2.0 * m)
        runs[_RUN_MASS, c] = m
        runs[_RUN_MODE, c] = MODE_BALLISTIC
        if mixed:
            _draw_mode(key, mt, m, rho_air, runs, c)
        if per_run_wind:
            h = min(int(rng.uniform(key, DRAW_WIND_HOUR) * hours_u.size), hours_u.size - 1)
            runs[_RUN_WIND_U, c] = hours_u[h]
            runs[_RUN_WIND_V, c] = hours_v[h]
        else:
            runs[_RUN_WIND_U, c] = wind_u
            runs[_RUN_WIND_V, c] = wind_v


@njit
def _draw_mode(key, mt, mass, rho_air, runs, c):
    """The descent mode of run column ``c`` (key ``key``) from its flight's mode table row ``mt``
    (``_MODE_*``), into rows ``_RUN_MODE .. _RUN_M4``: draw ``DRAW_MODE`` picks ballistic,
    parachute or glide with their probabilities (in that order); a parachute deploys unless
    draw ``DRAW_DEPLOY`` falls below the failure probability, after a delay uniform between its
    bounds (draw ``DRAW_DELAY``), and its canopy's drag factor is (C_D·A)·ρ/(2m), ``mass`` (kg)."""
    u = rng.uniform(key, DRAW_MODE)
    p_chute, p_glide = mt[_MODE_P_CHUTE], mt[_MODE_P_GLIDE]
    p_ball = 1.0 - p_chute - p_glide
    if u < p_ball:
        return
    if u < p_ball + p_chute:
        if rng.uniform(key, DRAW_DEPLOY) < mt[_MODE_FAIL]:
            runs[_RUN_MODE, c] = MODE_CHUTE_FAILED
            return
        runs[_RUN_MODE, c] = MODE_PARACHUTE
        runs[_RUN_M1, c] = mt[_MODE_CANOPY_CDA] * rho_air / (2.0 * mass)
        lo, hi = mt[_MODE_DELAY_LO], mt[_MODE_DELAY_HI]
        runs[_RUN_M2, c] = lo + (hi - lo) * rng.uniform(key, DRAW_DELAY)
        runs[_RUN_M3, c] = mt[_MODE_INFLATE]
        runs[_RUN_M4, c] = mt[_MODE_MIN_H]
        return
    runs[_RUN_MODE, c] = MODE_GLIDE
    runs[_RUN_M1, c] = mt[_MODE_GLIDE_SPEED]
    runs[_RUN_M2, c] = mt[_MODE_GLIDE_RATIO]
    runs[_RUN_M3, c] = mt[_MODE_SPAN]
    runs[_RUN_M4, c] = mt[_MODE_FRICTION]


#: The person of the JARUS critical-area model (radius, height; m), SORA Annex F's defaults.
PERSON_RADIUS_M, PERSON_HEIGHT_M = 0.3, 1.8


@njit
def _glide_area(span_m, mass_kg, vx, vy, vz, friction, gravity_ms2):
    """Crash area (m²) of a glide's impact: the JARUS critical area of an inert UA of span
    ``span_m`` and mass ``mass_kg`` hitting at its impact velocity (m/s; the speed and the angle
    to the ground), with ``friction`` in the slide and Annex F's restitution, lethal energy and
    obstacle reduction (:func:`uastpr.physics.descent_modes.gliding_critical_area`, docs/model.md §5)."""
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    angle = math.degrees(math.atan2(-vz, math.hypot(vx, vy)))
    return _gliding_critical_area(span_m, speed, angle, mass_kg, PERSON_RADIUS_M, PERSON_HEIGHT_M, friction, -1.0,
                                  LETHAL_ENERGY_J, True, gravity_ms2)[0]


@njit
def _descend_buffer(runs, n, model):
    """Descend the first ``n`` runs of the run buffer ``runs`` (failure state, drag factor, wind,
    mode) into its impact rows ``_RUN_X .. _RUN_VZ``; ``model``: :class:`KernelModel` (gravity,
    shear exponent, reference height, shear table).  Every run falls ballistically in the SIMD
    kernel; a parachute run whose canopy opens in time, and a glide, are then descended again
    by their own kernels (:mod:`uastpr.physics.descent_modes`), a glide's crash area into ``_RUN_AREA``."""
    impact = runs[_RUN_X:_RUN_VZ + 1].T
    _descend_many(runs[_RUN_X0, :n], runs[_RUN_Y0, :n], runs[_RUN_Z0, :n], runs[_RUN_VX0, :n], runs[_RUN_VY0, :n],
                  runs[_RUN_VZ0, :n], runs[_RUN_KDRAG, :n], runs[_RUN_WIND_U, :n], runs[_RUN_WIND_V, :n],
                  model.shear_exponent, model.wind_ref_height_m, model.gravity_ms2, model.shear_table, impact[:n])
    for k in range(n):
        md = runs[_RUN_MODE, k]
        if md == MODE_PARACHUTE:
            x, y, t, vx, vy, vz, opened = _parachute_descend(
                runs[_RUN_X0, k], runs[_RUN_Y0, k], runs[_RUN_Z0, k], runs[_RUN_VX0, k], runs[_RUN_VY0, k],
                runs[_RUN_VZ0, k], runs[_RUN_KDRAG, k], runs[_RUN_M1, k], runs[_RUN_M2, k], runs[_RUN_M3, k],
                runs[_RUN_M4, k], runs[_RUN_WIND_U, k], runs[_RUN_WIND_V, k], model.shear_exponent,
                model.wind_ref_height_m, model.gravity_ms2, model.shear_table)
            if not opened:
                runs[_RUN_MODE, k] = MODE_CHUTE_LATE
                continue
        elif md == MODE_GLIDE:
            x, y, t, vx, vy, vz = _glide_descend(
                runs[_RUN_X0, k], runs[_RUN_Y0, k], runs[_RUN_Z0, k], runs[_RUN_VX0, k], runs[_RUN_VY0, k],
                runs[_RUN_VZ0, k], runs[_RUN_M1, k], runs[_RUN_M2, k], runs[_RUN_WIND_U, k], runs[_RUN_WIND_V, k],
                model.shear_exponent, model.wind_ref_height_m, model.shear_table)
            runs[_RUN_AREA, k] = _glide_area(runs[_RUN_M3, k], runs[_RUN_MASS, k], vx, vy, vz, runs[_RUN_M4, k],
                                             model.gravity_ms2)
        else:
            continue
        runs[_RUN_X, k], runs[_RUN_Y, k], runs[_RUN_T, k] = x, y, t
        runs[_RUN_VX, k], runs[_RUN_VY, k], runs[_RUN_VZ, k] = vx, vy, vz


#: Estimators of the crash kernel (``simulation.estimator``; docs/model.md §6.7): the paper's
#: histogram of the drawn impacts, or the same runs with the horizontal navigation error
#: integrated out (each run spread over the cells by the exact cell integrals of N(0, σ_H²)).
ESTIMATORS = ("histogram", "smoothed")


@jit(parallel=True)
def _simulate(model, seed, flights, segments, wind, grid, out, cell_sums, pop_layers, smoothed=False):
    """Every run of every flight of ``flights``; per-flight results into ``out``, grid sums into
    ``cell_sums``.

    ``model``: :class:`KernelModel`; ``seed``: uint64; ``flights``: :class:`KernelFlights` (n);
    ``segments``: :class:`KernelSegments`; ``wind``: :class:`KernelWind`; ``grid``:
    :class:`KernelGrid`; ``out``: :class:`KernelOut` (n rows, ``fn`` zero on entry);
    ``cell_sums``: (n_blocks, nrows·ncols, ``_CELL_COLS``) per-block cell tables, column
    ``_CELL_POP`` the population, ``_CELL_FLIGHT_PF`` zero on entry, the replicate groups from
    ``_CELL_GROUP`` on; the flights are split
    into n_blocks contiguous blocks, one per table (see the module docstring).  ``pop_layers``:
    (cells, J) the populations of the time of day (``docs/model.md`` §14), flight i's runs meeting
    column ``flights.pop_layer[i]``, or the table's ``_CELL_POP`` where that is −1.  ``smoothed``:
    the grid sums and CGRf sums of the smoothed estimator (:func:`_spread_runs`) instead of the
    histogram's; the draws, ``n_outside``, ``sum_pf`` and the FN sums are the same.
    """
    # the fields the prange body indexes, as local names: Numba's parfor loses stores into an
    # array reached through a named tuple's attribute (numba/numba#5872); calls may take tuples
    K, weight, p_crash, planform = flights.n_runs, flights.weight, flights.p_crash, flights.planform_area_m2
    fids = flights.flight_id
    layer = flights.pop_layer
    n_outside, sum_pf, sum_x, sum_x2, fn = out
    n = K.size
    n_blocks = cell_sums.shape[0]
    fn_max = model.fn_max
    area = grid.cell * grid.cell
    kmax = int(K.max()) if n > 0 else 1
    cap = max(kmax, _BATCH_RUNS)
    for b in numba.prange(n_blocks):
        lo = b * n // n_blocks
        hi = (b + 1) * n // n_blocks
        runs = np.empty((_RUN_ROWS, cap + _RUN_PAD))
        impact_cell = np.empty(cap, dtype=np.int64)
        p_fatal = np.empty(cap)
        offs = np.empty(cap + 1, dtype=np.int64)
        terms = np.empty((fn_max + _POISSON_TERMS + 1, _POISSON_BLOCK))
        energy, pf_work = np.empty(cap), np.empty((3, cap))
        touched = np.empty(kmax, dtype=np.int64)
        patch = smooth_patch_cells(model.nav_sigma_h_m, grid.cell) if smoothed else 1
        touched_s = np.empty(min(kmax * patch * patch, grid.nrows * grid.ncols) if smoothed else 1, dtype=np.int64)
        wx, wy = np.empty(patch), np.empty(patch)
        sums = cell_sums[b]
        population = sums[:, _CELL_POP]
        i0 = lo
        while i0 < hi:  # a batch of flights whose runs descend in one call (lanes stay full)
            i1 = i0
            tot = 0
            while i1 < hi and (i1 == i0 or tot + K[i1] <= cap):
                offs[i1 - i0] = tot
                tot += K[i1]
                i1 += 1
            for i in range(i0, i1):
                _draw_runs(model, seed, flights, i, segments, wind, runs, offs[i - i0])
            _descend_buffer(runs, tot, model)
            for i in range(i0, i1):
                Ki = K[i]
                o = offs[i - i0]
                pop_i = population if layer[i] < 0 else pop_layers[:, layer[i]]
                nout, spf, sx, sx2 = _score_runs(model, grid, i, Ki, planform[i], pop_i, runs[_RUN_X], runs[_RUN_Y],
                                                 runs[_RUN_VX], runs[_RUN_VY], runs[_RUN_VZ], runs[_RUN_MASS],
                                                 runs[_RUN_MODE], runs[_RUN_AREA], MODE_GLIDE, runs[_RUN_MU], o,
                                                 impact_cell, p_fatal, fn, terms, energy, pf_work)
                n_outside[i] = nout
                sum_pf[i] = spf
                sum_x[i] = sx
                sum_x2[i] = sx2
                # per-cell sums of P(F) for this flight, then log1p of its IR contribution per cell touched
                coef = p_crash[i] * planform[i] / (area * Ki)
                w = weight[i]
                g = _CELL_GROUP + _group_offset(seed, fids[i])
                if smoothed:
                    sum_x[i], sum_x2[i] = _spread_runs(model, grid, Ki, sums, pop_i, runs[_RUN_X], runs[_RUN_Y],
                                                       runs[_RUN_X0], runs[_RUN_Y0], runs[_RUN_XN], runs[_RUN_YN], o,
                                                       p_fatal, coef, w, g, touched_s, wx, wy)
                else:
                    _add_flight_cells(sums, impact_cell, p_fatal, o, Ki, coef, w, g, touched)
                for n_ in range(fn_max):
                    fn[i, n_] *= p_crash[i] / Ki
            i0 = i1


@jit(parallel=True)
def _init_tables(cell_sums, population):
    """The per-block cell tables ``cell_sums`` (n_blocks, cells, ``_CELL_COLS``): column
    ``_CELL_POP`` the persons of ``population`` (cells,), every other column 0; the tables
    written in parallel, a table per thread at a time (their pages first touched by it)."""
    n_blocks, n_cells = cell_sums.shape[0], cell_sums.shape[1]
    for b in numba.prange(n_blocks):
        t = cell_sums[b]
        for c in range(n_cells):
            t[c, _CELL_POP] = population[c]
            for j in range(1, _CELL_COLS):
                t[c, j] = 0.0


@jit(parallel=True)
def _collect_grids(cell_sums, log1m_ir, sum_ir, group_ir):
    """The grids of the per-block cell tables ``cell_sums`` (n_blocks, cells, ``_CELL_COLS``),
    each cell summed over the blocks in block order, into ``log1m_ir``, ``sum_ir`` (cells,) and
    ``group_ir`` (N_GROUPS, cells): one pass over the tables, cells split between the threads
    (each cell's sum in block order whatever the split)."""
    n_blocks, n_cells = cell_sums.shape[0], cell_sums.shape[1]
    for c in numba.prange(n_cells):
        a = cell_sums[0, c, _CELL_LOG1M_IR]
        s = cell_sums[0, c, _CELL_SUM_IR]
        for b in range(1, n_blocks):
            a += cell_sums[b, c, _CELL_LOG1M_IR]
            s += cell_sums[b, c, _CELL_SUM_IR]
        log1m_ir[c] = a
        sum_ir[c] = s
        for g in range(N_GROUPS):
            v = cell_sums[0, c, _CELL_GROUP + g]
            for b in range(1, n_blocks):
                v += cell_sums[b, c, _CELL_GROUP + g]
            group_ir[g, c] = v


def _population_layers(pop_layers, pop_layer, n: int, grid) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's (cells, J) population columns and each flight's column (−1: the one population)."""
    if pop_layers is None:
        if pop_layer is not None:
            raise ValueError("pop_layer needs pop_layers")
        return np.empty((grid.nrows * grid.ncols, 0)), np.full(n, -1, dtype=np.int64)
    stack = np.asarray(pop_layers, dtype=np.float64)
    if stack.ndim != 3 or stack.shape[1:] != grid.shape:
        raise ValueError(f"pop_layers has shape {stack.shape}, expected (J, {grid.nrows}, {grid.ncols})")
    layer = np.ascontiguousarray(pop_layer, dtype=np.int64)
    if layer.shape != (n,) or (n and (layer.min() < 0 or layer.max() >= stack.shape[0])):
        raise ValueError(f"pop_layer must be ({n},) indices into the {stack.shape[0]} pop_layers")
    return np.ascontiguousarray(stack.reshape(stack.shape[0], -1).T), layer


def simulate_chunk(profiles, flight_id, weight, frontal_area, planform_area, population, grid, params: ModelParams,
                   seed: int, *, wind_u=None, wind_v=None, wind_hours_uv=None, threads: int = 1,
                   blocks: int | None = None, progress_batches: int = 20, estimator: str = "histogram", modes=None,
                   pop_layers=None, pop_layer=None) -> ChunkResult:
    """Simulate every run of a chunk of flights (or OD paths) and return its per-flight arrays and grids.

    Wind: per flight (``wind_u``, ``wind_v`` at 120 m, Blom) or, with ``wind_hours_uv`` (n×2),
    an hour drawn per run (He's shared OD paths).  Progress (runs done, rate, ETA) is logged
    after each of ``progress_batches`` batches of flights.  ``estimator``: one of
    :data:`ESTIMATORS` (``simulation.estimator``, docs/model.md §6.7); the runs drawn are the same.
    ``modes``: each flight's descent modes (:func:`ua_modes`, (n, ``_MODE_COLS``)); None: ballistic.
    ``pop_layers`` (J, rows, cols) and ``pop_layer`` (n,): the populations of the time of day
    (``docs/model.md`` §14), flight i's runs scored against ``pop_layers[pop_layer[i]]`` instead of
    ``population`` (which the IR does not use either way); None: every flight meets ``population``.
    ``blocks``: the contiguous blocks of each batch of flights whose grid sums are kept apart (a
    cell table each: ``blocks`` × cells × ``_CELL_COLS`` floats) and added in block order; the
    grids depend on it in their last bits, not on ``threads``, of which at most ``blocks`` work
    (the caller sets Numba's count, :func:`uastpr._numba.set_threads`).  None: ``threads``.
    """
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator '{estimator}' is not one of {', '.join(ESTIMATORS)}")
    smoothed = estimator == "smoothed"
    n = profiles.n_flights
    flight_id = np.ascontiguousarray(flight_id, dtype=np.int64)
    if flight_id.shape != (n,):
        raise ValueError(f"flight_id has shape {flight_id.shape}, expected ({n},)")
    if population.shape != grid.shape:
        raise ValueError(f"population shape {population.shape} does not match the grid {grid.shape}")
    wind = _kernel_wind(params, wind_hours_uv)
    if wind.per_run:
        wu = np.zeros(n)
        wv = np.zeros(n)
    else:
        wu = np.ascontiguousarray(wind_u, dtype=np.float64) * params.wind_speed_factor
        wv = np.ascontiguousarray(wind_v, dtype=np.float64) * params.wind_speed_factor
    if params.cd_sd == 0 and params.cd_mean < params.cd_min:
        raise ValueError("cd_mean < cd_min with cd_sd = 0: no admissible C_D")
    T = np.ascontiguousarray(profiles.duration, dtype=np.float64)
    K = params.n_runs(T)
    p_crash = params.p_crash(T)
    planform = np.ascontiguousarray(planform_area, dtype=np.float64)
    weight = np.ascontiguousarray(weight, dtype=np.float64)
    modes = np.zeros((n, _MODE_COLS)) if modes is None else np.ascontiguousarray(modes, dtype=np.float64)
    if modes.shape != (n, _MODE_COLS):
        raise ValueError(f"modes has shape {modes.shape}, expected ({n}, {_MODE_COLS})")
    layers, layer = _population_layers(pop_layers, pop_layer, n, grid)
    flights = KernelFlights(flight_id, weight, profiles.seg_start, profiles.seg_end, T, K, p_crash,
                            np.ascontiguousarray(frontal_area, dtype=np.float64), planform, wu, wv, modes, layer)
    blocks = max(1, int(threads if blocks is None else blocks))
    cell_sums = np.empty((blocks, grid.nrows * grid.ncols, _CELL_COLS))
    _init_tables(cell_sums, np.ascontiguousarray(population, dtype=np.float64).ravel())
    # the output grids, allocated (and their pages touched: one write per 4 KiB page) with the
    # tables, before the kernel, so that a machine short of memory fails here; _collect_grids
    # writes every element
    log1m_ir, sum_ir = np.empty(grid.nrows * grid.ncols), np.empty(grid.nrows * grid.ncols)
    group_ir = np.empty((N_GROUPS, grid.nrows * grid.ncols))
    for a in (log1m_ir, sum_ir, group_ir):
        a.reshape(-1)[::512] = 0.0
    out = KernelOut(np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, params.fn_max)))
    model, segments, kgrid = _kernel_model(params), _kernel_segments(profiles), _kernel_grid(grid)
    total = int(K.sum())
    start = time.perf_counter()
    done = 0
    step = max(1, -(-n // progress_batches))
    for lo in range(0, n, step):  # batches only for progress reports; each flight's result is unchanged
        sl = slice(lo, min(lo + step, n))
        _simulate(model, np.uint64(seed), KernelFlights(*(a[sl] for a in flights)), segments, wind, kgrid,
                  KernelOut(*(a[sl] for a in out)), cell_sums, layers, smoothed)
        done += int(K[sl].sum())
        el = time.perf_counter() - start
        rate = done / el if el > 0 else float("nan")
        log.info("%d of %d runs (%.0f %%), %.2f M runs/s, ETA %.0f s", done, total, 100 * done / max(total, 1),
                 rate / 1e6, (total - done) / rate if rate > 0 else float("nan"))
    seconds = time.perf_counter() - start
    _collect_grids(cell_sums, log1m_ir, sum_ir, group_ir)
    cgrf, cgrf_var = cgrf_estimate(p_crash, planform, params.shelter_probability, out.sum_x, out.sum_x2, K)
    return ChunkResult(
        flight_id=flight_id, weight=weight, duration_s=T, p_crash=p_crash, n_runs=K, n_outside=out.n_outside,
        sum_pf=out.sum_pf, cgrf=cgrf, cgrf_var=cgrf_var, fn=out.fn,
        log1m_ir=log1m_ir.reshape(grid.shape), sum_ir=sum_ir.reshape(grid.shape),
        runs_done=total, seconds=seconds,
        group_ir=group_ir.reshape(N_GROUPS, *grid.shape),
    )


#: Columns of :func:`crash_runs` taken from the run buffer, by row.
_RUN_COLUMNS = {"x0_m": _RUN_X0, "y0_m": _RUN_Y0, "z0_m": _RUN_Z0, "vx0_ms": _RUN_VX0, "vy0_ms": _RUN_VY0,
                "vz0_ms": _RUN_VZ0, "kdrag_per_m": _RUN_KDRAG, "mass_kg": _RUN_MASS, "wind_u_ms": _RUN_WIND_U,
                "wind_v_ms": _RUN_WIND_V, "x_m": _RUN_X, "y_m": _RUN_Y, "t_s": _RUN_T, "vx_ms": _RUN_VX,
                "vy_ms": _RUN_VY, "vz_ms": _RUN_VZ, "mode": _RUN_MODE}


def crash_runs(profiles, index: int, flight_id: int, frontal_area: float, planform_area: float, population, grid,
               params: ModelParams, seed: int, *, wind_uv=(0.0, 0.0), wind_hours_uv=None, n_runs: int | None = None,
               first_run: int = 0, modes=None):
    """Every crash run of one flight, as a table (for checks and diagnostics; the kernel's own code path).

    Runs ``first_run .. first_run+n_runs-1`` of the flight (default: ``first_run`` to K_i − 1),
    the same rows as in one call for all its runs (the He path jobs take a long path's runs in
    blocks).  ``modes``: the UA type's descent modes (:func:`mode_row`); None: ballistic.

    Columns: ``x0_m, y0_m, z0_m, vx0_ms, vy0_ms, vz0_ms`` (perturbed failure state), ``kdrag_per_m``,
    ``mass_kg``, ``wind_u_ms, wind_v_ms`` (at 120 m), ``x_m, y_m, t_s, vx_ms, vy_ms, vz_ms`` (impact),
    ``energy_j``, ``p_fatality`` (P(F|E)), ``cell`` (flat index on ``grid``, −1 outside), ``mode``
    (``MODE_*``), ``area_factor`` (the run's crash area over ``planform_area``: 1 but for a glide).
    """
    import pandas as pd

    T = float(profiles.duration[index])
    K = int(n_runs if n_runs is not None else params.n_runs(np.array([T]))[0] - first_run)
    f = params.wind_speed_factor
    one = slice(index, index + 1)
    flights = KernelFlights(np.array([flight_id], dtype=np.int64), np.ones(1), profiles.seg_start[one],
                            profiles.seg_end[one], np.array([T]), np.array([K], dtype=np.int64),
                            params.p_crash(np.array([T])), np.array([float(frontal_area)]),
                            np.array([float(planform_area)]), np.array([float(wind_uv[0] * f)]),
                            np.array([float(wind_uv[1] * f)]),
                            (np.zeros(_MODE_COLS) if modes is None else np.asarray(modes, dtype=np.float64))
                            .reshape(1, _MODE_COLS), np.full(1, -1, dtype=np.int64))
    model = _kernel_model(params)
    runs = np.empty((_RUN_ROWS, K))
    impact_cell = np.empty(K, dtype=np.int64)
    p_fatal = np.empty(K)
    fn = np.zeros((1, params.fn_max))
    terms = np.empty((params.fn_max + _POISSON_TERMS + 1, _POISSON_BLOCK))
    _draw_runs(model, np.uint64(seed), flights, 0, _kernel_segments(profiles), _kernel_wind(params, wind_hours_uv),
               runs, 0, int(first_run))
    _descend_buffer(runs, K, model)
    _score_runs(model, _kernel_grid(grid), 0, K, float(planform_area),
                np.ascontiguousarray(population, dtype=np.float64).ravel(), runs[_RUN_X], runs[_RUN_Y], runs[_RUN_VX],
                runs[_RUN_VY], runs[_RUN_VZ], runs[_RUN_MASS], runs[_RUN_MODE], runs[_RUN_AREA], MODE_GLIDE,
                runs[_RUN_MU], 0, impact_cell, p_fatal, fn, terms, np.empty(K), np.empty((3, K)))
    df = pd.DataFrame({c: runs[r].copy() for c, r in _RUN_COLUMNS.items()})
    df["energy_j"] = 0.5 * df["mass_kg"] * (df["vx_ms"] ** 2 + df["vy_ms"] ** 2 + df["vz_ms"] ** 2)
    glide = runs[_RUN_MODE] == MODE_GLIDE
    area_factor = np.ones(K)
    area_factor[glide] = runs[_RUN_AREA, glide] / float(planform_area)
    df["p_fatality"] = np.where(glide, p_fatality(df["energy_j"].to_numpy(), params.fatality_a_j, params.fatality_b),
                                p_fatal)
    df["cell"] = impact_cell
    df["mode"] = df["mode"].astype(np.int8)
    df["area_factor"] = area_factor
    return df
