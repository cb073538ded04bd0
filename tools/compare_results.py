#!/usr/bin/env python
"""Compare two results folders output by output, for a change that must not move any result:

    .venv/bin/python tools/compare_results.py BEFORE/results AFTER/results

Every file of either folder is compared with its twin by what it holds, not by bytes where a
format writes a time or a random id of its own:

* Zarr stores (``*.zarr``): every array, its dtype, shape and bytes, and every attribute;
* GeoTIFFs: every band's bytes, the CRS, the transform and the tags;
* GeoPackages: every layer's columns and values (the geometry as WKB);
* Parquet and CSV files: every column and value (pandas, exact);
* JSON: the parsed document, exact;
* HTML: the text with Bokeh's random element ids and the run's timestamps taken out;
* everything else (PNG, KML, .plan, GeoJSON, text): the bytes.

In attributes and JSON documents, a job's own wall time (a key ``seconds``) is left out, and an
absolute path into the checkout that ran is read relative to it (the two folders come from two
checkouts).  Prints one line per difference and a count per kind; exits 1 on any difference or a file in
one folder only.
"""

from __future__ import annotations

import json
import re
import sys
from collections import Counter
from pathlib import Path

import numpy as np

#: The checkout each results folder came from (``main`` sets them): its absolute paths are compared relative to it.
ROOTS: dict[str, str] = {}


def _stable(obj, root: str):
    """``obj`` (parsed JSON) without wall times, with paths into ``root`` made relative, as canonical text."""
    def walk(x):
        if isinstance(x, dict):
            return {k: walk(v) for k, v in x.items() if k != "seconds"}
        if isinstance(x, list):
            return [walk(v) for v in x]
        if isinstance(x, str) and root and x.startswith(root):
            return "<checkout>" + x[len(root):]
        return x
    return json.dumps(walk(obj), sort_keys=True, default=str)


def _same(x, y) -> bool:
    """Whether two parsed JSON trees agree, the first from folder ``a``, the second from ``b``."""
    return _stable(x, ROOTS.get("a", "")) == _stable(y, ROOTS.get("b", ""))


def _arrays(group) -> set[str]:
    """The paths of a store's arrays, its subgroups' included (``uastpr.risk.store.member_names``,
    which knows the store's own files)."""
    from uastpr.risk.store import member_names

    arrays, groups = member_names(group)
    return set(arrays) | {f"{g}/{k}" for g in groups for k in _arrays(group[g])}


def _zarr(a: Path, b: Path) -> list[str]:
    import zarr

    za, zb = zarr.open_group(str(a), mode="r"), zarr.open_group(str(b), mode="r")
    out = []
    if not _same(dict(za.attrs), dict(zb.attrs)):
        out.append("attributes")
    na, nb = _arrays(za), _arrays(zb)
    if na != nb:
        out.append(f"arrays {sorted(na ^ nb)}")
    for k in sorted(na & nb):
        x, y = np.asarray(za[k][...]), np.asarray(zb[k][...])
        if x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
            out.append(f"array {k}")
        elif not _same(dict(za[k].attrs), dict(zb[k].attrs)):
            out.append(f"attributes of {k}")
    return out


def _tif(a: Path, b: Path) -> list[str]:
    import rasterio

    with rasterio.open(a) as ra, rasterio.open(b) as rb:
        if (ra.crs, ra.transform, ra.count, ra.tags(), ra.descriptions) != (rb.crs, rb.transform, rb.count, rb.tags(),
                                                                              rb.descriptions):
            return ["metadata"]
        return [] if ra.read().tobytes() == rb.read().tobytes() else ["bands"]


def _frame_diff(x, y) -> list[str]:
    if list(x.columns) != list(y.columns) or len(x) != len(y):
        return ["columns or rows"]
    bad = []
    for c in x.columns:
        u, v = x[c], y[c]
        if hasattr(u, "to_wkb"):
            u, v = u.to_wkb(), v.to_wkb()
        if not u.reset_index(drop=True).equals(v.reset_index(drop=True)):
            bad.append(f"column {c}")
    return bad


def _gpkg(a: Path, b: Path) -> list[str]:
    import geopandas as gpd
    import pyogrio

    la, lb = [x[0] for x in pyogrio.list_layers(a)], [x[0] for x in pyogrio.list_layers(b)]
    if la != lb:
        return [f"layers {la} vs {lb}"]
    return [f"layer {n}: {d}" for n in la for d in _frame_diff(gpd.read_file(a, layer=n), gpd.read_file(b, layer=n))]


def _table(a: Path, b: Path) -> list[str]:
    import pandas as pd

    read = pd.read_parquet if a.suffix == ".parquet" else pd.read_csv
    return _frame_diff(read(a), read(b))


_VOLATILE = re.compile(r'(?:"id":\s*"[^"]+"|data-root-id="[^"]+"|id="[0-9a-f-]{20,}"'
                       r'|\b[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\b'
                       r'|\b\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(?:\.\d+)?(?:Z|[+-]\d\d:\d\d)?)')


def _compare(a: Path, b: Path) -> tuple[str, list[str]]:
    name = a.name
    if name.endswith(".zarr"):
        return "zarr", _zarr(a, b)
    suffix = a.suffix.lower()
    if suffix in (".tif", ".tiff"):
        return "geotiff", _tif(a, b)
    if suffix == ".gpkg":
        return "geopackage", _gpkg(a, b)
    if suffix in (".parquet", ".csv"):
        return suffix[1:], _table(a, b)
    if suffix == ".json":
        return "json", [] if _same(json.loads(a.read_text()), json.loads(b.read_text())) else ["document"]
    if suffix == ".html":
        ta, tb = (_VOLATILE.sub("", p.read_text()) for p in (a, b))
        return "html", [] if ta == tb else ["text"]
    return suffix[1:] or "other", [] if a.read_bytes() == b.read_bytes() else ["bytes"]


def _outputs(root: Path) -> set[Path]:
    out = set()
    for p in root.rglob("*"):
        if any(part.endswith(".zarr") for part in p.relative_to(root).parts[:-1]):
            continue  # inside a store: compared as the store
        if p.is_file() or p.name.endswith(".zarr"):
            out.add(p.relative_to(root))
    return out


def main(before: str, after: str) -> int:
    ra, rb = Path(before), Path(after)
    ROOTS.update(a=str(ra.resolve().parent), b=str(rb.resolve().parent))
    fa, fb = _outputs(ra), _outputs(rb)
    problems = [f"only in {before}: {p}" for p in sorted(fa - fb)] + [f"only in {after}: {p}" for p in sorted(fb - fa)]
    kinds, differ = Counter(), Counter()
    for rel in sorted(fa & fb):
        kind, diffs = _compare(ra / rel, rb / rel)
        kinds[kind] += 1
        if diffs:
            differ[kind] += 1
            problems += [f"{rel}: {d}" for d in diffs]
    for line in problems:
        print(line)
    print(", ".join(f"{k} {kinds[k]} ({differ[k]} differ)" for k in sorted(kinds)))
    print(f"{sum(kinds.values())} outputs compared, {sum(differ.values())} differ, "
          f"{len(fa ^ fb)} in one folder only")
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    raise SystemExit(main(*sys.argv[1:]))
