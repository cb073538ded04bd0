"""Figure of the per-route risk profiles (matplotlib, PNG): small multiples, one panel a route.

One figure per He ratio: each panel is one route's share of its CGRf per 100 m of track
(:mod:`uastpr.risk.route_profile`) against the distance from the hub, with its 95 % Monte Carlo
band (± 1.96 standard errors).  Panels share the y axis, so routes compare at a glance;
beyond ``max_panels`` routes, those with the largest share of the annual CGR are shown (the
CSV holds them all).
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .figures import _save, plain_text


def route_profiles_figure(table, path, *, label: str, ratio: str, annual_cgr_share=None,
                          max_panels: int = 60) -> list[str]:
    """Small multiples of the route profiles in ``table`` (:data:`uastpr.risk.route_profile.PROFILE_COLUMNS`);
    ``annual_cgr_share``: route id → share of the annual CGR (orders and selects the panels).
    Returns the route ids drawn."""
    ids = list(dict.fromkeys(table["route_id"]))
    if annual_cgr_share is not None:
        ids.sort(key=lambda r: -float(annual_cgr_share.get(r, 0.0)))
    shown = ids[:max_panels]
    ncol = min(6, max(1, len(shown)))
    nrow = max(1, math.ceil(len(shown) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(2.6 * ncol, 1.9 * nrow + 0.8), sharey=True, squeeze=False)
    ymax = 0.0
    groups = table.groupby("route_id", sort=False)
    for ax, rid in zip(axes.flat, shown):
        g = groups.get_group(rid)
        mid = 0.5 * (g["bin_start_m"] + g["bin_end_m"]).to_numpy() / 1e3
        s = g["share"].to_numpy()
        se = g["share_se"].to_numpy()
        ax.fill_between(mid, np.maximum(s - 1.96 * se, 0), s + 1.96 * se, step="mid", color="#f4a582", lw=0)
        ax.step(mid, s, where="mid", color="#b2182b", lw=1.0)
        ymax = max(ymax, float(np.max(s + 1.96 * se)))
        title = rid if annual_cgr_share is None else f"{rid} ({100 * float(annual_cgr_share.get(rid, 0)):.1f} % CGR)"
        ax.set_title(title, fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(shown):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("distance from hub (km)", fontsize=7)
    for ax in axes[:, 0]:
        ax.set_ylabel("share of CGRf per 100 m", fontsize=7)
    axes[0, 0].set_ylim(0, ymax * 1.05 if ymax > 0 else 1)
    more = f"; the {len(shown)} of {len(ids)} routes with the largest annual CGR" if len(shown) < len(ids) else ""
    fig.suptitle(plain_text(f"{label}: risk along each He route, ratio {ratio}\n(share of the route's CGRf per "
                            f"100 m of track, 95 % Monte Carlo band{more})"), fontsize=9)
    # fixed margins in inches (the labels' sizes are fixed): tight_layout measured every panel's
    # text, most of this figure's time with 60 panels
    width, height = 2.6 * ncol, 1.9 * nrow + 0.8
    fig.subplots_adjust(left=0.6 / width, right=1 - 0.1 / width, bottom=0.45 / height, top=1 - 1.05 / height,
                        wspace=0.12, hspace=0.45)
    _save(fig, path)
    return shown
