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

Shipped configurations (inputs in `resources/delft/`, see its `PROVENANCE.md`):
`config/config.yaml`, the default: real Delft, the CBS 2023 buurten with their 2017
estimates placed on the ESA WorldCover built-up cells, the CBS 2017 wijken around them, the
KNMI 344 record; and overlays of it: `config/real-delft.yaml` (wave 1's CBS 2017 wijken),
`config/real-delft-worldpop.yaml` (the WorldPop raster), `config/real-delft-utm.yaml` (the
default in UTM 31N, EPSG:32631, its hub in longitude/latitude and its extent derived),
`config/synthetic.yaml` (the synthetic Delft-like city) and `config/quick.yaml` (a small
synthetic smoke run).
Run another with `snakemake --cores 2 --configfile path/to/file.yaml`; it is merged over
the default file (mappings key by key, lists replaced), so it only needs the keys it
changes. One exception: a file (or `--config`) that names another `census.source` or
`wind.source` than the layers below it drops their input-record keys of that section
(census `path`, `column`, `layer`, `supplement_path`, `supplement_column`, `raster_units`,
`landcover_path`; wind `path`, `measurement_height_m`, `csv_columns`: they take the
defaults below), so switching the census to a raster does not inherit the default's
buurten, wijken or land cover; the section's other keys merge as usual.

| key | type | default | description |
|---|---|---|---|
"""


def _type(sub):
    if "oneOf" in sub:  # model.shelter: a number or one of several objects
        return " or ".join(dict.fromkeys(_type(b) for b in sub["oneOf"]))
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
        for branch in sub.get("oneOf", []):
            yield from rows(branch, name + ".")
        items = sub.get("items")
        if isinstance(items, dict) and items.get("type") == "object":
            yield from rows(items, name + "[].")


def render() -> str:
    return INTRO + "\n".join(rows(load_schema())) + "\n"


if __name__ == "__main__":
    (REPO / "config" / "README.md").write_text(render())
