#!/usr/bin/env python
"""Write config/README.md from the schema: `python tools/config_docs.py` (tests check it is current)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from uastpr.config import load_schema  # noqa: E402 (the package is put on the path just above)

INTRO = """\
# Configuration keys

Generated from `workflow/schemas/config.schema.yaml` by `python tools/config_docs.py`;
a test fails when the two disagree.  Every key is optional: a missing key takes the
default shown.  The workflow validates the merged configuration before any job starts;
an unknown key, a wrong type or a value out of range stops it with a message naming the
key.  Coordinates are metres of `scenario.crs` (default EPSG:28992, RD New).  Units are in the key names
(`_m` metres, `_ms` m/s, `_kg`, `_j` joules, `_per_h` per flight hour, `_per_km2`
persons per km²) or stated in the description.

Shipped configurations: `config/config.yaml` (the default: real Delft, CBS buurten on
ESA WorldCover built-up and KNMI 344, from `resources/delft/`), and overlays merged over it:
`config/synthetic.yaml` (the synthetic Delft-like city), `config/real-delft.yaml` (CBS 2017
wijken), `config/real-delft-worldpop.yaml` (the WorldPop raster), `config/real-delft-utm.yaml`
(the default in UTM 31N, EPSG:32631, its hub in longitude/latitude and its extent derived)
and `config/quick.yaml` (a synthetic smoke run).
Run another with `snakemake --cores 2 --configfile path/to/file.yaml`; it is merged over
the default file, so it only needs the keys it changes.

| key | type | default | description |
|---|---|---|---|
"""


def _type(sub):
    t = sub.get("type", "")
    t = " or ".join(t) if isinstance(t, list) else t
    if "enum" in sub:
        t += " (" + ", ".join(f"`{e}`" for e in sub["enum"]) + ")"
    bounds = []
    for k, sym in (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤"), ("exclusiveMaximum", "<")):
        if k in sub:
            bounds.append(f"{sym} {sub[k]}")
    if bounds:
        t += ", " + ", ".join(bounds)
    return t


def rows(schema, prefix=""):
    for key, sub in schema.get("properties", {}).items():
        name = f"{prefix}{key}"
        default = sub.get("default")
        shown = "" if sub.get("type") == "object" else f"`{json.dumps(default)}`"
        if sub.get("type") == "array" and isinstance(sub.get("items"), dict) and sub["items"].get("type") == "object":
            shown = (f"`{json.dumps(default)}`" if len(json.dumps(default)) <= 40
                     else "Blom Table 1 (see `workflow/schemas/config.schema.yaml`)")
        desc = " ".join(str(sub.get("description", "")).split()).replace("|", "\\|")
        yield f"| `{name}` | {_type(sub)} | {shown} | {desc} |"
        yield from rows(sub, name + ".")
        items = sub.get("items")
        if isinstance(items, dict) and items.get("type") == "object":
            yield from rows(items, name + "[].")


def render() -> str:
    return INTRO + "\n".join(rows(load_schema())) + "\n"


if __name__ == "__main__":
    (REPO / "config" / "README.md").write_text(render())
