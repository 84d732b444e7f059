"""The Chapter 4 figures (fest.report.figures): curves are the means over runs, titles say what
is drawn, every figure meets the legibility rule, every steps figure draws the optimum (checked
against breadth-first search, a hand count and a simulation)."""

from __future__ import annotations

import itertools

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from fest.errors import InvalidSettingsError, UnknownNameError
from fest.experiments.stats import moving_average
from fest.report.figures import (
    BAND_LABEL,
    FIGURE_DPI,
    FIGURES,
    draw_figure,
    figures_with_results,
    optimal_steps,
    plain_log_ticks,
    write_figures,
)
from fest.teaching.legibility import check_legibility

RUNS, EPISODES = 4, 6


def synthetic_results(readings=("literal", "working"), runs=RUNS, episodes=EPISODES,
                      seed=1) -> pd.DataFrame:
    """A results table with every curve of Chapter 4: known random numbers per column."""
    rng = np.random.default_rng(seed)
    rows = []
    curves = [(d, m) for d in ("coffee", "taxi", "room") for m in ("q", "est", "fest")]
    curves += [("taxi-loc", m) for m in ("q", "est", "fest", "hexq")]
    for reading, (domain, method) in itertools.product(readings, curves):
        for run, episode in itertools.product(range(runs), range(1, episodes + 1)):
            steps = int(rng.integers(10, 200))
            rows.append({"reading": reading, "domain": domain, "options": "", "method": method,
                         "run": run, "episode": episode, "steps": steps,
                         "reward": 1.0, "reward_per_step": 1.0 / steps,
                         "tree_size": 0 if method == "q" else int(rng.integers(100, 900)),
                         "update_seconds": float(rng.uniform(0, 0.01)),
                         "active_steps": int(rng.integers(0, 10)),
                         "active_seconds": float(rng.uniform(0, 0.001)),
                         "truncated": False, "max_steps": 300 if reading == "literal" else 10_000})
    return pd.DataFrame(rows)


# --- the figures --------------------------------------------------------------------------------


def test_every_chapter4_figure_is_listed() -> None:
    assert list(FIGURES) == [f"4.{i}" for i in range(3, 22)]
    assert [FIGURES[f"4.{i}"].metric for i in (3, 6, 9, 12, 15, 18)] == [
        "steps", "tree_size", "update_seconds", "reward_per_step", "active_steps",
        "active_seconds"]
    assert [FIGURES[f"4.{i}"].domain for i in (12, 13, 14)] == ["coffee", "taxi", "room"]
    assert FIGURES["4.21"].methods == ("q", "est", "fest", "hexq")


def test_figure_titles_state_band_runs_and_settings() -> None:
    results = synthetic_results()
    fig = draw_figure(results, "4.4", n_boot=100)
    assert fig._suptitle.get_text().startswith("Fig. 4.4: Comparison of number of steps")
    axes = fig.axes
    assert [ax.get_title().splitlines()[0] for ax in axes] == ["literal reading",
                                                              "working reading"]
    for ax, cap in zip(axes, ("300", "10,000"), strict=True):
        title = ax.get_title()
        assert BAND_LABEL in title and f"n = {RUNS} runs" in title
        assert f"max_steps = {cap}" in title and "0% of episodes truncated" in title
        assert ax.get_yscale() == "log" and ax.get_xlabel() == "episode"
        labels = ax.get_legend_handles_labels()[1]
        assert labels[:3] == ["Q-learning", "EST", "factored-EST"]
        assert "omitted in the thesis" in labels[3]


def test_figure_curves_are_the_means_over_runs() -> None:
    results = synthetic_results()
    fig = draw_figure(results, "4.16", n_boot=50)  # active steps, taxi
    lines = {line.get_label(): line for line in fig.axes[1].get_lines()}
    rows = results[(results.reading == "working") & (results.domain == "taxi")
                   & (results.method == "fest")]
    expected = rows.groupby("episode")["active_steps"].mean()
    np.testing.assert_allclose(lines["factored-EST"].get_ydata(), expected.to_numpy())
    np.testing.assert_array_equal(lines["factored-EST"].get_xdata(), expected.index)


def test_update_time_is_drawn_in_milliseconds() -> None:
    results = synthetic_results()
    line = draw_figure(results, "4.9", n_boot=50).axes[0].get_lines()[0]  # EST, coffee
    rows = results[(results.reading == "literal") & (results.domain == "coffee")
                   & (results.method == "est")]
    np.testing.assert_allclose(line.get_ydata(),
                               1000 * rows.groupby("episode")["update_seconds"].mean())


def test_smoothing_and_omitting_the_first_episode_are_stated() -> None:
    results = synthetic_results()
    fig = draw_figure(results, "4.5", smooth=3, omit_first=True, n_boot=50)
    ax = fig.axes[0]
    assert "trailing moving average over 3 episodes" in ax.get_title()
    line = ax.get_lines()[0]
    assert line.get_xdata()[0] == 2
    rows = results[(results.reading == "literal") & (results.domain == "room")
                   & (results.method == "q")]
    wide = rows.pivot(index="run", columns="episode", values="steps").to_numpy()[:, 1:]
    np.testing.assert_allclose(line.get_ydata(), moving_average(wide, 3).mean(axis=0))
    assert not any("omitted" in label for label in ax.get_legend_handles_labels()[1])


def test_all_truncated_panel_says_so() -> None:
    results = synthetic_results(readings=("literal",)).assign(truncated=True)
    ax = draw_figure(results, "4.7", n_boot=20).axes[0]
    assert any("every episode truncated" in t.get_text() for t in ax.texts)
    assert not ax.get_lines() and not ax.get_xticks().size  # said in an empty axes


@pytest.mark.parametrize("number", list(FIGURES))
def test_every_chapter4_figure_is_legible(number: str) -> None:
    """The legibility rule at the dpi of the files and of the notebooks, one panel empty."""
    results = synthetic_results(episodes=50)
    literal = results["reading"] == "literal"
    results.loc[literal & (results["domain"] == "taxi"), "truncated"] = True
    for readings in (None, ["working"]):  # two panels, and one (as the full results)
        fig = draw_figure(results, number, readings=readings, n_boot=20)
        for dpi in (FIGURE_DPI, 100):
            report = check_legibility(fig, dpi=dpi)
            assert report.ok, f"Fig. {number} ({readings}) at {dpi} dpi: {report}"


def test_figures_tell_methods_apart_and_count_episodes_in_integers() -> None:
    fig = draw_figure(synthetic_results(episodes=50), "4.7", n_boot=20)  # sizes, taxi
    ax = fig.axes[1]
    est, fest = (line for line in ax.get_lines() if line.get_label() in ("EST", "factored-EST"))
    assert est.get_linestyle() != fest.get_linestyle() and est.get_marker() != fest.get_marker()
    assert all(float(t).is_integer() for t in ax.get_xticks())
    assert ax.get_legend() is None and len(fig.legends) == 1  # the legend is below the panels


def test_log_ticks_are_plain_numbers() -> None:
    fig = draw_figure(synthetic_results(), "4.4", n_boot=20)
    fig.canvas.draw()
    for ax in fig.axes[:2]:
        low, high = ax.get_ylim()
        labels = [t.get_text() for t, y in zip(ax.get_yticklabels(), ax.get_yticks(),
                                                strict=True)
                  if t.get_text() and low <= y <= high]
        # plain numbers, and more than one inside the axis (1-2-5 ticks on a log scale)
        assert len(labels) >= 2 and all(label.isdigit() for label in labels), labels


def test_timing_figures_say_what_was_measured() -> None:
    fig = draw_figure(synthetic_results(), "4.9", n_boot=20)
    assert "wall-clock" in fig._suptitle.get_text()
    assert "wall clock" not in fig.axes[0].get_ylabel()


def test_figures_with_results_are_those_with_a_curve() -> None:
    results = synthetic_results(readings=("working",), runs=1, episodes=1)
    assert figures_with_results(results) == list(FIGURES)
    assert figures_with_results(results[results.domain != "taxi-loc"]) == list(FIGURES)[:-1]
    only_q = results[results.method == "q"]
    assert figures_with_results(only_q) == ["4.3", "4.4", "4.5", "4.12", "4.13", "4.14",
                                            "4.21"]


def test_write_figures_writes_pngs_and_skips_figures_without_results(tmp_path) -> None:
    results = synthetic_results(readings=("working",), runs=2, episodes=3)
    results = results[results.domain != "taxi-loc"]
    written = write_figures(results, tmp_path / "figs", numbers=["4.3", "4.21"], n_boot=20)
    assert written == [tmp_path / "figs" / "fig4.03_steps_coffee.png"]
    assert written[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_draw_figure_validates() -> None:
    results = synthetic_results(readings=("working",), runs=2, episodes=2)
    with pytest.raises(UnknownNameError, match=r"4\.99"):
        draw_figure(results, "4.99")
    with pytest.raises(InvalidSettingsError, match=r"no results for figure 4\.21"):
        draw_figure(results[results.domain != "taxi-loc"], "4.21")


def test_every_method_has_a_style_of_its_own() -> None:
    """Colour, line style and marker per method of fest: no two methods share a colour or a
    marker, so curves that coincide stay apart."""
    from fest.learning.methods import METHODS
    from fest.report.figures import STYLES, method_style
    assert set(METHODS) <= set(STYLES)
    colours = [method_style(m)[0] for m in METHODS]
    markers = [method_style(m)[2] for m in METHODS]
    assert len(set(colours)) == len(colours) and len(set(markers)) == len(markers)
    assert method_style("nosuch") == ("0.3", "-", "x")


# --- the optimum on the steps figures -----------------------------------------------------------


def breadth_first_steps(env) -> float:
    """Fewest steps to a terminal state by breadth-first search on the simulator's own moves
    (``advance``, deterministic in taxi), weighted over the start states."""
    rng = np.random.default_rng(0)
    total = 0.0
    for start, p in env.initial_distribution():
        seen, frontier, steps = {tuple(start)}, [tuple(start)], 0
        while not any(env.is_terminal(s) for s in frontier):
            steps += 1
            nxt = {tuple(env.advance(s, a, rng)[0]) for s in frontier
                   for a in range(len(env.actions))}
            frontier = sorted(nxt - seen)
            seen |= nxt
        total += p * steps
    return total


def test_optimal_steps_is_the_shortest_path_where_moves_are_deterministic() -> None:
    import fest
    for domain in ("taxi", "taxi-loc"):
        assert optimal_steps(domain) == breadth_first_steps(fest.make(domain))


def test_optimal_steps_of_the_coffee_robot_by_hand() -> None:
    # dry start: Move, BuyCoffee, Move, then DeliverCoffee until it succeeds (p = 0.8):
    # 3 + 1 / 0.8 steps. Rainy start: the umbrella plan and the wet plan tie at gamma 0.9
    # (docs/ambiguities.md#coffee); ties go to the lowest action, Move, the wet plan,
    # which takes as many steps as the dry start.
    assert optimal_steps("coffee") == pytest.approx(0.5 * 4.25 + 0.5 * 4.25, abs=1e-9)


def test_optimal_steps_of_the_room_matches_a_simulation() -> None:
    """Episodes of the optimal policy on the simulator: their mean number of steps is within
    four standard errors of the expectation (a slip makes room stochastic)."""
    import fest
    from fest.models import dp
    env = fest.make("room")
    mdp = env.to_mdp()
    policy = dp.greedy_policy(mdp, dp.value_iteration(mdp, theta=1e-10).values)
    rng = np.random.default_rng(5)
    counts = []
    for _ in range(3000):
        state, _ = env.reset(seed=int(rng.integers(2**31)))
        steps, done = 0, False
        while not done:
            state, _, terminated, truncated, _ = env.step(int(policy[env.state_index(state)]))
            steps, done = steps + 1, terminated or truncated
        counts.append(steps)
    counts = np.asarray(counts, dtype=float)
    assert abs(counts.mean() - optimal_steps("room")) < 4 * counts.std() / np.sqrt(len(counts))
    assert optimal_steps("room") > dp.shortest_steps(env)  # a lucky slip is shorter


def optimum_lines(ax) -> list:
    return [line for line in ax.get_lines() if line.get_label().startswith("optimal policy")]


@pytest.mark.parametrize("number", ["4.3", "4.4", "4.5", "4.21"])
def test_every_steps_figure_draws_the_optimum(number: str) -> None:
    spec = FIGURES[number]
    fig = draw_figure(synthetic_results(), number, n_boot=20)
    for ax in fig.axes:
        (line,) = optimum_lines(ax)
        assert set(line.get_ydata()) == {optimal_steps(spec.domain)}
        assert f"{optimal_steps(spec.domain):.4g} steps" in line.get_label()
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert sum(label.startswith("optimal policy") for label in labels) == 1
    assert ("(expected)" in line.get_label()) == (spec.domain in ("coffee", "room"))
    assert not any(optimum_lines(ax) for ax in draw_figure(
        synthetic_results(), number, n_boot=20, optimum=False).axes)


def test_no_other_figure_draws_an_optimum() -> None:
    for number, spec in FIGURES.items():
        if spec.metric != "steps":
            fig = draw_figure(synthetic_results(episodes=3), number, n_boot=10)
            assert not any(optimum_lines(ax) for ax in fig.axes), number


@pytest.mark.parametrize("decades", [0.1, 0.3, 0.49, 0.5, 0.7, 0.9, 0.99, 1.0, 2.0, 3.5])
def test_plain_log_ticks_keep_neighbouring_labels_apart(decades) -> None:
    """Whatever the span of the axis (a timing curve's range), at least one label is inside it,
    two from half a decade on, and no two labels are closer than 6% of its height (90 and 100
    are 0.05 decades apart: on an axis near a decade tall they would overlap)."""
    for low in (1.1e-5, 8.3e-5, 2.4e-4):
        fig, ax = plt.subplots()
        ax.plot([0, 1], [low, low * 10 ** decades])
        ax.set_ylim(low, low * 10 ** decades)
        plain_log_ticks(ax)
        ticks = [t for t in ax.get_yticks() if low <= t <= low * 10 ** decades]
        plt.close(fig)
        assert len(ticks) >= (2 if decades >= 0.5 else 1), (low, decades, ticks)
        gaps = np.diff(np.log10(ticks)) / decades
        assert gaps.size == 0 or gaps.min() >= 0.06, (low, decades, ticks)
