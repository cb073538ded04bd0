"""A UA type and the heights of a delivery flight, as the physics reads them: frozen typed
objects, built once from a validated config by :mod:`uastpr.settings` (which fills in the
schema's defaults), then handed to the profiles, the descents, the exports and the studies.

Nothing here reads a config: a field is the number itself, under the config key's name and
unit (``config/README.md`` describes each).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Parachute:
    """A UA type's parachute (``ua_types[].parachute``): the canopy's C_D·A (m²), the deployment
    delay drawn uniformly in ``deploy_delay_s`` (s; equal bounds: a fixed delay), the inflation
    time (s), the probability that the deployment fails, and the lowest height (m) at which a
    deployment still slows the UA."""

    canopy_cd_area_m2: float
    deploy_delay_s: tuple[float, float]
    inflation_s: float
    failure_probability: float
    min_height_m: float


@dataclass(frozen=True)
class Glide:
    """A UA type's unpowered glide (``ua_types[].glide``): airspeed (m/s), glide ratio and the
    ground's friction coefficient for the slide after touch-down."""

    airspeed_ms: float
    glide_ratio: float
    friction_coefficient: float


@dataclass(frozen=True)
class UAType:
    """One entry of ``ua_types``: its name, masses, speeds and areas, the probabilities of its
    descent modes after a failure (ballistic: the rest), and its parachute and glide when it
    has them.  ``characteristic_dimension_m`` and ``max_speed_ms`` (SORA's UA column, the glide's
    span) are None when the config leaves them out."""

    name: str
    mass_kg: float
    payload_max_kg: float
    range_km: float
    cruise_speed_ms: float
    ascent_speed_ms: float
    descent_speed_ms: float
    frontal_area_m2: float
    planform_area_m2: float
    characteristic_dimension_m: float | None = None
    max_speed_ms: float | None = None
    p_parachute: float = 0.0
    p_gliding: float = 0.0
    parachute: Parachute | None = None
    glide: Glide | None = None


@dataclass(frozen=True)
class FlightHeights:
    """The nominal profile's heights above ground (``profile``, m): the hover height the UA
    climbs and descends to vertically, the outbound cruise height, and how much higher the
    inbound leg cruises."""

    hover_height_m: float
    cruise_height_m: float
    inbound_extra_height_m: float

    @property
    def max_height_m(self) -> float:
        """The highest point of the profile: the inbound cruise height."""
        return self.cruise_height_m + self.inbound_extra_height_m

    def with_cruise(self, cruise_height_m: float | None) -> FlightHeights:
        """These heights with another outbound cruise height (None or not finite: unchanged);
        the inbound leg keeps ``inbound_extra_height_m`` above it."""
        if cruise_height_m is None or not math.isfinite(cruise_height_m):
            return self
        return replace(self, cruise_height_m=float(cruise_height_m))
