"""The configuration schema, ``workflow/schemas/config.schema.yaml``: where it is and how it is read.

Its own module so that a module which needs the schema's keys (:mod:`uastpr.reuse` reads He
Experiment III's parameters from it) need not import :mod:`uastpr.config`, which imports the
experiment machinery in turn; nothing here imports the rest of the package.
"""

from __future__ import annotations

from pathlib import Path

import yaml

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "config.schema.yaml"


def load_schema(path: Path | str = SCHEMA_PATH) -> dict:
    """The schema as a dict (YAML)."""
    with open(path) as fh:
        return yaml.safe_load(fh)
