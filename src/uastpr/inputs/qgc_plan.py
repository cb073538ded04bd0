"""The QGroundControl plan format: its JSON Schema, the MAVLink codes the missions use, and the
check of a plan against the schema (:func:`validate_plan`).

Both directions use it: the operator's routes read from ``.plan`` files
(:mod:`uastpr.inputs.routes_in`) and the missions written for every evaluated route
(:mod:`uastpr.outputs.routes_io`, which adds the command-sequence and autopilot checks).
``workflow/schemas/qgc_plan.schema.json`` is the documented format, checked against
QGroundControl's loader.
"""

from __future__ import annotations

import json
from functools import lru_cache

import jsonschema

from ..schema import SCHEMA_PATH

#: The JSON Schema of the QGroundControl plan format.
PLAN_SCHEMA_PATH = SCHEMA_PATH.parent / "qgc_plan.schema.json"

#: MAVLink commands and frame used in the missions.
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
#: QGroundControlQmlGlobal::AltitudeFrame value of heights relative to home.
QGC_ALTITUDE_RELATIVE = 1
#: MAV_AUTOPILOT_PX4 and MAV_TYPE_QUADROTOR: what the missions are written for by default.
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2


@lru_cache(maxsize=1)
def plan_schema() -> dict:
    """The JSON Schema of the QGroundControl plan format (``workflow/schemas/qgc_plan.schema.json``)."""
    return json.loads(PLAN_SCHEMA_PATH.read_text())


@lru_cache(maxsize=1)
def _plan_validator() -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(plan_schema())


def validate_plan(plan: dict, name: str = "plan") -> None:
    """Raise ``ValueError`` naming ``name`` and the first offending key when ``plan`` is not a valid QGC plan."""
    errors = sorted(_plan_validator().iter_errors(plan), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        where = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        raise ValueError(f"{name}: not a QGroundControl plan: at {where}: {e.message}")
