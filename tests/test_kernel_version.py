"""``simulate.KERNEL_VERSION`` names the crash kernel's numbers.

Every chunk store records the kernel version that made it, and a reader refuses a store of
another version (docs/architecture.md, store provenance).  That guard is only as good as the
version: a change of the kernel that changes its numbers must raise it.  This test fixes a
digest of the kernel's runs on fixed inputs (ballistic, parachute and glide runs, with wind)
for the current version: when the numbers change, it fails and says to raise the version and
record the new digest.  Values are rounded to 9 significant digits, so that a last-bit
difference between CPUs does not count as a change of the model.
"""

from __future__ import annotations

import hashlib

import numpy as np

from uastpr.config import validate_config
from uastpr.physics.grid import Grid
from uastpr.physics.profile import build_straight_profiles
from uastpr.risk.simulate import KERNEL_VERSION, crash_runs, mode_row
from uastpr.settings import heights, model_params, ua_type

#: The digest of the runs below for each kernel version (add a line when the version is raised).
DIGESTS = {
    "2026.12-1": "d3e9ddff0f8caff1785223aa05de36d4ca243ffff941e5b5ba9254b75804a1ca",
    # the same runs; the track estimator of path simulations integrates the navigation error out of
    # the runs it scores as points, so a He store's estimates changed
    "2026.12-2": "d3e9ddff0f8caff1785223aa05de36d4ca243ffff941e5b5ba9254b75804a1ca",
}

CFG = validate_config({})
GRID = Grid(0.0, 0.0, 4000.0, 4000.0, 5.0)
HUB = (2000.0, 2000.0)
COLUMNS = ("x0_m", "y0_m", "z0_m", "vx0_ms", "vy0_ms", "vz0_ms", "kdrag_per_m", "mass_kg", "x_m", "y_m", "t_s",
           "vx_ms", "vy_ms", "vz_ms", "energy_j", "p_fatality", "cell", "mode", "area_factor")


def _runs(ua: dict) -> np.ndarray:
    prof = build_straight_profiles(HUB, np.array([HUB[0] + 1500.0]), np.array([HUB[1] + 400.0]), np.array([0.5]),
                                   [ua], heights(CFG["profile"]))
    runs = crash_runs(prof, 0, 17, ua.frontal_area_m2, ua.planform_area_m2, np.full(GRID.shape, 0.3), GRID,
                      model_params(CFG), 20210526, wind_uv=(5.0, -2.0), n_runs=300, modes=mode_row(ua))
    return runs[list(COLUMNS)].to_numpy(dtype=np.float64)


def kernel_digest() -> str:
    small, large = CFG["ua_types"]
    chute = {"canopy_cd_area_m2": 2.4, "deploy_delay_s": [0.5, 2.0], "inflation_s": 1.0, "failure_probability": 0.05,
             "min_height_m": 20.0}
    glide = {"airspeed_ms": 16.0, "glide_ratio": 8.0, "friction_coefficient": 0.6}
    cases = [small, {**large, "descent_modes": {"ballistic": 0.2, "parachute": 0.5, "gliding": 0.3}, "parachute": chute,
                     "glide": glide}]
    cases = [ua_type(u) for u in cases]
    h = hashlib.sha256()
    for ua in cases:
        for value in _runs(ua).ravel():
            h.update(f"{value:.8e};".encode())
    return h.hexdigest()


def test_the_kernel_version_names_the_kernels_numbers():
    digest = kernel_digest()
    assert KERNEL_VERSION in DIGESTS, f"record the digest of KERNEL_VERSION {KERNEL_VERSION!r}: {digest}"
    assert digest == DIGESTS[KERNEL_VERSION], (
        f"the crash kernel's numbers changed (digest {digest}): if that is intended, raise "
        f"uastpr.risk.simulate.KERNEL_VERSION (so that stores of the old kernel are refused) and record the new digest "
        "in DIGESTS; if not, it is a bug")
