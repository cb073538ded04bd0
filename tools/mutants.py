#!/usr/bin/env python
"""Mutation harness: plant one small, plausible bug at a time in the model code and check
that the unit tests notice.

    .venv/bin/python tools/mutants.py               # every mutation, then the table
    .venv/bin/python tools/mutants.py --list        # the mutations, their files and tests
    .venv/bin/python tools/mutants.py --check       # only check that every snippet matches once
    .venv/bin/python tools/mutants.py --only NAME   # one mutation (repeat --only for several)
    .venv/bin/python tools/mutants.py --self-test   # the canary fires when the copy is not imported
    .venv/bin/python tools/mutants.py --only NAME --show   # ... with the end of its pytest output

Each mutation in :data:`MUTANTS` names a file, an exact snippet of it, its replacement and the
test files that should catch it.  Before anything runs, every snippet must occur exactly once
in its file (the harness stops, listing each that does not, so the list cannot rot silently as
the code changes; ``tests/test_mutants.py`` checks the same).

The harness first copies the repository (without ``.git``, ``.venv`` and outputs) to a
scratch snapshot, so that edits to the worktree during a run change nothing.  For each
mutation it copies the snapshot, applies the edit to the copy and runs
``python -m pytest -x -q -p no:cacheprovider -m "not slow" <tests>`` in that copy with

* ``PYTHONPATH`` = the copy's ``src`` (ahead of the ``.pth`` file that puts this worktree's
  ``src`` on the path), and a canary plugin that stops the run (exit 97) unless the mutated
  module is imported from the copy and holds the replacement;
* a fresh, empty ``NUMBA_CACHE_DIR`` (Numba's cache does not notice an edit in a module whose
  kernel another module's kernel inlines), ``NUMBA_NUM_THREADS=1``, no bytecode written;
* a timeout (``--timeout``, 300 s): a mutant that hangs the tests counts as killed.

First a baseline run of the union of the selected tests on the unmutated copy must pass (a
failing baseline would "kill" every mutant).  Then the table: mutation, module, killed or
survived, the first failing test, seconds.  Exit status 0 when every mutation was killed, 1
when some survived, 2 for a harness error (a snippet that does not match, a failed baseline,
a canary that fired).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_IGNORE = shutil.ignore_patterns(".git", ".venv", "results", "logs", "benchmarks", ".snakemake", "__pycache__",
                                 ".pytest_cache", "*.pyc", ".ruff_cache")
#: Exit status of the canary plugin when the mutated code is not what the tests import.
_CANARY_EXIT = 97

S = "src/uastpr/"
T_DESCENT = ("tests/test_descent.py", "tests/test_exact.py")
T_FATALITY = ("tests/test_fatality.py", "tests/test_exact.py")
T_SIM = ("tests/test_exact.py", "tests/test_simulate.py")
T_RNG = ("tests/test_exact.py", "tests/test_simulate.py", "tests/test_demand.py")
T_PROFILE = ("tests/test_profile.py", "tests/test_exact.py")
T_DEMAND = ("tests/test_demand.py",)
T_CENSUS = ("tests/test_census.py",)
T_WIND = ("tests/test_wind.py",)
T_SHELTER = ("tests/test_shelter.py",)
T_CRS = ("tests/test_crs.py",)
T_IND = ("tests/test_indicators.py", "tests/test_simulate.py")
T_CORE = ("tests/test_estimator_core.py", "tests/test_simulate.py", "tests/test_stages.py")
T_STORE = ("tests/test_indicators.py", "tests/test_simulate.py", "tests/test_stages.py")
T_REDUCE = ("tests/test_indicators.py", "tests/test_simulate.py", "tests/test_stages.py")
T_UNC = ("tests/test_uncertainty.py", "tests/test_indicators.py")
T_VOLUME = ("tests/test_volume_plan.py", "tests/test_volume_aware.py")
T_MODES = ("tests/test_mode_mix.py",)
T_CHUTE = ("tests/test_descent_modes.py",)
T_POPSRC = ("tests/test_population_sources.py",)
T_PLAN = ("tests/test_plan.py",)
T_SORA = ("tests/test_sora.py",)
T_RIN = ("tests/test_routes_in.py",)
T_RIO = ("tests/test_routes_io.py",)
T_KML = ("tests/test_kml.py",)
T_INTENTS = ("tests/test_intents.py",)
T_TOD = ("tests/test_time_of_day.py",)
T_MAP = ("tests/test_webmap.py", "tests/test_config.py")
T_NAMES = ("tests/test_names.py",)


@dataclass(frozen=True)
class Mutant:
    """One planted bug: in ``file`` (relative to the repository), ``original`` (which must occur
    exactly once) becomes ``replacement``; ``tests`` are the test files that should fail."""

    name: str
    file: str
    original: str
    replacement: str
    tests: tuple[str, ...]

    @property
    def module(self) -> str:
        return self.file.removeprefix(S).removesuffix(".py").replace("/", ".")

    @property
    def import_name(self) -> str:
        return "uastpr." + self.module


M = Mutant
MUTANTS: tuple[Mutant, ...] = (
    # --- descent: the ballistic kernel and its public wrapper
    M("descent-drag-factor-no-half", S + "physics/descent.py",
      "kdrag = c * a * float(air_density) / (2.0 * m)", "kdrag = c * a * float(air_density) / m", T_DESCENT),
    M("descent-default-gravity-9.8", S + "physics/descent.py",
      "    gravity: float = 9.81,\n) -> dict:", "    gravity: float = 9.8,\n) -> dict:", T_DESCENT),
    M("descent-wind-y-sign", S + "physics/descent.py",
      "ry = vy - wv * s", "ry = vy + wv * s", T_DESCENT),
    M("descent-wind-floor-1m", S + "physics/descent.py",
      "WIND_FLOOR_M = 2.0", "WIND_FLOOR_M = 1.0", T_DESCENT),
    M("descent-octave-factor-off-by-one", S + "physics/descent.py",
      "f = (2.0 ** np.arange(1, _OCT_N + 1) / z_ref) ** alpha", "f = (2.0 ** np.arange(0, _OCT_N) / z_ref) ** alpha",
      T_DESCENT),
    M("descent-lane-stage3-height", S + "physics/descent.py",
      "z3 = w[S + _Z * L + j] + (0.5 * h) * w[(_V2 + 2) * L + j]",
      "z3 = w[S + _Z * L + j] + (0.5 * h) * w[S + _VZ * L + j]",
      T_DESCENT),
    M("descent-impact-velocity-end-of-step", S + "physics/descent.py",
      "wz = _hermite3(th, h, vz, az, uz, bz)", "wz = uz", T_DESCENT),
    M("descent-land-many-newton-never-stops", S + "physics/descent.py",
      "now = (dn != 0.0) | (abs(d) < _NEWTON_TOL)", "now = dn != 0.0", T_DESCENT),
    M("descent-lane-rate-floor-no-g", S + "physics/descent.py",
      "pre[4, i] = math.sqrt(gravity_ms2 * k)", "pre[4, i] = math.sqrt(k)", T_DESCENT),
    M("descent-landed-list-index", S + "physics/descent.py",
      "free[nfree] = j", "free[nfree] = nfree", T_DESCENT),
    M("descent-energy-no-half", S + "physics/descent.py",
      'energy = 0.5 * m * np.einsum("ij,ij->i", out[:, 3:], out[:, 3:])',
      'energy = m * np.einsum("ij,ij->i", out[:, 3:], out[:, 3:])', T_DESCENT),
    # --- fatality
    M("fatality-sqrt2-dropped", S + "physics/fatality.py",
      "_INV_SQRT2 = 1.0 / math.sqrt(2.0)", "_INV_SQRT2 = 1.0 / 2.0", T_FATALITY),
    M("fatality-log-sign", S + "physics/fatality.py",
      "0.5 * math.erfc(-math.log(e / a) / b * _INV_SQRT2)", "0.5 * math.erfc(math.log(e / a) / b * _INV_SQRT2)",
      T_FATALITY),
    M("fatality-default-a-103", S + "physics/fatality.py",
      "def p_fatality(energy_j, a_j: float = 101.6", "def p_fatality(energy_j, a_j: float = 103.0", T_FATALITY),
    M("fatality-many-ln2-lo-dropped", S + "physics/fatality.py",
      "u = (k * _LN2_HI + (lnm + k * _LN2_LO)) / b", "u = (k * _LN2_HI + lnm) / b", T_FATALITY),
    M("fatality-many-mantissa-not-halved", S + "physics/fatality.py",
      "m = 0.5 * m if big else m", "m = m if big else m", T_FATALITY),
    M("fatality-many-exp-term", S + "physics/fatality.py",
      "q23 = 0.5 + r * (1.0 / 6.0)", "q23 = 0.5 + r * (1.0 / 5.0)", T_FATALITY),
    M("fatality-many-tails-swapped", S + "physics/fatality.py",
      "v = q if u < 0.0 else 1.0 - q", "v = q if u > 0.0 else 1.0 - q", T_FATALITY),
    # --- simulate: the crash kernel and its wrappers
    M("simulate-energy-no-half", S + "risk/estimator.py",
      "energy[k - o] = 0.5 * mass[k] * (", "energy[k - o] = mass[k] * (", T_SIM),
    M("simulate-energy-drops-vz", S + "risk/estimator.py",
      "(vxk ** 2 + vyk ** 2 + vzk ** 2)", "(vxk ** 2 + vyk ** 2)", T_SIM),
    M("simulate-cell-column-rounded", S + "risk/estimator.py",
      "col = int(math.floor((xi - xmin) / cell))", "col = int(math.floor((xi - xmin) / cell + 0.5))", T_SIM),
    M("simulate-cell-row-truncated", S + "risk/estimator.py",
      "row = int(math.floor((ymax - yi) / cell))", "row = int((ymax - yi) / cell)", T_SIM),
    M("simulate-cell-flat-index-nrows", S + "risk/estimator.py",
      "impact_cell[k] = row * ncols + col if", "impact_cell[k] = row * nrows + col if", T_SIM),
    M("simulate-kdrag-no-half", S + "risk/simulate.py",
      "runs[_RUN_KDRAG, c] = cd * frontal * rho_air / (2.0 * m)", "runs[_RUN_KDRAG, c] = cd * frontal * rho_air / m",
      T_SIM),
    M("simulate-kdrag-constant-air-density", S + "risk/simulate.py",
      "rho_air = model.air_density_kgm3", "rho_air = 1.225", T_SIM),
    M("estimator-p-crash-linearised", S + "risk/estimator.py",
      "return -np.expm1(-failure_rate_per_h * np.asarray(duration_s, dtype=float) / 3600.0)",
      "return failure_rate_per_h * np.asarray(duration_s, dtype=float) / 3600.0", T_SIM),
    M("estimator-p-crash-minutes", S + "risk/estimator.py",
      "np.asarray(duration_s, dtype=float) / 3600.0)", "np.asarray(duration_s, dtype=float) / 60.0)", T_SIM),
    M("simulate-n-runs-round", S + "risk/simulate.py",
      "np.ceil(duration_s * self.runs_per_second - 1e-9)", "np.round(duration_s * self.runs_per_second)", T_SIM),
    M("simulate-cd-second-candidate-reuses-first", S + "risk/simulate.py",
      "cd = cd_mean + cd_sd * rng.normal(key, DRAW_CD + 1)", "cd = cd_mean + cd_sd * c1", T_SIM),
    M("simulate-cd-candidates-share-the-wind-hour-draw", S + "risk/simulate.py",
      "            if d == DRAW_WIND_HOUR - 1:", "            if d == -1:", T_SIM),
    M("simulate-altitude-error-uses-horizontal-sigma", S + "risk/simulate.py",
      "max(z + sv * n3, 0.0)", "max(z + sh * n3, 0.0)", T_SIM),
    M("simulate-failure-time-draw-index", S + "risk/simulate.py",
      "u0[k] = rng.uniform(key, DRAW_FAILURE_TIME)", "u0[k] = rng.uniform(key, DRAW_STATE)", T_SIM),
    M("simulate-flight-key-ignores-flight", S + "risk/simulate.py",
      "fkey = rng.flight_key(seed, fid)", "fkey = rng.flight_key(seed, 0)", T_SIM),
    M("simulate-wind-v-from-u", S + "risk/simulate.py",
      "runs[_RUN_WIND_V, c] = hours_v[h]", "runs[_RUN_WIND_V, c] = hours_u[h]", T_SIM),
    M("simulate-ir-coef-drops-planform", S + "risk/simulate.py",
      "coef = p_crash[i] * planform[i] / (area * Ki)", "coef = p_crash[i] / (area * Ki)", T_SIM),
    M("simulate-ir-sum-unweighted", S + "risk/estimator.py",
      "sums[c, _CELL_SUM_IR] += w * r", "sums[c, _CELL_SUM_IR] += r", T_SIM),
    M("simulate-fn-mu-sheltered", S + "risk/estimator.py",
      "unshelt = 1.0 - model.shelter_probability", "unshelt = model.shelter_probability", T_SIM),
    M("simulate-fn-mu-drops-planform", S + "risk/estimator.py",
      "mu = dens * unshelt * planform * pf", "mu = dens * unshelt * pf", T_SIM),
    M("simulate-log1m-series-truncated", S + "risk/estimator.py",
      "return -r * (1.0 + r * (0.5 + r * (1.0 / 3.0 + r * 0.25)))", "return -r * (1.0 + r * (0.5 + r * (1.0 / 3.0)))",
      T_SIM),
    M("estimator-cgrf-var-biased", S + "risk/estimator.py",
      "(sum_x2 - K * mean_x ** 2) / np.maximum(K - 1, 1)", "(sum_x2 - K * mean_x ** 2) / K", T_SIM),
    # --- rng: counter-based keys and draws
    M("rng-run-key-flight-and-run-swapped", S + "physics/rng.py",
      "return hash2(flight_key(seed, flight), np.uint64(run))",
      "return hash2(flight_key(seed, run), np.uint64(flight))", T_RNG),
    M("rng-run-key-ignores-flight", S + "physics/rng.py",
      "return hash2(np.uint64(seed), np.uint64(flight))",
      "return hash2(np.uint64(seed), np.uint64(0))", T_RNG),
    M("rng-uniform-draw-offset", S + "physics/rng.py",
      "(np.uint64(draw) + np.uint64(1)) * _GOLDEN", "np.uint64(draw) * _GOLDEN", T_RNG),
    M("rng-uniform-no-half-ulp", S + "physics/rng.py",
      "return min((float(z >> _S11) + 0.5) * _TWO_M53, _BELOW_ONE)",
      "return min(float(z >> _S11) * _TWO_M53, _BELOW_ONE)", T_RNG),
    M("rng-uniform-top-cell-unclamped", S + "physics/rng.py",
      "return min((float(z >> _S11) + 0.5) * _TWO_M53, _BELOW_ONE)", "return (float(z >> _S11) + 0.5) * _TWO_M53",
      T_RNG),
    M("rng-mix-shift", S + "physics/rng.py",
      "_S27 = np.uint64(27)", "_S27 = np.uint64(29)", T_RNG),
    M("rng-normal-tail-by-the-central-formula", S + "physics/rng.py",
      "return ndtri_tail(p) if is_tail(p) else central", "return central", T_RNG),
    M("rng-ndtri-tail-sign", S + "physics/rng.py",
      "return x if p < _P_LOW else -x", "return -x if p < _P_LOW else x", T_RNG),
    M("rng-uniforms-for-key-swapped", S + "physics/rng.py",
      "out[i] = uniform(hash2(np.uint64(seed), np.uint64(ids[i])), stream)",
      "out[i] = uniform(hash2(np.uint64(ids[i]), np.uint64(seed)), stream)", T_RNG),
    # --- profile: nominal flights
    M("profile-leg-masses-swapped", S + "physics/profile.py",
      "vc, va, vd, m_out, 0,", "vc, va, vd, m_in, 0,", T_PROFILE),
    M("profile-inbound-extra-height-dropped", S + "physics/profile.py",
      "return h_hover, h_cruise, h_cruise + extra", "return h_hover, h_cruise, h_cruise", T_PROFILE),
    M("profile-short-leg-peak-uses-ascent-twice", S + "physics/profile.py",
      "dh = length / (vc * (1.0 / va + 1.0 / vd))", "dh = length / (vc * (1.0 / va + 1.0 / va))", T_PROFILE),
    M("profile-state-at-boundary-earlier-segment", S + "physics/profile.py",
      "        if t0[mid] <= t:\n", "        if t0[mid] < t:\n", T_PROFILE),
    M("profile-hover-up-at-descent-speed", S + "physics/profile.py",
      "t_hover_up = h_hover / va", "t_hover_up = h_hover / vd", T_PROFILE),
    # --- demand
    M("demand-y-in-cell-uses-x-stream", S + "planning/demand.py",
      'dest_y = grid.ymax - (row + draw("y_in_cell")) * grid.cell',
      'dest_y = grid.ymax - (row + draw("x_in_cell")) * grid.cell', T_DEMAND),
    M("demand-range-one-way", S + "planning/demand.py",
      "ua_type = choose_ua_type(payload, 2.0 * distance, types)", "ua_type = choose_ua_type(payload, distance, types)",
      T_DEMAND),
    M("demand-key-ignores-domain", S + "planning/demand.py",
      "key = rng.hash2(np.uint64(seed), np.uint64(DEMAND_DOMAIN))", "key = np.uint64(seed)", T_DEMAND),
    M("demand-payload-scale", S + "planning/demand.py",
      'payload = a + (b - a) * draw("payload")', 'payload = a + b * draw("payload")', T_DEMAND),
    M("demand-he-radius-strict", S + "planning/demand.py",
      "in_area = distance <= radius_m", "in_area = distance < radius_m",
      T_DEMAND),
    M("demand-he-density-per-m2", S + "planning/demand.py",
      "density = od_pop / (n_cells * grid.cell_area / 1e6)", "density = od_pop / (n_cells * grid.cell_area / 1e3)",
      T_DEMAND),
    # --- census
    M("census-aligned-columns-clipped-by-nrows", S + "inputs/census.py",
      "cc0, cc1 = max(c0[i], 0), min(c1[i], grid.ncols)", "cc0, cc1 = max(c0[i], 0), min(c1[i], grid.nrows)",
      T_CENSUS),
    M("census-uniform-density-units", S + "inputs/census.py",
      "density_per_km2 * grid.cell_area / 1e6", "density_per_km2 * grid.cell_area / 1e4", T_CENSUS),
    M("census-residents-within-strict", S + "inputs/census.py",
      "return float(population[grid.distance_from(*xy) <= radius_m].sum())",
      "return float(population[grid.distance_from(*xy) < radius_m].sum())", T_CENSUS),
    M("census-multipoint-persons-not-shared", S + "inputs/census.py",
      'pop = np.repeat(points["population"].to_numpy(dtype=float) / np.maximum(parts, 1), parts)',
      'pop = np.repeat(points["population"].to_numpy(dtype=float), parts)', T_CENSUS),
    # --- descent modes (the mix in the kernel, the parachute and glide kernels)
    M("simulate-mode-draw-shares-the-failure-time", S + "risk/simulate.py",
      "u = rng.uniform(key, DRAW_MODE)", "u = rng.uniform(key, DRAW_FAILURE_TIME)", T_MODES),
    M("simulate-failed-parachute-still-opens", S + "risk/simulate.py",
      "            runs[_RUN_MODE, c] = MODE_CHUTE_FAILED\n            return",
      "            runs[_RUN_MODE, c] = MODE_CHUTE_FAILED", T_MODES),
    M("simulate-glide-area-not-weighted", S + "risk/estimator.py",
      "pf *= glide_area[k] / planform", "pf *= 1.0", T_MODES),
    M("simulate-canopy-drag-per-unit-mass-dropped", S + "risk/simulate.py",
      "runs[_RUN_M1, c] = mt[_MODE_CANOPY_CDA] * rho_air / (2.0 * mass)",
      "runs[_RUN_M1, c] = mt[_MODE_CANOPY_CDA] * rho_air / 2.0", T_MODES),
    # --- shelter
    M("shelter-exposed-population-sheltered", S + "inputs/shelter.py",
      "return pop * (1.0 - ps)", "return pop * ps", T_SHELTER),
    M("shelter-kernel-constant-kept-when-spatial", S + "inputs/shelter.py",
      "return float(self.probability) if self.is_constant else 0.0",
      "return float(self.probability) if self.is_constant else DEFAULT_SHELTER", T_SHELTER),
    M("shelter-uncovered-part-ignored", S + "inputs/shelter.py",
      "ps = np.where(covered == 1.0, mean, covered * mean + (1.0 - covered) * outside)",
      "ps = np.where(covered == 1.0, mean, mean)", T_SHELTER),
    # --- wind
    M("wind-u-sign", S + "inputs/wind.py",
      "return -s * np.sin(rad), -s * np.cos(rad)", "return s * np.sin(rad), -s * np.cos(rad)", T_WIND),
    M("wind-shear-ratio-inverted", S + "inputs/wind.py",
      "(REFERENCE_HEIGHT_M / measurement_height_m) ** shear_exponent",
      "(measurement_height_m / REFERENCE_HEIGHT_M) ** shear_exponent", T_WIND),
    M("wind-cutoff-inclusive", S + "inputs/wind.py",
      '"above_cutoff": s120 > cutoff_speed_ms,', '"above_cutoff": s120 >= cutoff_speed_ms,', T_WIND),
    M("wind-calm-keeps-speed", S + "inputs/wind.py",
      "fh10 = np.where(calm, 0.0, np.asarray(speed_ms, dtype=float))", "fh10 = np.asarray(speed_ms, dtype=float)",
      T_WIND),
    M("wind-variable-direction-ignores-seed", S + "inputs/wind.py",
      "dd[variable] = 360.0 * uniforms_for(seed,", "dd[variable] = 360.0 * uniforms_for(0,", T_WIND),
    M("wind-hour-block-start", S + "inputs/wind.py",
      'time = date + pd.to_timedelta(raw["HH"], unit="h")', 'time = date + pd.to_timedelta(raw["HH"] - 1, unit="h")',
      T_WIND),
    M("wind-grid-rotation-sign", S + "inputs/wind.py",
      "g = np.mod(dd - float(convergence_deg), 360.0)", "g = np.mod(dd + float(convergence_deg), 360.0)", T_CRS),
    M("wind-grid-rotation-dropped", S + "inputs/wind.py",
      'u, v = direction_to_uv(out["speed120_ms"].to_numpy(), dd_grid)',
      'u, v = direction_to_uv(out["speed120_ms"].to_numpy(), out["dd_deg"].to_numpy())', T_CRS),
    # --- indicators
    M("indicators-se-weights-not-squared", S + "risk/indicators.py",
      "self.var += float(np.sum(w * w * var))", "self.var += float(np.sum(w * var))", T_IND),
    M("indicators-cgrfh-var-hours-not-squared", S + "risk/indicators.py",
      "self.fh_var += float(np.sum(w * w * var / hours ** 2))", "self.fh_var += float(np.sum(w * w * var / hours))",
      T_IND),
    M("indicators-ci-z-1645", S + "risk/indicators.py",
      '"annual_cgr_ci95": [annual - 1.96 * se, annual + 1.96 * se]',
      '"annual_cgr_ci95": [annual - 1.645 * se, annual + 1.645 * se]', T_IND),
    M("indicators-fn-sum-form", S + "risk/indicators.py",
      '"r_fn": float(-np.expm1(v))', '"r_fn": float(-v)', T_IND),
    M("indicators-contour-inclusive", S + "risk/indicators.py",
      "        m = ir > level\n        contours.append", "        m = ir >= level\n        contours.append", T_IND),
    M("indicators-service-area-strict", S + "risk/indicators.py",
      "in_area = grid.distance_from_hubs(hubs) <= service_radius_m",
      "in_area = grid.distance_from_hubs(hubs) < service_radius_m", T_IND),
    M("indicators-cgr-threshold-rounded", S + "risk/indicators.py",
      "return float(c * zeta(alpha))", "return 1.65e-3", T_IND),
    # --- intervals (docs/model.md 6.6)
    M("simulate-groups-ignore-the-flight-offset", S + "risk/simulate.py",
      "g = _CELL_GROUP + _group_offset(seed, fids[i])", "g = _CELL_GROUP", T_SIM),
    M("indicators-cell-variance-biased", S + "risk/intervals.py",
      "return G / (G - 1) * acc", "return acc", T_UNC),
    M("indicators-whole-mc-se-of-the-mean", S + "risk/indicators.py",
      "se_mc = math.sqrt(n_y * m2_y / (n_y - 1))", "se_mc = math.sqrt(m2_y / (n_y - 1))", T_UNC),
    M("indicators-contour-se-weights-not-squared", S + "risk/intervals.py",
      "np.sum(q * np.asarray(a, dtype=float) ** 2)", "np.sum(q * np.asarray(a, dtype=float))", T_UNC),
    # --- the estimator core of path simulations (docs/model.md §6.9)
    M("estimator-poisson-tail-off-by-one", S + "risk/estimator.py",
      "pdtrc(n - 1, mu[hit])", "pdtrc(n, mu[hit])", T_CORE),
    M("estimator-sum-ir-unweighted", S + "risk/estimator.py",
      "        lin[c] += w * r", "        lin[c] += r", T_CORE),
    M("estimator-sum-pf-weighted-by-density", S + "risk/estimator.py",
      "        spf += f\n", "        spf += x\n", T_CORE),
    M("estimator-run-index-restarts-per-block", S + "risk/estimator.py",
      "first = np.repeat(starts - self.seen[paths],", "first = np.repeat(starts,", T_CORE),
    M("estimator-piece-share-ignored", S + "risk/estimator.py",
      "            tab[c, _PATH_PF] += f * fr", "            tab[c, _PATH_PF] += f", T_CORE),
    M("estimator-track-density-not-averaged", S + "risk/estimator.py",
      "            rho += fr * (tab[c, _DENS] if lay < 0 else dens_layers[c, lay])",
      "            rho += (tab[c, _DENS] if lay < 0 else dens_layers[c, lay])", T_CORE),
    M("estimator-cell-density-never-copied", S + "risk/estimator.py",
      "                tab[c, _DENS] = dens[c]\n", "                tab[c, _DENS] = 0.0\n", T_CORE),
    M("estimator-reached-cells-not-marked", S + "risk/estimator.py",
      "        self.reached[cells] = True\n", "        self.reached[cells[:1]] = True\n", T_CORE),
    M("estimator-point-runs-nav-error-added", S + "risk/estimator.py",
      "n = _point_cells(lines[0, q] - dx[q], lines[1, q] - dy[q], sigma,",
      "n = _point_cells(lines[0, q] + dx[q], lines[1, q] - dy[q], sigma,", T_CORE),
    M("estimator-nav-error-north-from-east-draw", S + "risk/estimator.py",
      "dy[q] = sigma * rng.ndtri(rng.uniform(key, DRAW_STATE + 1))",
      "dy[q] = sigma * rng.ndtri(rng.uniform(key, DRAW_STATE + 2))", T_CORE),
    M("estimator-point-kernel-rows-flipped", S + "risk/estimator.py",
      "    r0, my = _axis_weights(-uy, -ymax, cell, nrows, sigma, wy)\n    n = 0",
      "    r0, my = _axis_weights(uy, -ymax, cell, nrows, sigma, wy)\n    n = 0", T_CORE),
    M("route-plan-validator-without-schema", S + "inputs/qgc_plan.py",
      "    return jsonschema.Draft202012Validator(plan_schema())",
      "    return jsonschema.Draft202012Validator({})", ("tests/test_routes_io.py",)),
    M("estimator-piece-index-off-by-one", S + "risk/estimator.py",
      "    j = min(int(at * n), n - 1)", "    j = min(int(at * n) + 1, n - 1)", T_CORE),
    M("estimator-traversal-steps-two-columns", S + "risk/estimator.py",
      "            col += stx\n", "            col += 2 * stx\n", T_CORE),
    M("estimator-footprint-backwards", S + "risk/estimator.py",
      "            out[0, q] = x[q] - vx * before", "            out[0, q] = x[q] + vx * before", T_CORE),
    M("estimator-climb-counted-level", S + "risk/estimator.py",
      "    return v[s, 2] == 0.0 and (v[s, 0] != 0.0 or v[s, 1] != 0.0)", "    return v[s, 0] != 0.0 or v[s, 1] != 0.0",
      T_CORE),
    M("estimator-group-term-drops-piece-share", S + "risk/estimator.py",
      "            tab[c, gc] += term * fr", "            tab[c, gc] += term", T_CORE),
    M("estimator-close-drops-flights", S + "risk/estimator.py",
      "        log1m[c] += w * math.log1p(-r)", "        log1m[c] += math.log1p(-r)", T_CORE),
    M("indicators-track-contour-normal-quantile", S + "risk/intervals.py",
      "        return contour_jackknife(group_ir, [level], weights)[level], t95(G - 1)",
      "        return contour_jackknife(group_ir, [level], weights)[level], 1.0", T_CORE),
    M("indicators-track-contour-subsets-not-rescaled", S + "risk/intervals.py",
      "            count += scale * s > level_sum", "            count += s > level_sum",
      T_UNC),
    M("indicators-track-contour-delete-one", S + "risk/intervals.py",
      "    return max(1, G // 2)", "    return max(1, G - 1)", T_UNC),
    M("indicators-track-contour-prefix-not-checked", S + "risk/intervals.py",
      "        while d < m - 1 and subsets[q, d] == prev[d]:", "        while d < m - 1 and prev[d] >= 0:", T_UNC),
    M("indicators-pairwise-sum-not-halved", S + "risk/intervals.py",
      "    if n <= 128:\n        return _block_sum(a, idx, lo, n)",
      "    if True:\n        return _block_sum(a, idx, lo, n)", T_UNC),
    M("simulate-blocks-follow-threads", S + "risk/simulate.py",
      "    blocks = max(1, int(threads if blocks is None else blocks))", "    blocks = max(1, int(threads))", T_SIM),
    M("settings-sensitivity-never-base", S + "settings.py",
      "    return sensitivity_config(cfg, param, value) == dict(cfg)", "    return False", ("tests/test_stages.py",)),
    M("stages-leave-output-not-flushed", S + "stages/__init__.py",
      "    for stream in (sys.stdout, sys.stderr):", "    for stream in ():", ("tests/test_workdir.py",)),
    # --- store
    M("store-fn-columns-off-by-one", S + "risk/store.py",
      'cols[f"fn_ge_{n + 1}"] = fn[:, n]', 'cols[f"fn_ge_{n}"] = fn[:, n]', T_STORE),
    M("store-overlap-check-misses-shared-flight", S + "risk/store.py",
      "(last is not None and ids[0] <= last)", "(last is not None and ids[0] < last)", T_STORE),
    # --- the reduction (stages.indicators.reduce_simulation, its sums risk.store.ChunkSums)
    M("reduce-cgrfh-per-minute", S + "risk/store.py",
      'table["cgrfh"] = table["cgrf"] / (table["duration_s"] / 3600.0)',
      'table["cgrfh"] = table["cgrf"] / (table["duration_s"] / 60.0)', T_REDUCE),
    M("reduce-ir-raster-sum-form", S + "risk/store.py",
      "        return -np.expm1(self.log_sum)", "        return self.sum_ir", T_REDUCE),
    M("reduce-sum-ir-last-chunk-only", S + "risk/store.py",
      "self.sum_ir += lin", "self.sum_ir = lin", T_REDUCE),
    # --- volume-aware planning (volume_plan.plan_area_search, studies.volume_aware)
    M("area-search-cgr-cap-ignored", S + "planning/volume_plan.py",
      "if cgr_cap is not None and cgr + d_cgr > cgr_cap * (1 + 1e-12):\n                            continue",
      "if False:\n                            continue", T_VOLUME),
    M("area-search-one-step-only", S + "planning/volume_plan.py",
      "amounts = [k / steps for k in range(1, steps + 1) if k / steps < x[ca] - tol] + [x[ca]]",
      "amounts = sorted({min(x[ca], 1.0 / steps), x[ca]})", T_VOLUME),
    M("volume-aware-keys-reuse-the-fitted-runs", S + "studies/volume_aware.py",
      '"flight_id": d + int(key_offset) * (1 + list(ratios).index(r))',
      '"flight_id": d + int(key_offset) * list(ratios).index(r)', T_VOLUME),
    # --- shelter: the spatial P(S) (beyond the three above)
    M("shelter-area-mean-not-area-weighted", S + "inputs/shelter.py",
      "weighted = spread_totals(qx, qy, np.where(mask, 0.0, values) * a, grid)",
      "weighted = spread_totals(qx, qy, np.where(mask, 0.0, values), grid)", T_SHELTER),
    M("shelter-landcover-other-and-outside-swapped", S + "settings.py",
      "other=float(lc.get(\"other\", 0.0)), outside=float(lc.get(\"outside\", 0.0)))",
      "other=float(lc.get(\"outside\", 0.0)), outside=float(lc.get(\"other\", 0.0)))", T_SHELTER),
    M("shelter-null-landcover-path-not-the-census", S + "settings.py",
      'Shelter("landcover", path=lc.get("path") or landcover_path,', 'Shelter("landcover", path=lc.get("path"),',
      T_SHELTER),
    M("shelter-raster-outside-ignored", S + "settings.py",
      'path=value["raster"], outside=float(value.get("outside", 0.0)))', 'path=value["raster"], outside=0.0)',
      T_SHELTER),
    M("shelter-grid-kind-inverted", S + "inputs/shelter.py",
      '    if shelter.kind == "landcover":\n        return landcover_shelter',
      '    if shelter.kind != "landcover":\n        return landcover_shelter', T_SHELTER),
    M("shelter-spatial-population-not-exposed", S + "inputs/shelter.py",
      "    return exposed_population(population, ps)\n", "    return population\n", T_SHELTER),
    M("shelter-raster-p-one-refused", S + "inputs/shelter.py",
      "bad = ~mask & ((values < 0) | (values > 1))", "bad = ~mask & ((values < 0) | (values >= 1))", T_SHELTER),
    M("shelter-outside-weighted-by-the-covered-share", S + "inputs/shelter.py",
      "covered * mean + (1.0 - covered) * outside)", "covered * mean + covered * outside)", T_SHELTER),
    # --- census_raster: gridded population (WorldPop-like rasters)
    M("craster-per-km2-as-per-ha", S + "inputs/census_raster.py",
      'persons = values * quad_areas(qx, qy) / 1e6 if units == "persons_per_km2" else values',
      'persons = values * quad_areas(qx, qy) / 1e4 if units == "persons_per_km2" else values', T_POPSRC),
    M("craster-units-inverted", S + "inputs/census_raster.py",
      'persons = values * quad_areas(qx, qy) / 1e6 if units == "persons_per_km2" else values',
      'persons = values * quad_areas(qx, qy) / 1e6 if units != "persons_per_km2" else values', T_POPSRC),
    M("craster-nodata-value-kept", S + "inputs/census_raster.py",
      "    values = np.where(mask, 0.0, values)\n    qx, qy",
      "    qx, qy", T_POPSRC),
    M("craster-zero-is-negative", S + "inputs/census_raster.py",
      "negative = (values < 0) & ~mask", "negative = (values <= 0) & ~mask", T_POPSRC),
    M("craster-nan-not-nodata", S + "inputs/census_raster.py",
      "mask = np.ma.getmaskarray(band) | ~np.isfinite(values)", "mask = np.ma.getmaskarray(band)", T_POPSRC),
    M("craster-multiband-accepted", S + "inputs/census_raster.py",
      "if ds.count != 1:", "if ds.count < 1:", T_POPSRC),
    M("craster-expected-is-the-whole-file", S + "inputs/census_raster.py",
      "expected = in_extent_totals(qx, qy, persons, grid)", "expected = total_file", T_POPSRC),
    M("craster-no-overlap-not-refused", S + "inputs/census_raster.py",
      "if total_file > 0 and expected == 0:", "if total_file > 0 and expected < 0:", T_POPSRC),
    # --- dasymetric census
    M("dasy-water-weighs-one", S + "inputs/dasymetric.py",
      "    w[WATER_CLASS] = 0.0\n", "    w[WATER_CLASS] = 1.0\n", T_POPSRC),
    M("dasy-covered-and-uncovered-shares-swapped", S + "inputs/dasymetric.py",
      "n_cov, n_unc = pop * cov_share, pop * (1 - cov_share)", "n_cov, n_unc = pop * (1 - cov_share), pop * cov_share",
      T_POPSRC),
    M("dasy-uncovered-share-over-the-whole-area", S + "inputs/dasymetric.py",
      "k_unc[unc] = n_unc[unc] / (count[unc] - s_cov[unc])", "k_unc[unc] = n_unc[unc] / count[unc]", T_POPSRC),
    M("dasy-mostly-outside-over-the-covered-part", S + "inputs/dasymetric.py",
      "k_all[mostly_out] = pop[mostly_out] / count[mostly_out]",
      "k_all[mostly_out] = pop[mostly_out] / s_cov[mostly_out]", T_POPSRC),
    M("dasy-points-rows-and-columns-swapped", S + "inputs/dasymetric.py",
      "np.add.at(out, (pt_rows, pt_cols), pt_pop)", "np.add.at(out, (pt_cols, pt_rows), pt_pop)", T_POPSRC),
    M("dasy-min-coverage-inverted", S + "inputs/dasymetric.py",
      "(cov_share < min_coverage)", "(cov_share > min_coverage)", T_POPSRC),
    M("dasy-dry-share-keeps-water", S + "inputs/dasymetric.py",
      "dry = np.clip(covered - water, 0.0, 1.0)", "dry = covered", T_POPSRC),
    M("dasy-dry-fallback-over-covered-sum", S + "inputs/dasymetric.py",
      "k_dry[use_dry] = n_cov[use_dry] / s_dry[use_dry]", "k_dry[use_dry] = n_cov[use_dry] / s_cov[use_dry]",
      T_POPSRC),
    M("dasy-density-without-cell-area", S + "inputs/dasymetric.py",
      "covered = np.clip(spread_totals(qx, qy, np.where(mask, 0.0, area), grid) / ca, 0.0, 1.0)",
      "covered = np.clip(spread_totals(qx, qy, np.where(mask, 0.0, area), grid), 0.0, 1.0)", T_POPSRC),
    # --- plan: risk-aware paths (He eq. 7)
    M("plan-length-weight-floor-dropped", S + "planning/plan.py",
      "w_l = max(w_l, LENGTH_WEIGHT_FLOOR * w_r)", "w_l = w_l", T_PLAN),
    M("plan-density-per-hectare", S + "planning/plan.py",
      "return sums / (pgrid.cell_area / 1e6), pgrid", "return sums / (pgrid.cell_area / 1e4), pgrid", T_PLAN),
    M("plan-reference-density-median", S + "planning/plan.py",
      "rho_ref = float(density[inside].mean())", "rho_ref = float(np.median(density[inside]))", T_PLAN),
    M("plan-cost-drops-length-weight", S + "planning/plan.py",
      "return w_r * np.asarray(density, dtype=float) / rho_ref + w_l",
      "return w_r * np.asarray(density, dtype=float) / rho_ref", T_PLAN),
    M("plan-edge-crossing-off-by-one", S + "planning/plan.py",
      "line = np.floor(np.minimum(a0, a1))[seg] + 1 + j", "line = np.floor(np.minimum(a0, a1))[seg] + j", T_PLAN),
    M("plan-piece-cell-at-its-start", S + "planning/plan.py",
      "tm = 0.5 * (ta + tb)", "tm = ta", T_PLAN),
    M("plan-risk-integral-per-m", S + "planning/plan.py",
      "return PathSet(label, hub, dest, path_id, offsets, xy, length, risk / 1000.0)",
      "return PathSet(label, hub, dest, path_id, offsets, xy, length, risk)", T_PLAN),
    M("plan-choose-the-costlier", S + "planning/plan.py",
      "pick = np.argmin(g, axis=0)", "pick = np.argmax(g, axis=0)", T_PLAN),
    M("plan-hub-point-replaces-the-second-vertex", S + "planning/plan.py",
      "xy[pos == 0] = hub_xy", "xy[pos == 1] = hub_xy", T_PLAN),
    M("plan-straight-for-zero-length-weight", S + "planning/plan.py",
      "if parse_ratio(ratio)[0] == 0:", "if parse_ratio(ratio)[1] == 0:", T_PLAN),
    M("plan-simplify-cost-check-absolute", S + "planning/plan.py",
      "ok = change <= max_change * raster_cost[todo]", "ok = change <= raster_cost[todo]", T_PLAN),
    # --- volume_plan (beyond the two above)
    M("volume-potential-ir-min-not-max", S + "planning/volume_plan.py",
      "cands.ir[rows].max(axis=0)", "cands.ir[rows].min(axis=0)", T_VOLUME),
    M("volume-constrained-cells-include-empty", S + "planning/volume_plan.py",
      "(np.asarray(population) > 0).ravel()", "(np.asarray(population) >= 0).ravel()", T_VOLUME),
    M("volume-stage2-exceedance-unbounded", S + "planning/volume_plan.py",
      "[(0.0, float(v) * (1 + 1e-9) + 1e-12) for v in s]", "[(0.0, None) for v in s]", T_VOLUME),
    M("volume-plan-cgr-unweighted", S + "planning/volume_plan.py",
      "return float(np.sum(_weights(cands, flights_per_year) * np.asarray(share, dtype=float) * cands.cgrf))",
      "return float(np.sum(np.asarray(share, dtype=float) * cands.cgrf))", T_VOLUME),
    M("volume-max-volume-is-u", S + "planning/volume_plan.py",
      "v = 1.0 / res.x[n] if res.x[n] > 0 else np.inf", "v = res.x[n] if res.x[n] > 0 else np.inf", T_VOLUME),
    M("volume-fixed-max-volume-looser-criterion", S + "planning/volume_plan.py",
      "return min(ir_limit / top if top > 0 else np.inf,", "return max(ir_limit / top if top > 0 else np.inf,",
      T_VOLUME),
    M("volume-plan-ir-unweighted", S + "planning/volume_plan.py",
      "return np.asarray(cands.ir.T @ (_weights(cands, flights_per_year) * np.asarray(share, dtype=float))).ravel()",
      "return np.asarray(cands.ir.T @ np.asarray(share, dtype=float)).ravel()", T_VOLUME),
    M("volume-area-search-residents-cap-sign", S + "planning/volume_plan.py",
      "if residents_cap is not None and res_over + d_res > residents_cap * (1 + 1e-12):",
      "if residents_cap is not None and res_over - d_res > residents_cap * (1 + 1e-12):", T_VOLUME),
    M("volume-reweighting-inverted", S + "planning/volume_plan.py",
      "a = 1.0 / (s + eps)", "a = s + eps", T_VOLUME),
    # --- sora: the SORA 2.5 iGRC
    M("sora-column-the-better-of-the-two", S + "studies/sora.py",
      "return max(by_dim, by_speed)", "return min(by_dim, by_speed)", T_SORA),
    M("sora-column-dimension-strict", S + "studies/sora.py",
      "if dimension_m <= d), None)", "if dimension_m < d), None)", T_SORA),
    M("sora-band-limit-inclusive", S + "studies/sora.py",
      "        if d < limit:\n", "        if d <= limit:\n", T_SORA),
    M("sora-small-ua-mass-strict", S + "studies/sora.py",
      "return takeoff_mass_kg <= SMALL_UA_MASS_KG and", "return takeoff_mass_kg < SMALL_UA_MASS_KG and", T_SORA),
    M("sora-height-feet-multiplied", S + "studies/sora.py",
      "h_ft = float(max_height_m) / FT_M", "h_ft = float(max_height_m) * FT_M", T_SORA),
    M("sora-one-to-one-full-dimension", S + "studies/sora.py",
      "return float(max_height_m) + 0.5 * float(dimension_m)", "return float(max_height_m) + float(dimension_m)",
      T_SORA),
    M("sora-footprint-density-mean-block", S + "studies/sora.py",
      '"max_per_km2": float(blocks[touched].max() / cell_km2)',
      '"max_per_km2": float(blocks[touched].mean() / cell_km2)', T_SORA),
    M("sora-cell-area-not-squared", S + "studies/sora.py",
      "cell_km2 = (cell_m / 1000.0) ** 2", "cell_km2 = cell_m / 1000.0", T_SORA),
    M("sora-quantile-order-statistic-off-by-one", S + "studies/sora.py",
      "k = min(max(int(math.ceil(share * n)) - 1, 0), n - 1)", "k = min(max(int(math.ceil(share * n)), 0), n - 1)",
      T_SORA),
    M("sora-meets-target-on-the-lower-bound", S + "studies/sora.py",
      "    if hi < target:\n", "    if lo < target:\n", T_SORA),
    M("sora-buffer-distance-from-the-first-track", S + "studies/sora.py",
      "dist.append(track_distances(runs[\"x_m\"], runs[\"y_m\"], [hub_xy, dest[i]]))",
      "dist.append(track_distances(runs[\"x_m\"], runs[\"y_m\"], [hub_xy, dest[0]]))", T_SORA),
    M("sora-footprint-first-row-rounded-up", S + "studies/sora.py",
      "r0 = int(math.floor((grid.ymax - y1) / grid.cell / k))", "r0 = int(math.ceil((grid.ymax - y1) / grid.cell / k))",
      T_SORA),
    # --- sora volumes and their KML
    M("sora-volumes-contingency-without-its-margin", S + "studies/sora.py",
      '"ceiling_m": top + float(contingency_height_m)}', '"ceiling_m": top}', T_KML),
    M("sora-volumes-buffer-from-the-flight-geography", S + "studies/sora.py",
      '"geometry": footprint(geometry, ov, buffer_m)', '"geometry": footprint(geometry, fg, buffer_m)', T_KML),
    M("kml-rings-clockwise", S + "outputs/kml.py", "poly = orient(poly, sign=1.0)", "poly = orient(poly, sign=-1.0)",
      T_KML),
    M("kml-lat-lon", S + "outputs/kml.py",
      'f"{x:.{_DECIMALS}f},{y:.{_DECIMALS}f},{height:.2f}"', 'f"{y:.{_DECIMALS}f},{x:.{_DECIMALS}f},{height:.2f}"',
      T_KML),
    M("kml-checker-accepts-open-rings", S + "outputs/kml.py", "    elif pts[0] != pts[-1]:\n", "    elif False:\n",
      T_KML),
    M("kml-no-inner-rings", S + "outputs/kml.py", "    for ring in poly.interiors:\n", "    for ring in ():\n", T_KML),
    # --- F3548 operational intents
    M("intents-time-margin-added-at-the-start", S + "outputs/intents.py",
      "seconds=ta - time_margin_s", "seconds=ta + time_margin_s", T_INTENTS),
    M("intents-altitude-without-the-ground", S + "outputs/intents.py",
      '"value": round(ground_wgs84_m + hi, 2)', '"value": round(hi, 2)', T_INTENTS),
    M("intents-return-starts-with-the-outbound", S + "outputs/intents.py",
      "start_time = start_time + dt.timedelta(seconds=float(full.t_dest[0]))", "start_time = start_time", T_INTENTS),
    M("intents-outline-of-the-start-point", S + "outputs/intents.py",
      "_outline(pa[:2], pb[:2], half_width_m, tr)", "_outline(pa[:2], pa[:2], half_width_m, tr)", T_INTENTS),
    M("intents-checker-allows-a-repeated-vertex", S + "outputs/intents.py",
      "            if len(set(pts)) != len(pts):\n", "            if False:\n", T_INTENTS),
    # --- routes_in: the operator's routes
    M("routes-in-flight-id-63-bits", S + "inputs/routes_in.py",
      '.digest(), "little") >> 2', '.digest(), "little") >> 1', T_RIN),
    M("routes-in-first-vertex-not-on-the-hub", S + "inputs/routes_in.py",
      "        xy[0] = (hub.x, hub.y)\n", "", T_RIN),
    M("routes-in-farthest-hub", S + "inputs/routes_in.py",
      "near = min(dist, key=dist.get)", "near = max(dist, key=dist.get)", T_RIN),
    M("routes-in-extent-east-edge-uses-ymax", S + "inputs/routes_in.py",
      "(xy[:, 0] > xmax)", "(xy[:, 0] > ymax)", T_RIN),
    M("routes-in-payload-always-the-default", S + "inputs/routes_in.py",
      '"payload_kg": float(default_payload_kg) if out["payload_kg"] is None else out["payload_kg"],',
      '"payload_kg": float(default_payload_kg),', T_RIN),
    M("routes-in-legs-default-outbound", S + "inputs/routes_in.py",
      '"legs": out["legs"] or "round_trip",', '"legs": out["legs"] or "outbound",', T_RIN),
    M("routes-in-cruise-height-check-inverted", S + "inputs/routes_in.py",
      'out["cruise_height_m"] < min_cruise_height_m:', 'out["cruise_height_m"] > min_cruise_height_m:', T_RIN),
    M("routes-in-plan-reads-past-the-first-landing", S + "inputs/routes_in.py",
      "        if item[\"command\"] == MAV_CMD_NAV_LAND:\n            break",
      "        if item[\"command\"] == MAV_CMD_NAV_LAND:\n            pass", T_RIN),
    M("routes-in-plan-cruise-height-lowest-waypoint", S + "inputs/routes_in.py",
      "return pts, (max(alts) if alts else None)", "return pts, (min(alts) if alts else None)", T_RIN),
    M("routes-in-named-hub-snap-x-and-y-mixed", S + "inputs/routes_in.py",
      "d = math.hypot(first[0] - hub.x, first[1] - hub.y)", "d = math.hypot(first[0] - hub.x, first[1] - hub.x)",
      T_RIN),
    # --- routes_io: routes out (GeoJSON, QGC plans)
    M("routes-io-cgrfh-per-minute", S + "outputs/routes_io.py",
      'hours = r["duration_s"].to_numpy(dtype=float) / 3600.0', 'hours = r["duration_s"].to_numpy(dtype=float) / 60.0',
      T_RIO),
    M("routes-io-interval-from-the-variance", S + "outputs/routes_io.py",
      'se = np.sqrt(np.maximum(r["cgrf_var"].to_numpy(dtype=float), 0.0))',
      'se = np.maximum(r["cgrf_var"].to_numpy(dtype=float), 0.0)', T_RIO),
    M("routes-io-interval-z-1645", S + "outputs/routes_io.py",
      '"cgrf_ci95_lo": cgrf - 1.96 * se,', '"cgrf_ci95_lo": cgrf - 1.645 * se,', T_RIO),
    M("routes-io-annual-cgr-unweighted", S + "outputs/routes_io.py",
      "    annual = w * cgrf\n", "    annual = cgrf\n", T_RIO),
    M("routes-io-share-of-the-largest", S + "outputs/routes_io.py",
      "total = float(annual.sum())", "total = float(annual.max())", T_RIO),
    M("routes-io-geojson-lat-lon", S + "outputs/routes_io.py",
      "[[float(a), float(b)] for a, b in zip(lon, lat)]", "[[float(a), float(b)] for a, b in zip(lat, lon)]", T_RIO),
    M("routes-io-takeoff-lon-lat", S + "outputs/routes_io.py",
      "_item(MAV_CMD_NAV_TAKEOFF, float(lat[0]), float(lon[0]), hover,",
      "_item(MAV_CMD_NAV_TAKEOFF, float(lon[0]), float(lat[0]), hover,", T_RIO),
    M("routes-io-legs-flown-ignored", S + "outputs/routes_io.py",
      "for leg in LEGS_FLOWN[legs]}", "for leg in MISSION_LEGS}", T_RIO),
    M("routes-io-return-mission-home-at-the-hub", S + "outputs/routes_io.py",
      '"plannedHomePosition": [float(lat[0]), float(lon[0]), float(home_amsl_m)]',
      '"plannedHomePosition": [float(lat[-1]), float(lon[-1]), float(home_amsl_m)]', T_RIO),
    M("routes-io-return-leg-at-the-outbound-height", S + "outputs/routes_io.py",
      'inbound=leg == "return")', "inbound=False)", T_RIO),
    M("routes-io-ratio-label-in-the-geojson", S + "outputs/routes_io.py",
      '"ratio": ratio_tag(ratio),', '"ratio": str(ratio),', T_RIO),
    M("routes-io-densify-too-few-points", S + "outputs/routes_io.py",
      "n = max(1, int(np.ceil(np.hypot(*(xy[k] - xy[k - 1])) / max_spacing_m)))",
      "n = max(1, int(np.floor(np.hypot(*(xy[k] - xy[k - 1])) / max_spacing_m)))", T_RIO),
    M("routes-io-px4-takeoff-after-a-position-allowed", S + "outputs/routes_io.py",
      "            if seen_position:\n", "            if False:\n", T_RIO),
    M("routes-io-px4-waypoint-gap-unchecked", S + "outputs/routes_io.py",
      'if d > p["MIS_DIST_WPS"]:', 'if d > 10 * p["MIS_DIST_WPS"]:', T_RIO),
    M("routes-io-ardupilot-items-after-the-last-landing", S + "outputs/routes_io.py",
      "if lands and any(k > lands[0] for k, _ in nav):", "if lands and any(k > lands[-1] for k, _ in nav):", T_RIO),
    M("routes-io-autopilot-rules-not-applied-at-write", S + "outputs/routes_io.py",
      "                if errors:\n", "                if False:\n", T_RIO),
    M("routes-io-land-at-cruise-height", S + "outputs/routes_io.py",
      "_item(MAV_CMD_NAV_LAND, float(lat[-1]), float(lon[-1]), 0.0, len(items) + 1)",
      "_item(MAV_CMD_NAV_LAND, float(lat[-1]), float(lon[-1]), float(wp[\"z_m\"][-1]), len(items) + 1)", T_RIO),
    # --- descent_modes: the parachute and glide kernels and the JARUS crash area
    M("modes-kernel-sink-rate-no-two", S + "physics/descent_modes.py",
      "return np.sqrt(2.0 * np.asarray(mass_kg, dtype=np.float64) * gravity_ms2",
      "return np.sqrt(np.asarray(mass_kg, dtype=np.float64) * gravity_ms2", T_CHUTE),
    M("modes-kernel-inflation-mid-step-k-at-start", S + "physics/descent_modes.py",
      "k2 = kdrag_ua + dk * ((t + 0.5 * h) - t_deploy_s) / t_inflate_s",
      "k2 = kdrag_ua + dk * (t - t_deploy_s) / t_inflate_s", T_CHUTE),
    M("modes-kernel-min-height-inverted", S + "physics/descent_modes.py",
      "if phase == 0 and z < min_height_m:", "if phase == 0 and z > min_height_m:", T_CHUTE),
    M("modes-kernel-opened-while-inflating", S + "physics/descent_modes.py",
      "return xi, yi, ti, wx, wy, wz, phase == 2", "return xi, yi, ti, wx, wy, wz, phase >= 1", T_CHUTE),
    M("modes-kernel-glide-angle-inverted", S + "physics/descent_modes.py",
      "gam = math.atan2(1.0, glide_ratio)", "gam = math.atan2(glide_ratio, 1.0)", T_CHUTE),
    M("modes-kernel-glide-heading-wind-sign", S + "physics/descent_modes.py",
      "    hx = vx - wu_ref * s0\n", "    hx = vx + wu_ref * s0\n", T_CHUTE),
    M("modes-kernel-shear-integral-exponent", S + "physics/descent_modes.py",
      "    a1 = alpha + 1.0\n", "    a1 = alpha\n", T_CHUTE),
    M("modes-kernel-glide-impact-wind-at-failure-height", S + "physics/descent_modes.py",
      "sg = _shear_exact(0.0, alpha, z_ref)", "sg = s0", T_CHUTE),
    M("crash-area-fn-restitution-formula", S + "physics/descent_modes.py",
      "restitution = 0.8 - 0.2 * (angle - 10.0) / 80.0", "restitution = 0.8 - 0.2 * angle / 80.0", T_CHUTE),
    M("crash-area-fn-glide-tan-inverted", S + "physics/descent_modes.py",
      "glide = 2.0 * half * person_height_m / math.tan(rad) + end",
      "glide = 2.0 * half * person_height_m * math.tan(rad) + end", T_CHUTE),
    M("crash-area-fn-slide-half-width", S + "physics/descent_modes.py",
      "slide = (v_h * t_safe - 0.5 * decel * t_safe * t_safe) * 2.0 * half + end",
      "slide = (v_h * t_safe - 0.5 * decel * t_safe * t_safe) * half + end", T_CHUTE),
    M("crash-area-fn-safe-speed-no-two", S + "physics/descent_modes.py",
      "v_safe = math.sqrt(2.0 * lethal_energy_j / mass_kg)", "v_safe = math.sqrt(lethal_energy_j / mass_kg)", T_CHUTE),
    M("crash-area-fn-small-ua-angle-set-not-floored", S + "physics/descent_modes.py",
      "        angle = max(angle, SMALL_UA_ANGLE_DEG)\n", "        angle = SMALL_UA_ANGLE_DEG\n", T_CHUTE),
    # --- simulate: the kernel's descent-mode draws and crash areas
    M("modes-draw-ballistic-share-ignores-glide", S + "risk/simulate.py",
      "p_ball = 1.0 - p_chute - p_glide", "p_ball = 1.0 - p_chute", T_MODES),
    M("modes-draw-parachute-band-by-glide-share", S + "risk/simulate.py",
      "if u < p_ball + p_chute:", "if u < p_ball + p_glide:", T_MODES),
    M("modes-draw-deployment-failure-inverted", S + "risk/simulate.py",
      "if rng.uniform(key, DRAW_DEPLOY) < mt[_MODE_FAIL]:", "if rng.uniform(key, DRAW_DEPLOY) > mt[_MODE_FAIL]:",
      T_MODES),
    M("modes-draw-delay-range-from-zero", S + "risk/simulate.py",
      "runs[_RUN_M2, c] = lo + (hi - lo) * rng.uniform(key, DRAW_DELAY)",
      "runs[_RUN_M2, c] = lo + hi * rng.uniform(key, DRAW_DELAY)", T_MODES),
    M("modes-draw-delay-shares-the-deployment-draw", S + "risk/simulate.py",
      "runs[_RUN_M2, c] = lo + (hi - lo) * rng.uniform(key, DRAW_DELAY)",
      "runs[_RUN_M2, c] = lo + (hi - lo) * rng.uniform(key, DRAW_DEPLOY)", T_MODES),
    M("modes-draw-inflation-from-min-height", S + "risk/simulate.py",
      "runs[_RUN_M3, c] = mt[_MODE_INFLATE]", "runs[_RUN_M3, c] = mt[_MODE_MIN_H]", T_MODES),
    M("modes-draw-min-height-dropped", S + "risk/simulate.py",
      "runs[_RUN_M4, c] = mt[_MODE_MIN_H]", "runs[_RUN_M4, c] = 0.0", T_MODES),
    M("modes-draw-glide-speed-and-ratio-swapped", S + "risk/simulate.py",
      "    runs[_RUN_M1, c] = mt[_MODE_GLIDE_SPEED]\n    runs[_RUN_M2, c] = mt[_MODE_GLIDE_RATIO]",
      "    runs[_RUN_M1, c] = mt[_MODE_GLIDE_RATIO]\n    runs[_RUN_M2, c] = mt[_MODE_GLIDE_SPEED]", T_MODES),
    M("modes-row-span-from-the-planform-area", S + "risk/simulate.py",
      "g.airspeed_ms, g.glide_ratio, ua.characteristic_dimension_m, g.friction_coefficient)",
      "g.airspeed_ms, g.glide_ratio, ua.planform_area_m2, g.friction_coefficient)", T_MODES),
    M("crash-area-impact-angle-from-the-vertical", S + "risk/simulate.py",
      "angle = math.degrees(math.atan2(-vz, math.hypot(vx, vy)))",
      "angle = math.degrees(math.atan2(math.hypot(vx, vy), -vz))", T_MODES),
    M("crash-area-impact-speed-horizontal", S + "risk/simulate.py",
      "speed = math.sqrt(vx * vx + vy * vy + vz * vz)", "speed = math.sqrt(vx * vx + vy * vy)", T_MODES),
    M("crash-area-span-and-friction-swapped", S + "risk/simulate.py",
      "_glide_area(runs[_RUN_M3, k], runs[_RUN_MASS, k], vx, vy, vz, runs[_RUN_M4, k],",
      "_glide_area(runs[_RUN_M4, k], runs[_RUN_MASS, k], vx, vy, vz, runs[_RUN_M3, k],", T_MODES),
    M("crash-area-person-height-1.7", S + "risk/simulate.py",
      "PERSON_RADIUS_M, PERSON_HEIGHT_M = 0.3, 1.8", "PERSON_RADIUS_M, PERSON_HEIGHT_M = 0.3, 1.7", T_MODES),
    M("crash-area-no-obstacle-reduction", S + "risk/simulate.py",
      "LETHAL_ENERGY_J, True, gravity_ms2)[0]", "LETHAL_ENERGY_J, False, gravity_ms2)[0]", T_MODES),
    M("crash-area-glide-part-only", S + "risk/simulate.py",
      "LETHAL_ENERGY_J, True, gravity_ms2)[0]", "LETHAL_ENERGY_J, True, gravity_ms2)[1]", T_MODES),
    M("crash-area-stored-factor-not-relative", S + "risk/simulate.py",
      "area_factor[glide] = runs[_RUN_AREA, glide] / float(planform_area)",
      "area_factor[glide] = runs[_RUN_AREA, glide]", T_MODES),
    # --- risk by time of day (time_of_day, the kernel's period populations, the scheduled draw)
    M("tod-kernel-ignores-the-period-layer", S + "risk/simulate.py",
      "pop_i = population if layer[i] < 0 else pop_layers[:, layer[i]]", "pop_i = population", T_TOD),
    M("tod-smoothed-meets-the-table-population", S + "risk/estimator.py",
      "dens += wy[a] * wx[b] * population[c]", "dens += wy[a] * wx[b] * sums[c, _CELL_POP]", T_TOD),
    M("tod-demand-draw-ignores-the-profile", S + "planning/demand.py",
      'wind_hour = draw_wind_hours(draw("wind_hour"), hours, hour_weights)',
      'wind_hour = draw_wind_hours(draw("wind_hour"), hours)', T_TOD),
    M("tod-clock-hour-at-the-stamp", S + "studies/time_of_day.py",
      "(t - pd.Timedelta(minutes=30))", "(t - pd.Timedelta(minutes=0))", T_TOD),
    M("tod-hour-weights-ignore-the-record-counts", S + "studies/time_of_day.py",
      "return p[h] / count[h]", "return p[h] / count.mean()", T_TOD),
    M("tod-period-mean-ignores-the-profile", S + "studies/time_of_day.py",
      "out[j, hs] = w / w.sum() if w.sum() > 0 else 1.0 / len(hs)", "out[j, hs] = 1.0 / len(hs)", T_TOD),
    M("tod-activity-on-residential-land-too", S + "studies/time_of_day.py",
      "return built_up * np.clip(1.0 - residential_share, 0.0, 1.0)", "return built_up", T_TOD),
    M("tod-confidential-code-counts", S + "studies/time_of_day.py",
      "values = np.where(np.isfinite(values) & (values > 0), values, 0.0)",
      "values = np.where(np.isfinite(values), values, 0.0)", T_TOD),
    M("tod-period-interval-given-the-flights", S + "studies/time_of_day.py",
      "se = math.sqrt(n * y.var(ddof=1)) if n > 1 else math.nan",
      "se = math.sqrt(y.var(ddof=1)) if n > 1 else math.nan", T_TOD),
    # --- the map's basemap and free text in rule params
    M("map-basemap-attribution-as-markup", S + "outputs/webmap.py",
      "attribution=html.escape(attribution)", "attribution=attribution", T_MAP),
    M("map-basemap-any-url-scheme", S + "outputs/webmap.py",
      "if re.fullmatch(BASEMAP_URL_PATTERN, url) and not missing:", "if not missing:", T_MAP),
    M("param-text-braces-left-as-wildcards", S + "names.py",
      "_PARAM_UNSAFE = set('<>&\"\\\\%{}')", "_PARAM_UNSAFE = set('<>&\"\\\\%')", T_NAMES),
)


def check(mutants=MUTANTS, repo: Path = REPO) -> list[str]:
    """Problems with the list: a duplicate name, a no-op, a file or snippet that does not exist,
    a snippet that occurs more than once."""
    problems = []
    seen = set()
    for m in mutants:
        if m.name in seen:
            problems.append(f"{m.name}: duplicate name")
        seen.add(m.name)
        if m.original == m.replacement:
            problems.append(f"{m.name}: the replacement equals the original")
        path = repo / m.file
        if not path.is_file():
            problems.append(f"{m.name}: {m.file} does not exist")
            continue
        n = path.read_text().count(m.original)
        if n != 1:
            problems.append(f"{m.name}: the snippet occurs {n} times in {m.file} (must be exactly once): "
                            f"{m.original!r}")
        for t in m.tests:
            if not (repo / t).is_file():
                problems.append(f"{m.name}: test file {t} does not exist")
    return problems


_CANARY = f'''"""Canary of tools/mutants.py: stop unless the mutated module is imported from this copy."""
import importlib
import os
from pathlib import Path

import pytest


def pytest_configure(config):
    name, want, mark = (os.environ[k] for k in ("MUTANT_MODULE", "MUTANT_FILE", "MUTANT_MARK"))
    got = Path(importlib.import_module(name).__file__).resolve()
    if got != Path(want).resolve() or mark not in got.read_text():
        pytest.exit(f"canary: {{name}} was imported from {{got}}, not the mutated copy {{want}}",
                    returncode={_CANARY_EXIT})
'''


def _snapshot(root: Path) -> Path:
    """One copy of the repository taken at the start, so that every run sees the same tests and
    code whatever happens to the worktree meanwhile."""
    base = root / "_snapshot"
    shutil.copytree(REPO, base, ignore=_IGNORE, symlinks=True)
    (base / "_mutant_canary.py").write_text(_CANARY)
    return base


def _scratch_copy(base: Path, label: str) -> Path:
    dest = base.parent / label
    shutil.copytree(base, dest, symlinks=True)
    return dest


def _run_pytest(copy: Path, tests, module: str, file: Path, mark: str, timeout: float, pythonpath: bool = True):
    """(returncode or None on timeout, output, seconds) of the test selection in ``copy``;
    ``pythonpath=False`` leaves the copy's ``src`` off the path (for ``--self-test``)."""
    cache = copy / ".numba_cache"
    cache.mkdir()
    path = [str(copy / "src"), str(copy)] if pythonpath else [str(copy)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path),
           "NUMBA_CACHE_DIR": str(cache), "NUMBA_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1",
           "MUTANT_MODULE": module, "MUTANT_FILE": str(file), "MUTANT_MARK": mark}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "_mutant_canary",
           "-m", "not slow", "-rfE", *tests]
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"").decode(errors="replace") if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        return None, out, time.perf_counter() - start
    return proc.returncode, proc.stdout + proc.stderr, time.perf_counter() - start


def _first_failure(output: str) -> str:
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", output, re.MULTILINE)
    return m.group(1) if m else "?"


def run_one(m: Mutant, base: Path, timeout: float, show: bool = False) -> tuple[str, str, float]:
    """(result, killing test, seconds) of one mutation in a copy of the snapshot ``base``; raises
    RuntimeError for a harness error."""
    copy = _scratch_copy(base, m.name)
    try:
        path = copy / m.file
        text = path.read_text()
        if text.count(m.original) != 1:
            raise RuntimeError(f"{m.name}: the snippet does not occur exactly once in the copy of {m.file}")
        path.write_text(text.replace(m.original, m.replacement))
        rc, out, secs = _run_pytest(copy, m.tests, m.import_name, path, m.replacement, timeout)
    finally:
        shutil.rmtree(copy, ignore_errors=True)
    if show:
        print("\n".join(out.splitlines()[-40:]), flush=True)
    if rc is None:
        return "killed", f"(timeout after {timeout:g} s)", secs
    if rc == _CANARY_EXIT:
        raise RuntimeError(f"{m.name}: the canary fired, the tests did not import the mutated copy:\n{out[-2000:]}")
    if rc == 0:
        return "survived", "", secs
    if rc in (1, 2):  # tests failed, or collection / import failed
        return "killed", _first_failure(out), secs
    raise RuntimeError(f"{m.name}: pytest exited with status {rc}:\n{out[-3000:]}")


def self_test(base: Path, timeout: float) -> None:
    """The canary must fire when the copy's ``src`` is not on the path (the ``.pth`` file then
    imports this worktree's unmutated code); raises RuntimeError if it does not."""
    m = MUTANTS[0]
    copy = _scratch_copy(base, "_self_test")
    try:
        path = copy / m.file
        path.write_text(path.read_text().replace(m.original, m.replacement))
        rc, out, _ = _run_pytest(copy, m.tests, m.import_name, path, m.replacement, timeout, pythonpath=False)
    finally:
        shutil.rmtree(copy, ignore_errors=True)
    if rc != _CANARY_EXIT:
        raise RuntimeError(f"self-test: without PYTHONPATH the canary did not fire (status {rc}):\n{out[-2000:]}")


def baseline(tests, base: Path, timeout: float) -> float:
    """Run the selection on an unmutated copy of the snapshot; raises RuntimeError unless it passes."""
    copy = _scratch_copy(base, "_baseline")
    try:
        rc, out, secs = _run_pytest(copy, sorted(tests), "uastpr.risk.simulate", copy / S / "risk" / "simulate.py",
                                    "def simulate_chunk", timeout)
    finally:
        shutil.rmtree(copy, ignore_errors=True)
    if rc != 0:
        raise RuntimeError(f"baseline (no mutation) did not pass (status {rc}); fix the tests first:\n{out[-3000:]}")
    return secs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--check", action="store_true", help="only check that every snippet matches exactly once")
    ap.add_argument("--only", action="append", metavar="NAME", help="run only this mutation (repeatable)")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per pytest run (default 300)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated baseline run")
    ap.add_argument("--show", action="store_true", help="print the end of each pytest run's output")
    ap.add_argument("--self-test", action="store_true",
                    help="only check that the canary fires when the scratch copy is not what gets imported")
    args = ap.parse_args(argv)

    problems = check()
    if problems:
        print("mutation list out of date:\n  " + "\n  ".join(problems), file=sys.stderr)
        return 2
    selected = list(MUTANTS)
    if args.only:
        names = {m.name for m in MUTANTS}
        unknown = [n for n in args.only if n not in names]
        if unknown:
            print(f"unknown mutation(s) {unknown}; see --list", file=sys.stderr)
            return 2
        selected = [m for m in MUTANTS if m.name in args.only]
    if args.list:
        for m in selected:
            print(f"{m.name:48s} {m.file:30s} {' '.join(m.tests)}")
        return 0
    if args.check:
        print(f"{len(MUTANTS)} mutations, every snippet matches exactly once")
        return 0

    start = time.perf_counter()
    root = Path(tempfile.mkdtemp(prefix="uastpr-mutants-"))
    rows = []
    try:
        base = _snapshot(root)
        if args.self_test:
            self_test(base, args.timeout)
            print("self-test: the canary fires when the scratch copy is not imported")
            return 0
        if not args.no_baseline:
            tests = {t for m in selected for t in m.tests}
            secs = baseline(tests, base, args.timeout)
            print(f"baseline: {len(tests)} test files pass unmutated ({secs:.0f} s)", flush=True)
        for m in selected:
            result, by, secs = run_one(m, base, args.timeout, args.show)
            rows.append((m, result, by, secs))
            print(f"  {m.name}: {result} {by} ({secs:.0f} s)", flush=True)
    except RuntimeError as exc:
        print(f"harness error: {exc}", file=sys.stderr)
        return 2
    finally:
        shutil.rmtree(root, ignore_errors=True)

    w = max(len(m.name) for m, *_ in rows)
    print(f"\n{'mutation':{w}s}  {'module':18s}  {'result':8s}  {'seconds':>7s}  killed by")
    for m, result, by, secs in rows:
        print(f"{m.name:{w}s}  {m.module:18s}  {result:8s}  {secs:7.1f}  {by}")
    killed = sum(r == "killed" for _, r, _, _ in rows)
    print(f"\n{killed} of {len(rows)} killed ({100 * killed / len(rows):.1f} %), "
          f"{time.perf_counter() - start:.0f} s in all")
    survivors = [m.name for m, r, _, _ in rows if r != "killed"]
    if survivors:
        print("survivors: " + ", ".join(survivors))
    return 0 if not survivors else 1


if __name__ == "__main__":
    sys.exit(main())
