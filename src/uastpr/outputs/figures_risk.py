"""Figures of the risk indicators (Blom 2021 Figs 5–8, FN curve; He 2022 Figs 6, A1)."""

from __future__ import annotations

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.collections import LineCollection
from matplotlib.colors import LogNorm
from matplotlib.ticker import NullFormatter

from ..risk.indicators import CGRFH_THRESHOLD, CONTOUR_LEVELS, FN_ALPHA, FN_C, cgr_threshold
from .figures import _save, block_density, map_axis_labels, plain_text

_LEVEL_COLOURS = ("white", "orange", "red")


def _extent_km(grid):
    return (grid.xmin / 1e3, grid.xmax / 1e3, grid.ymin / 1e3, grid.ymax / 1e3)


def _population_background(ax, population, grid, block=10):
    dens, ext = block_density(population, grid, block)
    pos = dens[dens > 0]
    im = ax.imshow(np.where(dens > 0, dens, np.nan), extent=ext, origin="upper", cmap="Greys",
                   norm=LogNorm(vmin=max(pos.min(), 10) if pos.size else 1, vmax=max(dens.max(), 100)))
    return im


def _cgrfh_bins(values, n=80):
    pos = values[values > 0]
    if not pos.size:
        return np.logspace(-10, -5, n)
    return np.logspace(np.floor(np.log10(pos.min())), np.ceil(np.log10(max(pos.max(), 2 * CGRFH_THRESHOLD))), n)


def _cgrfh_hist(groups, path, *, label: str, title: str, filled: bool):
    """Flights per year per log bin of CGRfh, one histogram per (name, table) group."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    bins = _cgrfh_bins(np.concatenate([t["cgrfh"].to_numpy() for _, t in groups]))
    for name, t in groups:
        kw = dict(histtype="stepfilled", alpha=0.55) if filled else dict(histtype="step", lw=1.5)
        ax.hist(t["cgrfh"].clip(lower=bins[0]), bins=bins, weights=t["weight"],
                label=f"{name} ({t['weight'].sum():,.0f} flights)", **kw)
    ax.axvline(CGRFH_THRESHOLD, color="black", ls="--", label="threshold 1e-6 per flight hour")
    ax.set_xscale("log")
    ax.set_xlabel("CGR per flight hour (fatalities / flight hour)")
    ax.set_ylabel("flights per year per bin")
    ax.set_title(f"{title} [{plain_text(label)}]")
    ax.legend(fontsize=8)
    _save(fig, path)


def cgrfh_histogram(table, path, *, label: str, title: str = "Collective ground risk per flight hour"):
    """Histogram of CGRfh by UA type, log bins, with the 1e-6 threshold (Blom Fig 5)."""
    groups = [(f"{name} UA", g) for name, g in table.groupby("ua_name", observed=True)]
    _cgrfh_hist(groups, path, label=label, title=title, filled=True)


def paths_above_threshold(flights, table, hub_xy, population, grid, path, *, label: str, max_lines: int = 20000):
    """Straight paths of flights with CGRfh above 1e-6 on the population map (Blom Fig 6)."""
    above = table.loc[table["cgrfh"] > CGRFH_THRESHOLD, "flight_id"].to_numpy()
    f = flights.set_index("flight_id").loc[above]
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    im = _population_background(ax, population, grid)
    fig.colorbar(im, ax=ax, label="population density (persons/km²)")
    pick = np.unique(np.linspace(0, len(f) - 1, min(len(f), max_lines)).astype(int)) if len(f) else []
    segs = [[(hub_xy[0] / 1e3, hub_xy[1] / 1e3), (x / 1e3, y / 1e3)]
            for x, y in zip(f["dest_x_m"].to_numpy()[pick], f["dest_y_m"].to_numpy()[pick])]
    ax.add_collection(LineCollection(segs, colors="tab:red", linewidths=0.3, alpha=0.15))
    ax.plot(hub_xy[0] / 1e3, hub_xy[1] / 1e3, "*", color="yellow", mec="black", ms=14)
    shown = f" ({len(pick):,} drawn)" if len(pick) < len(f) else ""
    ax.set_title(f"Flights with CGRfh > 1e-6: {len(f):,} of {len(table):,}{shown} [{plain_text(label)}]")
    map_axis_labels(ax, grid)
    _save(fig, path)


def ir_map(ir, grid, path, *, label: str, hub_xy=None, title="Annual individual risk", zoom_m=None):
    """Annual IR on a log colour scale with the 1e-6, 1e-5, 1e-4 contours (Blom Fig 7, He Figs 6, 10)."""
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    pos = ir[ir > 0]
    vmin = max(pos.min(), 1e-9) if pos.size else 1e-9
    im = ax.imshow(np.where(ir > 0, ir, np.nan), extent=_extent_km(grid), origin="upper", cmap="inferno",
                   norm=LogNorm(vmin=vmin, vmax=max(ir.max(), vmin * 10)))
    fig.colorbar(im, ax=ax, label="annual individual risk (per year)")
    _contours(ax, ir, grid)
    if hub_xy is not None:
        ax.plot(hub_xy[0] / 1e3, hub_xy[1] / 1e3, "*", color="cyan", mec="black", ms=12)
    ax.set_facecolor("black")
    ax.set_title(f"{title}, contours 1e-6 / 1e-5 / 1e-4 [{plain_text(label)}]\nmax {ir.max():.3g} per year")
    map_axis_labels(ax, grid)
    ax.legend(fontsize=8, loc="lower left")
    _save(fig, path)


def _contours(ax, ir, grid):
    x = grid.x_centres() / 1e3
    y = grid.y_centres() / 1e3
    for level, colour in zip(CONTOUR_LEVELS, _LEVEL_COLOURS):
        if ir.max() > level:
            ax.contour(x, y, ir, levels=[level], colors=[colour], linewidths=1.0)
            ax.plot([], [], color=colour, label=f"IR = {level:g}")


def contours_on_population(ir, population, grid, hub_xy, path, *, label: str, contours=None):
    """IR contours over the population map (Blom Fig 8); with ``contours`` (indicators.json's),
    each level's shares of the service area and its residents, with their 95 % intervals, in the legend."""
    shares = {c["level"]: c for c in contours or []}
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    im = _population_background(ax, population, grid)
    fig.colorbar(im, ax=ax, label="population density (persons/km²)")
    x = grid.x_centres() / 1e3
    y = grid.y_centres() / 1e3
    for level, colour in zip(CONTOUR_LEVELS, ("tab:blue", "tab:orange", "tab:red")):
        if ir.max() > level:
            ax.contour(x, y, ir, levels=[level], colors=[colour], linewidths=1.2)
            ax.plot([], [], color=colour, label=f"IR = {level:g} per year" + _share_text(shares.get(level)))
    ax.plot(hub_xy[0] / 1e3, hub_xy[1] / 1e3, "*", color="yellow", mec="black", ms=14, ls="none", label="hub")
    ax.set_title(f"Individual-risk contours on the population map [{plain_text(label)}]")
    map_axis_labels(ax, grid)
    ax.legend(fontsize=8, loc="lower left")
    _save(fig, path)


def _share_text(c) -> str:
    """': area a % [lo, hi], residents r % [lo, hi]' of a contour of indicators.json ('' without it)."""
    if not c:
        return ""
    def one(k):
        ci = c.get(f"{k}_ci95")
        return f"{100 * c[k]:.3g} %" + (f" [{100 * ci[0]:.3g}, {100 * ci[1]:.3g}]" if ci else "")
    return f": area {one('area_share')}, residents {one('residents_share')}"


def fn_curve(result: dict, path, *, label: str):
    """FN curve R_FN(n) with the limit line C/n^α (C = 1e-3, α = 2)."""
    n = np.array([p["n"] for p in result["fn"]])
    r = np.array([p["r_fn"] for p in result["fn"]])
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    keep = r > 0
    ax.loglog(n[keep], r[keep], "o-", label="R_FN(n), this run")
    ax.loglog(n, FN_C / n.astype(float) ** FN_ALPHA, "k--", label=f"limit C/n^α (C = {FN_C:g}, α = {FN_ALPHA:g})")
    ax.set_xlabel("n (fatalities in one crash)")
    ax.set_ylabel("probability per year of n or more fatalities")
    ax.set_title(f"FN curve [{plain_text(label)}]\nΣ_n R_FN(n) = {result['fn_sum']:.4g} (product form), "
                 f"{result['fn_sum_linear']:.4g} (sum form); annual CGR {result['annual_cgr']:.4g}")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    _save(fig, path)


def ir_maps_by_variant(irs: dict, grid, path, *, label: str, title: str, hub_xy=None, vmin=1e-9):
    """One IR panel per variant on a common log scale with the 1e-6 contour (He Figs 6, 10, A4–A9)."""
    n = len(irs)
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 4.3 * nrows), squeeze=False, layout="constrained")
    vmax = max(float(ir.max()) for ir in irs.values())
    norm = LogNorm(vmin=vmin, vmax=max(vmax, vmin * 10))
    im = None
    x, y = grid.x_centres() / 1e3, grid.y_centres() / 1e3
    for ax, (name, ir) in zip(axes.flat, irs.items()):
        im = ax.imshow(np.where(ir > 0, ir, np.nan), extent=_extent_km(grid), origin="upper", cmap="inferno",
                       norm=norm)
        if ir.max() > 1e-6:
            ax.contour(x, y, ir, levels=[1e-6], colors=["cyan"], linewidths=0.4, alpha=0.7)
        ax.set_facecolor("black")
        area = (ir > 1e-6).sum() * grid.cell_area / 1e6
        ax.set_title(f"{name}: IR > 1e-6 on {area:.2f} km²", fontsize=10)
        map_axis_labels(ax, grid)
        if hub_xy is not None:
            ax.plot(hub_xy[0] / 1e3, hub_xy[1] / 1e3, "*", color="cyan", mec="black", ms=9)
    for ax in axes.flat[n:]:
        ax.set_axis_off()
    fig.colorbar(im, ax=axes, shrink=0.8, label="annual individual risk (per year); cyan: 1e-6 contour")
    fig.suptitle(f"{title} [{plain_text(label)}]")
    _save(fig, path)


def cgrfh_histograms_by_variant(tables: dict, path, *, label: str, title: str):
    """CGRfh distributions (flights per year) per variant (He Figs A1, A3)."""
    _cgrfh_hist(list(tables.items()), path, label=label, title=title, filled=False)


def _annual_cgr_with_threshold(ax, x, table, *, fmt: str, label: str, threshold_colour: str, threshold_ls: str,
                               **kw):
    """Annual CGR per row (blue) with its 95 % interval, and the threshold C·ζ(2) as a horizontal line."""
    ax.errorbar(x, table["annual_cgr"], yerr=[table["annual_cgr"] - table["annual_cgr_ci95_low"],
                                              table["annual_cgr_ci95_high"] - table["annual_cgr"]],
                fmt=fmt, color="tab:blue", label=label, **kw)
    thr = cgr_threshold()
    ax.axhline(thr, color=threshold_colour, ls=threshold_ls, label=f"CGR threshold C·ζ(2) = {thr:.3e}")


def _area_yerr(table):
    """Error bars of the area with IR > 1e-6 from its 95 % interval columns (None without them)."""
    lo, hi = "ir_gt_1e-6_area_km2_ci95_low", "ir_gt_1e-6_area_km2_ci95_high"
    if lo not in table or table[lo].isna().any():
        return None
    a = table["ir_gt_1e-6_area_km2"]
    return [a - table[lo], table[hi] - a]


def tradeoff(table, path, *, label: str):
    """Area with IR > 1e-6 and annual CGR against the risk-weight ratio (He Fig 7)."""
    fig, ax1 = plt.subplots(figsize=(7, 4.3))
    x = np.arange(len(table))
    ax1.errorbar(x, table["ir_gt_1e-6_area_km2"], yerr=_area_yerr(table), fmt="o-", color="tab:orange", capsize=3,
                 label="area with IR > 1e-6 (km²), 95 % interval")
    ax1.set_ylabel("area with annual IR > 1e-6 (km²)", color="tab:orange")
    ax2 = ax1.twinx()
    _annual_cgr_with_threshold(ax2, x, table, fmt="s-", label="annual CGR", threshold_colour="tab:blue",
                               threshold_ls=":")
    ax2.set_ylabel("annual CGR (fatalities / year)", color="tab:blue")
    ax1.set_xticks(x, table["ratio"])
    ax1.set_xlabel("risk-weight ratio ω_r : ω_l")
    ax1.set_title(f"Individual risk vs collective risk over the ratio sweep [{plain_text(label)}]")
    h1, l1 = ax1.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax1.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper center")
    _save(fig, path)


def volume_sweep(table, irs: dict, path_box, path_cgr, *, label: str, whis=(5, 95), sample: int = 200_000,
                 xlabel: str = "packages per person per year", title_what: str = "flight volume", loglog: bool = False):
    """He Figs 8 and 9: (a) box plots of annual IR over the cells with IR > 0 per value, (b) CGR vs value
    (``loglog``: both axes logarithmic, for values over decades such as λ)."""
    fig, ax = plt.subplots(figsize=(7, 4.3))
    data = []
    for ir in irs.values():
        pos = ir[ir > 0]
        step = max(1, pos.size // sample)
        data.append(np.log10(np.sort(pos)[::step]))
    ax.boxplot(data, whis=whis, showfliers=False)
    ax.set_xticks(np.arange(1, len(irs) + 1), [f"{v:.3g}" for v in irs])
    ax.axhline(-6, color="red", ls="--", label="IR threshold 1e-6")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("log10 annual IR (cells with IR > 0)")
    ax.set_title(f"Annual IR per {title_what}, whiskers {whis[0]}–{whis[1]} % [{plain_text(label)}]")
    ax.legend(fontsize=8)
    _save(fig, path_box)
    fig, ax = plt.subplots(figsize=(7, 4.3))
    v = table["packages_per_person_per_year"]
    _annual_cgr_with_threshold(ax, v, table, fmt="o-", label="annual CGR (95 % interval)", threshold_colour="red",
                               threshold_ls="--")
    if loglog:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("annual CGR (fatalities / year)")
    ax.set_title(f"Annual CGR per {title_what} [{plain_text(label)}]")
    ax.legend(fontsize=8)
    _save(fig, path_cgr)


def experiment_summary(table, params: list[str], path, *, label: str, name: str, description: str = ""):
    """Annual CGR (95 % CI) and area with IR > 1e-6 per variant of a user experiment."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(max(7, 0.55 * len(table) + 3), 7), sharex=True)
    x = np.arange(len(table))
    _annual_cgr_with_threshold(ax1, x, table, fmt="o", label="annual CGR, 95 % CI", threshold_colour="tab:blue",
                               threshold_ls=":", capsize=3)
    ax1.set_yscale("log")
    ax1.set_ylabel("annual CGR (fatalities / year)")
    ax1.legend(fontsize=8)
    ax2.bar(x, table["ir_gt_1e-6_area_km2"], yerr=_area_yerr(table), capsize=3, color="tab:orange")
    ax2.set_ylabel("area with annual IR > 1e-6 (km², 95 % interval)")
    ticks = ["\n".join(f"{v:g}" for v in row) for row in table[params].to_numpy()]
    ax2.set_xticks(x, ticks, fontsize=8)
    ax2.set_xlabel("variant: " + " / ".join(params) + " (top to bottom)")
    title = f"Experiment {name}" + (f": {plain_text(description)}" if description else "")
    ax1.set_title(f"{title} [{plain_text(label)}]", fontsize=10)
    _save(fig, path)


def convergence_figure(table, path, *, title: str, label: str):
    """Each indicator of a convergence table (one panel each) against the runs per second, with its
    95 % interval given the demand as bars, one series per ratio, the paper's value dashed."""
    names = list(dict.fromkeys(table["indicator"]))
    ncols = min(4, len(names))
    nrows = -(-len(names) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.1 * nrows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        rows = table[table["indicator"] == name]
        ratios = list(dict.fromkeys(rows["ratio"].fillna("")))
        estimators = list(dict.fromkeys(rows["estimator"].fillna(""))) if "estimator" in rows else [""]
        for i, ratio in enumerate(ratios):
            color = None
            for e, est in enumerate(estimators):  # one series per ratio and estimator (the first solid)
                r = rows[(rows["ratio"].fillna("") == ratio)
                         & ((rows["estimator"].fillna("") == est) if "estimator" in rows else True)]
                if r.empty:
                    continue
                x = r["runs_per_second"].to_numpy(float) * 1.06 ** (i - (len(ratios) - 1) / 2)
                y = r["estimate"].to_numpy(float)
                err = [y - r["ci95_low"].to_numpy(float), r["ci95_high"].to_numpy(float) - y]
                series = " ".join(t for t in (ratio, est if len(estimators) > 1 else "") if t) or "this run"
                line = ax.errorbar(x, y, yerr=err, fmt="o-" if e == 0 else "s:", ms=3, capsize=2, lw=1, label=series,
                                   color=color, mfc=None if e == 0 else "none")
                color = line[0].get_color()
                paper = r["paper"].dropna()
                if len(paper) and e == 0:
                    ax.axhline(float(paper.iloc[0]), color=color, ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # a narrow range would label every minor tick
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("crash runs per second of flight")
        ax.tick_params(labelsize=7)
        if len(ratios) > 1 or len(estimators) > 1:
            ax.legend(fontsize=6, title="ratio", title_fontsize=6)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    fig.suptitle(f"{title}: estimate and 95 % interval given the demand; paper dashed [{plain_text(label)}]",
                 fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def mitigations_summary(table, path, *, label: str):
    """The mitigations study (:func:`uastpr.studies.mitigations.summary_table`): per scenario (rows) the
    annual CGR with the threshold C·ζ(2), and the area and residents with annual IR above 1e-8,
    1e-7, 1e-6 and 1e-5, per variant, each with its 95 % interval."""
    scenarios = list(dict.fromkeys(table["scenario"]))
    fig, axes = plt.subplots(len(scenarios), 3, figsize=(13, 3.6 * len(scenarios)), squeeze=False,
                             layout="constrained")
    for row, scen in zip(axes, scenarios):
        t = table[table["scenario"] == scen].reset_index(drop=True)
        x = np.arange(len(t))
        _annual_cgr_with_threshold(row[0], x, t, fmt="o", label="annual CGR, 95 % CI", threshold_colour="black",
                                   threshold_ls=":", capsize=3)
        row[0].set_yscale("log")
        row[0].set_ylabel(f"{scen}: annual CGR (fatalities / year)")
        row[0].legend(fontsize=7)
        levels = (("1e-8", "tab:olive"), ("1e-7", "gold"), ("1e-6", "tab:orange"), ("1e-5", "tab:red"))
        width = 0.8 / len(levels)
        for ax, q, unit in ((row[1], "area_km2", "km²"), (row[2], "residents", "residents")):
            for j, (tag, colour) in enumerate(levels):
                v = t[f"ir_gt_{tag}_{q}"].to_numpy(float)
                lo = t[f"ir_gt_{tag}_{q}_ci95_low"].to_numpy(float)
                hi = t[f"ir_gt_{tag}_{q}_ci95_high"].to_numpy(float)
                err = None if np.isnan(lo).any() else [v - lo, hi - v]
                ax.bar(x + (j - (len(levels) - 1) / 2) * width, v, width, yerr=err, capsize=2, color=colour,
                       label=f"IR > {tag}")
            ax.set_yscale("log")
            ax.set_ylabel(f"{unit} with annual IR above the level")
            ax.legend(fontsize=7)
        for ax in row:
            ax.set_xticks(x, t["variant"], fontsize=8, rotation=15)
    fig.suptitle(f"Mitigations: annual CGR and IR areas, 95 % intervals [{plain_text(label)}]", fontsize=10)
    _save(fig, path)


def cgr_by_hour(hourly, path, *, label: str):
    """The time-of-day target's figure: the annual CGR of each clock hour's flights with the
    population of the hour and with the residents only, beside the flights per hour and the
    people in the domain and at home per hour."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    h = hourly["hour"].to_numpy()
    a1.bar(h, hourly["annual_cgr"], color="tab:red", label="annual CGR of the hour's flights (population of the hour)")
    a1.step(h, hourly["annual_cgr_residents_only"], where="mid", color="k", ls="--",
            label="the same with the residents only (the papers)")
    a1.set_ylabel("fatalities / year")
    a1.legend(fontsize=8)
    a1.set_title(plain_text(f"Collective ground risk by local clock hour — {label}"))
    a2.bar(h, hourly["flights"], color="tab:blue", alpha=0.6, label="flights / year")
    a2.set_ylabel("flights / year")
    a2.set_xlabel("local clock hour")
    b = a2.twinx()
    b.plot(h, hourly["persons"], "k-", label="persons in the domain")
    if hourly["persons_at_home"].notna().all():
        b.plot(h, hourly["persons_at_home"], "g-o", ms=3, label="persons at home")
    b.set_ylabel("persons")
    b.set_ylim(bottom=0)
    lines = a2.get_legend_handles_labels()
    more = b.get_legend_handles_labels()
    a2.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="lower right")
    a2.set_xticks(range(0, 24, 2))
    _save(fig, path)


def volume_aware_tradeoff(rows: dict, ratios, path, label: str) -> None:
    """Annual CGR versus area and residents with IR > 1e-6 (95 % intervals on both axes): the
    fixed ratios and the volume-aware plan at the base volume, the target box dashed (``rows``:
    :func:`uastpr.studies.volume_aware.mc_figures` per plan)."""
    from ..io import atomic_path

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    plans = [*ratios, "volume_aware_base"]
    for ax, key, xl in ((axes[0], "area_km2", "area with IR > 1e-6 (km²)"),
                        (axes[1], "residents", "residents with IR > 1e-6")):
        for p in plans:
            d = rows[p]
            x, (xlo, xhi) = d[key], d[f"{key}_ci95"]
            y, (ylo, yhi) = d["annual_cgr"], d["annual_cgr_ci95"]
            va = p.startswith("volume_aware")
            ax.errorbar([x], [y], xerr=[[x - xlo], [xhi - x]], yerr=[[y - ylo], [yhi - y]], fmt="*" if va else "o",
                        ms=12 if va else 6, color="C3" if va else "C0", capsize=3)
            ax.annotate("volume-aware" if va else p, (x, y), textcoords="offset points", xytext=(6, -12 if va else 4),
                        fontsize=8)
        if "0:1" in rows and "1:1" in rows:
            ax.axvline(rows["0:1"][key], ls="--", lw=0.8, color="grey")
            ax.axhline(rows["1:1"]["annual_cgr"], ls="--", lw=0.8, color="grey")
        ax.set_xlabel(xl)
        ax.set_ylabel("annual CGR (fatalities / year)")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{label}\nvolume-aware plan vs fixed ratios, Monte Carlo, IR > 1e-6 over the whole grid "
                 "(target: left of the 0:1 line, at or below the 1:1 line)", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
