"""The configuration schema, ``workflow/schemas/config.schema.yaml``: where it is and how it is read.

Its own module so that a module which needs the schema's keys (:mod:`uastpr.settings` reads He
Experiment III's parameters and the UA types' block defaults from it) need not import
:mod:`uastpr.config`, which imports the experiment machinery in turn; nothing here imports the
rest of the package.
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import yaml

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "config.schema.yaml"


def load_schema(path: Path | str = SCHEMA_PATH) -> dict:
    """The schema as a dict (YAML): a copy of its one parse in this process (by file, size and
    time of change), so that the caller may change it."""
    p = Path(path).resolve()
    st = p.stat()
    return copy.deepcopy(_parse(p, st.st_size, st.st_mtime_ns))


@functools.lru_cache(maxsize=4)
def _parse(path: Path, size: int, mtime_ns: int) -> dict:
    """The schema file parsed, with libyaml's loader where PyYAML has it (the same dict as
    ``yaml.safe_load``; 20 ms instead of 160 ms, paid by every job and every config check)."""
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    with open(path) as fh:
        return yaml.load(fh, Loader=loader)


def merge_config(base: dict, over: dict) -> dict:
    """``over`` merged into a copy of ``base`` as Snakemake merges configs (mappings key by key)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge_config(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out
