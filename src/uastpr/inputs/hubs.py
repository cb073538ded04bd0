"""The operation's hubs: named points in the analysis CRS, where the demand flies from (built
from ``operation.hubs``, or the scenario's one hub, by :func:`uastpr.settings.hubs`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Hub:
    """A named hub at ``(x, y)`` in metres of the analysis CRS."""

    name: str
    x: float
    y: float
