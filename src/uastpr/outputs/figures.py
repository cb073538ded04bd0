"""Figures of the inputs and planning stages (matplotlib, PNG): Blom 2021 Figs 1–4, He 2022 Fig 5.

Every figure carries the scenario label (e.g. "synthetic") in its title, drawn as plain text
(:func:`plain_text`): a label such as ``Delft $\alpha_$`` is shown as written, not parsed as
mathtext.
"""

from __future__ import annotations

import gc

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import LogNorm
from matplotlib.patches import Circle, Rectangle

from ..io import atomic_path
from ..physics.grid import crs_label


def plain_text(text) -> str:
    """``text`` as matplotlib should draw it, character for character.

    Matplotlib reads text between two ``$`` as mathtext (and fails on a bad formula); an
    escaped ``\\$`` is drawn as ``$``.  Apply it to user text (labels, descriptions) only.
    """
    return str(text).replace("$", r"\$")


def map_axis_labels(ax, grid) -> None:
    """x and y axis labels of a map in km of the grid's CRS ("x (km, EPSG:28992)")."""
    name = crs_label(grid.crs)
    ax.set_xlabel(f"x (km, {name})")
    ax.set_ylabel(f"y (km, {name})")


def _save(fig, path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=150, bbox_inches="tight", format="png")
    plt.close(fig)
    # a closed figure's images (hundreds of MB for full-grid panels) sit in reference cycles
    # until the next garbage collection; collect now, so that figure after figure stays flat
    gc.collect()


def block_density(population, grid, block: int):
    """Density (persons/km²) in ``block``×``block`` cell blocks, and its extent in km (left, right, bottom, top)."""
    nr, nc = grid.nrows // block * block, grid.ncols // block * block
    agg = population[:nr, :nc].reshape(nr // block, block, nc // block, block).sum(axis=(1, 3))
    x0, y1 = grid.xmin / 1e3, grid.ymax / 1e3
    return agg / (block * grid.cell) ** 2 * 1e6, (x0, x0 + nc * grid.cell / 1e3, y1 - nr * grid.cell / 1e3, y1)


def population_map(population, grid, hub_xy, path, *, label: str, radii_m=(2500.0,), square_side_m=None,
                   block: int = 20) -> None:
    """Population density (persons/km², log scale) with the hub and service circles (Blom Fig 1)."""
    dens, ext = block_density(population, grid, block)
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    pos = dens[dens > 0]
    vmin = max(pos.min(), 10.0) if pos.size else 1.0
    im = ax.imshow(np.where(dens > 0, dens, np.nan), extent=ext, origin="upper", cmap="viridis",
                   norm=LogNorm(vmin=vmin, vmax=max(dens.max(), vmin * 10)))
    fig.colorbar(im, ax=ax, label=f"population density (persons/km², {block * grid.cell:g} m blocks)")
    hx, hy = hub_xy[0] / 1e3, hub_xy[1] / 1e3
    ax.plot(hx, hy, marker="*", color="red", markersize=14, markeredgecolor="white", label="hub", ls="none")
    styles = ["-", "--", ":"]
    for i, r in enumerate(radii_m):
        ax.add_patch(Circle((hx, hy), r / 1e3, fill=False, color="red", ls=styles[i % 3], lw=1.5,
                            label=f"service radius {r / 1e3:g} km"))
    if square_side_m:
        h = square_side_m / 2e3
        ax.add_patch(Rectangle((hx - h, hy - h), 2 * h, 2 * h, fill=False, color="orange", lw=1.2,
                               label=f"{square_side_m / 1e3:g} km analysis square"))
    map_axis_labels(ax, grid)
    ax.set_title(f"Population and service area [{plain_text(label)}]\n{population.sum():,.0f} residents on the grid")
    ax.legend(loc="lower left", fontsize=8)
    ax.set_aspect("equal")
    _save(fig, path)


def wind_speed_distribution(table, path, *, label: str, cutoff_ms: float) -> None:
    """Distribution of the hourly wind speed at 120 m with the cut-off (Blom Fig 2)."""
    s = table["speed120_ms"].to_numpy()
    s10 = table["speed10_ms"].to_numpy()
    # KNMI speeds come in 0.1 m/s steps; bins are whole multiples of that step at 120 m
    pos = s10 > 0
    step = 0.1 * float(np.median(s[pos] / s10[pos])) if pos.any() else 0.5
    width = step * max(1, round(0.5 / step))
    top = max(float(s.max()), cutoff_ms) + width
    bins = np.arange(-step / 2, top + width, width)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.hist(s, bins=bins, weights=np.full(s.size, 100.0 / s.size), color="tab:blue",
            edgecolor="white", lw=0.3)
    ax.axvline(cutoff_ms, color="red", ls="--", label=f"cut-off {cutoff_ms:g} m/s (no departures above)")
    share = float((s > cutoff_ms).mean())
    ax.set_xlabel("wind speed at 120 m (m/s)")
    ax.set_ylabel(f"share of hours (% per {width:.2f} m/s bin)")
    ax.set_title(f"Hourly wind speed at 120 m [{plain_text(label)}]\n"
                 f"{s.size:,} hours, {100 * share:.1f} % above the cut-off")
    ax.legend()
    _save(fig, path)


def wind_rose(table, path, *, label: str, speed_bins=(0, 4, 8, 12, 16, np.inf)) -> None:
    """Wind rose at 120 m: share of hours per 30° sector the wind comes from, by speed (Blom Fig 3)."""
    calm = table["calm"].to_numpy()
    d = table["dd_deg"].to_numpy()[~calm]
    s = table["speed120_ms"].to_numpy()[~calm]
    n = len(table)
    sec = np.floor(((d + 15.0) % 360.0) / 30.0).astype(int)
    theta = np.deg2rad(np.arange(12) * 30.0)
    fig = plt.figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    bottom = np.zeros(12)
    cmap = plt.get_cmap("viridis")
    for i in range(len(speed_bins) - 1):
        lo, hi = speed_bins[i], speed_bins[i + 1]
        m = (s >= lo) & (s < hi)
        share = np.bincount(sec[m], minlength=12) / max(n, 1) * 100
        name = f"{lo:g}–{hi:g} m/s" if np.isfinite(hi) else f"≥ {lo:g} m/s"
        ax.bar(theta, share, width=np.deg2rad(28), bottom=bottom, color=cmap(i / (len(speed_bins) - 2)),
               edgecolor="white", lw=0.3, label=name)
        bottom += share
    ax.set_title(f"Wind rose at 120 m, direction wind comes from [{plain_text(label)}]\n"
                 f"% of hours per 30° sector; calm {100 * calm.mean():.1f} %", pad=18)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.12, -0.12), fontsize=8, title="speed at 120 m")
    _save(fig, path)


def flight_profiles(ua_types, heights, path, *, label: str, distance_m: float = 2000.0):
    """Nominal round-trip profile to a destination ``distance_m`` away, per UA type at its
    payload capacity (Blom 2021 Fig 4): altitude against distance from the hub, outbound and back.
    ``ua_types``: :class:`uastpr.physics.ua.UAType`; ``heights``: the profile's heights."""
    from ..physics.profile import PHASES, build_straight_profiles

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for k, ua in enumerate(ua_types):
        prof = build_straight_profiles((0.0, 0.0), np.array([distance_m]), np.array([0.0]),
                                       np.array([ua.payload_max_kg]), ua, heights)
        T, t_dest = float(prof.duration[0]), float(prof.t_dest[0])
        t = np.linspace(0.0, T, 2000)
        s = np.array([prof.state_at(0, ti) for ti in t])
        out = t <= t_dest
        ax = axes[0]
        ax.plot(s[out, 0], s[out, 2], color=f"C{k}",
                label=f"{ua.name} UA, outbound ({ua.mass_kg + ua.payload_max_kg:g} kg)")
        ax.plot(s[~out, 0], s[~out, 2], color=f"C{k}", ls="--", label=f"{ua.name} UA, return ({ua.mass_kg:g} kg)")
        axes[1].plot(t, s[:, 2], color=f"C{k}", label=f"{ua.name} UA: T = {T:.0f} s")
        if k == 0:
            for a in prof.t0[prof.seg_start[0]:prof.seg_end[0]]:
                if a <= t_dest:
                    axes[1].axvline(a, color="0.85", lw=0.6, zorder=0)
    axes[0].set_xlabel("distance from the hub (m)")
    axes[0].set_ylabel("altitude above ground (m)")
    axes[0].set_title(f"One-way and return profile to {distance_m / 1000:g} km")
    axes[0].legend(fontsize=7, loc="lower center")
    axes[1].set_xlabel("time since take-off (s)")
    axes[1].set_title("Altitude against time (grey: segment starts, small UA outbound)")
    axes[1].legend(fontsize=8)
    fig.suptitle(f"Nominal flight profiles: {', '.join(PHASES)} [{plain_text(label)}]", fontsize=9)
    _save(fig, path)


def paths_by_ratio(population, grid, lines_by_ratio, hub_xy, path, *, label: str, max_paths: int = 5000) -> None:
    """One panel per ratio: its paths over the log population density (He Fig 5).

    ``population`` persons per cell on ``grid``; ``lines_by_ratio`` maps a ratio ("1:4") to its
    paths' (n, 2) vertex arrays in m; axes in km; at most ``max_paths`` evenly spaced paths are
    drawn per panel; ``label`` names the scenario in the title.
    """
    density = np.asarray(population, dtype=float) / (grid.cell_area / 1e6)
    shown = np.ma.masked_less_equal(density, 0)
    vmax = float(shown.max()) if shown.count() else 1.0
    norm = LogNorm(vmin=max(vmax * 1e-4, float(shown.min()) if shown.count() else 1e-4), vmax=vmax)
    extent = np.array([grid.xmin, grid.xmax, grid.ymin, grid.ymax]) / 1000.0
    n = len(lines_by_ratio)
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 4.4 * nrows), squeeze=False, layout="constrained")
    image = None
    for ax, (name, lines) in zip(axes.flat, lines_by_ratio.items()):
        image = ax.imshow(shown, extent=extent, origin="upper", norm=norm, cmap="viridis",
                          interpolation="nearest")
        ax.set_facecolor("0.15")
        pick = np.unique(np.linspace(0, len(lines) - 1, min(len(lines), max_paths)).astype(np.int64))
        ax.add_collection(LineCollection([lines[i] / 1000.0 for i in pick],
                                         colors="tab:red", linewidths=0.6, alpha=0.8))
        ax.plot(hub_xy[0] / 1000.0, hub_xy[1] / 1000.0, marker="*", color="white", mec="black",
                ms=11, ls="none")
        note = "" if len(pick) == len(lines) else f", {len(pick)} of {len(lines)} shown"
        ax.set_title(f"ω_r:ω_l = {name} ({len(lines)} paths{note})", fontsize=10)
        map_axis_labels(ax, grid)
        ax.set_xlim(extent[:2])
        ax.set_ylim(extent[2:])
    for ax in axes.flat[n:]:
        ax.set_axis_off()
    fig.colorbar(image, ax=axes, shrink=0.8, label="population density (persons/km²)")
    fig.suptitle(f"Risk-weighted nominal paths from the hub — {plain_text(label)}")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=150, format="png")
    plt.close(fig)
    gc.collect()
