"""The operation's hubs (``operation.hubs``, or the scenario's one hub): named points in the
analysis CRS, the one place that decides where the demand flies from.  Light to import (the
workflow's rule files read :func:`hubs_xy` while Snakemake parses them)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Hub:
    """A named hub at ``(x, y)`` in metres of the analysis CRS."""

    name: str
    x: float
    y: float


def operation_hubs(cfg: Mapping) -> list[Hub]:
    """The hubs of ``cfg["operation"]["hubs"]`` in the analysis CRS (``lonlat`` transformed);
    null: one hub named ``hub`` at ``scenario.hub_xy``.  Raises ``ValueError`` for a hub with
    neither or both of ``xy`` and ``lonlat``, or a repeated name."""
    from ..physics.grid import lonlat_to_xy

    sc = cfg["scenario"]
    spec = cfg["operation"]["hubs"]
    if spec is None:
        return [Hub("hub", float(sc["hub_xy"][0]), float(sc["hub_xy"][1]))]
    hubs = []
    for k, h in enumerate(spec):
        xy, ll = h.get("xy"), h.get("lonlat")
        if (xy is None) == (ll is None):
            raise ValueError(f"config key 'operation.hubs[{k}]' ('{h['name']}'): give one of xy and lonlat")
        x, y = xy if xy is not None else lonlat_to_xy(sc["crs"], *ll)
        hubs.append(Hub(h["name"], float(x), float(y)))
    names = [h.name for h in hubs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"config key 'operation.hubs': hub names must be unique, '{dup[0]}' repeats")
    return hubs


def hubs_xy(cfg: Mapping) -> list[list[float]]:
    """``[[x, y], …]`` (m) of the hubs the demand flies from: ``operation.hubs`` (see
    :func:`operation_hubs`), or the one hub ``scenario.hub_xy`` when it is null or absent."""
    if (cfg.get("operation") or {}).get("hubs") is None:
        return [[float(c) for c in cfg["scenario"]["hub_xy"]]]
    return [[h.x, h.y] for h in operation_hubs(cfg)]
