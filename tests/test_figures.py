"""Figures draw user text (scenario labels, experiment descriptions) as written, never as mathtext."""

from __future__ import annotations

import matplotlib.text
import numpy as np
import pandas as pd
import pytest

from uastpr.config import validate_config
from uastpr.outputs import figures, figures_risk
from uastpr.physics.grid import Grid
from uastpr.settings import heights, ua_types

LABEL = r"Delft $\alpha_$"  # mathtext would fail on it ("$\alpha_$" is a subscript without a base)
GRID = Grid(1000.0, 2000.0, 1500.0, 2500.0, 5.0)


@pytest.fixture
def drawn(monkeypatch):
    """The text of every figure saved, as matplotlib displays it: a list of (string, is_math) per figure."""
    seen = []
    real = figures._save

    def save(fig, path):
        fig.canvas.draw()  # mathtext is parsed when drawn
        seen.append([t._preprocess_math(t.get_text()) for t in fig.findobj(matplotlib.text.Text) if t.get_text()])
        real(fig, path)

    monkeypatch.setattr(figures, "_save", save)
    monkeypatch.setattr(figures_risk, "_save", save)
    return seen


def _shows_label(texts, label=LABEL):
    return any(label in s and not math for s, math in texts)


def _wind():
    rng = np.random.default_rng(3)
    s10 = np.round(rng.weibull(1.9, 500) * 5, 1)
    return pd.DataFrame({"speed10_ms": s10, "speed120_ms": s10 * 1.95, "dd_deg": rng.uniform(0, 360, 500),
                         "calm": s10 == 0})


def test_input_figures_draw_a_dollar_label_as_written(tmp_path, drawn):
    pop = np.random.default_rng(1).uniform(0, 2, GRID.shape)
    figures.population_map(pop, GRID, (1250.0, 2250.0), tmp_path / "pop.png", label=LABEL, radii_m=(200.0,), block=4)
    figures.wind_speed_distribution(_wind(), tmp_path / "speed.png", label=LABEL, cutoff_ms=10.0)
    figures.wind_rose(_wind(), tmp_path / "rose.png", label=LABEL)
    cfg = validate_config({})
    figures.flight_profiles(ua_types(cfg), heights(cfg["profile"]), tmp_path / "profiles.png", label=LABEL)
    assert len(drawn) == 4 and all(_shows_label(t) for t in drawn)
    assert all((tmp_path / f).stat().st_size > 10_000 for f in ("pop.png", "speed.png", "rose.png", "profiles.png"))


def test_risk_figures_draw_a_dollar_label_and_description_as_written(tmp_path, drawn):
    yy, xx = np.mgrid[0:GRID.nrows, 0:GRID.ncols]
    ir = 1e-4 * np.exp(-((xx - 50) ** 2 + (yy - 50) ** 2) / 300.0)
    pop = np.full(GRID.shape, 1.0)
    figures_risk.ir_map(ir, GRID, tmp_path / "ir.png", label=LABEL)
    figures_risk.contours_on_population(ir, pop, GRID, (1250.0, 2250.0), tmp_path / "contours.png", label=LABEL)
    result = {"fn": [{"n": n, "r_fn": 1e-4 / n ** 2} for n in range(1, 6)], "fn_sum": 1.5e-4,
              "fn_sum_linear": 1.5e-4, "annual_cgr": 1e-4}
    figures_risk.fn_curve(result, tmp_path / "fn.png", label=LABEL)
    table = pd.DataFrame({"model.cd_mean": [0.5, 0.9], "annual_cgr": [1e-4, 2e-4],
                          "annual_cgr_ci95_low": [9e-5, 1.8e-4],
                          "annual_cgr_ci95_high": [1.1e-4, 2.2e-4], "ir_gt_1e-6_area_km2": [0.1, 0.2]})
    figures_risk.experiment_summary(table, ["model.cd_mean"], tmp_path / "exp.png", label=LABEL, name="drag",
                                    description="costs $5 and $6")
    assert len(drawn) == 4 and all(_shows_label(t) for t in drawn)
    assert _shows_label(drawn[-1], "costs $5 and $6")


def test_plain_text_leaves_text_without_dollars_alone():
    assert figures.plain_text("synthetic (quick smoke run)") == "synthetic (quick smoke run)"
    assert figures.plain_text("a $b$") == r"a \$b\$"


def test_area_error_bars_and_contour_legend_show_the_intervals(tmp_path):
    table = pd.DataFrame({"ratio": ["0:1", "1:0"], "ir_gt_1e-6_area_km2": [1.0, 2.0],
                          "ir_gt_1e-6_area_km2_ci95_low": [0.9, 1.7], "ir_gt_1e-6_area_km2_ci95_high": [1.2, 2.1],
                          "annual_cgr": [2e-3, 1e-3], "annual_cgr_ci95_low": [1.9e-3, 0.9e-3],
                          "annual_cgr_ci95_high": [2.1e-3, 1.1e-3]})
    low, high = figures_risk._area_yerr(table)
    np.testing.assert_allclose(low, [0.1, 0.3])
    np.testing.assert_allclose(high, [0.2, 0.1])
    assert figures_risk._area_yerr(table.drop(columns="ir_gt_1e-6_area_km2_ci95_low")) is None
    figures_risk.tradeoff(table, tmp_path / "fig7.png", label=LABEL)
    assert (tmp_path / "fig7.png").stat().st_size > 10_000
    c = {"level": 1e-6, "area_share": 0.645, "area_share_ci95": [0.641, 0.649], "residents_share": 0.815,
         "residents_share_ci95": [0.81, 0.82]}
    assert figures_risk._share_text(c) == ": area 64.5 % [64.1, 64.9], residents 81.5 % [81, 82]"
    assert figures_risk._share_text(None) == ""
