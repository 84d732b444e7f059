"""The "measured" section and the figure of the structure learners, on synthetic results.

- ``first_near_optimal`` and ``measured_table`` against values computed by hand.
- The figure has one panel per domain and one curve per method present, and the domain's
  optimum in each panel that has a curve; no SPITI or TeXDYNA rows, no file.
"""

from __future__ import annotations

import numpy as np
import pytest

from fest.errors import InvalidSettingsError
from fest.report import claims as C
from fest.report.figures import optimal_steps
from fest.report.structure_figures import draw_structure_comparison, write_structure_figures
from fest.teaching.legibility import check_legibility
from tests.helpers.results import table


def test_first_near_optimal_by_hand():
    steps = np.array([[100, 19, 18, 15], [30, 20, 19, 40], [15, 90, 90, 90]])
    got = C.first_near_optimal(steps, 15)
    # episode 1 is not counted: the third run is near optimal only there
    assert got[0] == 3 and np.isnan(got[1]) and np.isnan(got[2])
    assert C.first_near_optimal(steps, 15, first=1)[2] == 1
    assert C.approach_episode(got) == np.inf  # two of three never: the median is never
    assert C.approach_episode(np.array([3.0, 2.0, np.nan])) == 3


def test_measured_table_and_markdown():
    episodes = np.arange(1, 21)
    spiti = np.where(episodes < 6, 200.0, 16.0)
    results = table({("taxi-loc", "spiti"): {"steps": spiti},
                     ("taxi-loc", "q"): {"steps": 200.0}}, episodes=20)
    measured = C.measured_table(results, ["q", "spiti", "texdyna"], last=10)
    assert list(measured["method"]) == ["q", "spiti"]
    row = measured.set_index("method").loc["spiti"]
    assert row["first_near_optimal"] == "6 [6, 6]" and row["never"] == 0
    assert row["last_steps"] == pytest.approx(16.0, rel=0.02)
    assert measured.set_index("method").loc["q", "first_near_optimal"] == "never"
    text = C.measured_markdown(measured)
    assert "## Measured: no claim in the thesis" in text and "| SPITI |" in text
    assert C.measured_markdown(measured.iloc[:0]) == ""


def test_structure_figure(tmp_path):
    results = table({("taxi-loc", "spiti"): {"steps": 20.0}, ("coffee", "q"): {"steps": 5.0},
                     ("taxi-loc", "hexq"): {"steps": 30.0}}, episodes=5)
    fig = draw_structure_comparison(results, n_boot=50)
    curves = [[line.get_label() for line in ax.lines] for ax in fig.axes]
    # coffee: Q-learning and the optimum; taxi: nothing; taxi-loc: HEXQ, SPITI, the optimum
    assert [len(labels) for labels in curves] == [2, 0, 3]
    # one legend for the three panels: each optimum says whose it is
    coffee = optimal_steps("coffee")
    assert curves[0][-1] == f"coffee: optimal policy: {coffee:.4g} steps (expected)"
    assert curves[2][-1] == "taxi-loc: optimal policy: 15 steps"
    assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes)
    assert set(fig.axes[2].lines[-1].get_ydata()) == {optimal_steps("taxi-loc")}
    plain = draw_structure_comparison(results, n_boot=50, optimum=False)
    assert [len(ax.lines) for ax in plain.axes] == [1, 0, 2]
    one = draw_structure_comparison(results, domains=("taxi-loc",), n_boot=50)
    assert one.axes[0].lines[-1].get_label() == "optimal policy: 15 steps"
    assert check_legibility(one, dpi=100).ok, check_legibility(one, dpi=100)
    assert [p.name for p in write_structure_figures(results, tmp_path, n_boot=50)] == [
        "structure_learners_working.png"]
    assert write_structure_figures(results[results.method != "spiti"], tmp_path) == []
    with pytest.raises(InvalidSettingsError, match="no results"):
        draw_structure_comparison(results, reading="literal")
