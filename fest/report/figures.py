"""The figures of Chapter 4: learning curves with a bootstrap band over runs (Figs. 4.3-4.21).

Every figure of the chapter is one entry of :data:`FIGURES`: a metric of the results table
of :func:`fest.experiments.runs.run` (with the columns ``reading``, ``domain``, ``method`` and
``max_steps`` that :func:`fest.experiments.reproduction.run_jobs` adds), a domain and the
methods it compares. A
figure draws one panel per reading of Table 4.1 (:data:`fest.settings.READINGS`): the mean over
runs per episode and a 95% percentile bootstrap band of that mean
(:func:`fest.experiments.stats.bootstrap_band`).

Choices the thesis leaves open (``docs/ambiguities.md``):

- "Resulting plots are smoothed for visual clarity" (Sec. 4.1) without saying how: smoothing
  is an option, a trailing moving average of each run's curve before the bootstrap
  (:func:`fest.experiments.stats.moving_average`), off by default; the window is written on
  the figure.
- The thesis omits the first episode (Sec. 4.2.1, 4.3; docs/ambiguities.md#first-episode). We
  plot from episode 1 and shade it ("tree empty"); ``omit_first=True`` drops it as the thesis
  does.
- Steps to the goal are drawn on a log scale: early Q-learning episodes are two orders of
  magnitude longer than late ones (the reason the thesis gives for omitting them).
- Every steps figure draws the optimum of its domain as a labelled horizontal line
  (:func:`optimal_steps`), which the thesis' figures do not: a curve is read against it.
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

import fest.domains
from fest.errors import InvalidSettingsError, UnknownNameError
from fest.experiments.stats import bootstrap_band, episode_matrix, moving_average
from fest.learning.methods import METHOD_LABELS
from fest.models import dp
from fest.models.mdp import MDP
from fest.settings import READINGS

__all__ = [
    "BAND_LABEL",
    "FIGURES",
    "FIGURE_DPI",
    "KEYS",
    "OPTIMUM_STYLE",
    "STYLES",
    "FigureSpec",
    "draw_figure",
    "draw_optimum",
    "figures_with_results",
    "method_style",
    "optimal_steps",
    "plain_log_ticks",
    "write_figures",
]

#: How the band is described on every figure.
BAND_LABEL = "95% percentile bootstrap CI of the mean"
#: Colour, line style and marker of each method: Okabe-Ito colours (colour-blind safe), and
#: a style and marker of its own, so EST and factored-EST stay apart where they overlap.
STYLES = {"q": ("#0072B2", "-", "o"), "est": ("#E69F00", "-", "s"),
          "fest": ("#009E73", "--", "^"), "fest-exact": ("#CC79A7", ":", "v"),
          "fest-delta": ("#56B4E9", (0, (6, 2, 1, 2)), "P"), "hexq": ("#D55E00", "-.", "D"),
          "spiti": ("#000000", "-", "X"), "texdyna": ("#999999", "--", "*")}


def method_style(method: str) -> tuple[str, str | tuple, str]:
    """(colour, line style, marker) of ``method`` (:data:`STYLES`; grey crosses for one that
    is not a method of fest)."""
    return STYLES.get(method, ("0.3", "-", "x"))


#: Colour and line style of the optimum's horizontal line (:func:`draw_optimum`).
OPTIMUM_STYLE = ("0.25", ":")


@cache
def optimal_steps(domain: str) -> float:
    """Expected number of steps from the start to the goal under an optimal policy.

    Value iteration (Alg. 2) on the model of ``domain``, its greedy policy (ties to the lowest
    action, :func:`fest.models.dp.greedy_policy`), and that policy's expected number of steps
    to a terminal state: policy evaluation (Eq. 2.1) with a reward of 1 per step and no
    discount, weighted by the initial distribution. In a deterministic domain (taxi,
    taxi-loc) it is the shortest path (:func:`fest.models.dp.shortest_steps`); in a
    stochastic one it is an expectation, above the fewest steps a lucky episode can take.

    Parameters
    ----------
    domain : str
        An enumerable domain of :func:`fest.domains.make` (cached per name).

    Returns
    -------
    float

    Raises
    ------
    UnknownNameError
        If ``domain`` is not a domain of fest.
    StateSpaceTooLargeError
        If it cannot be enumerated.

    Examples
    --------
    >>> optimal_steps("taxi"), optimal_steps("taxi-loc")
    (18.0, 15.0)
    >>> round(optimal_steps("room"), 2)
    15.65
    """
    env = fest.domains.make(domain)
    mdp = env.to_mdp()
    policy = dp.greedy_policy(mdp, dp.value_iteration(mdp, theta=1e-10).values)
    counting = MDP(P=mdp.P, R=np.ones_like(mdp.r), gamma=1.0, terminal=mdp.terminal)
    steps = dp.policy_evaluation(counting, policy)
    return float(sum(p * steps[env.state_index(obs)] for obs, p in env.initial_distribution()))


def draw_optimum(ax: Axes, domain: str) -> float:
    """Draw :func:`optimal_steps` of ``domain`` on ``ax`` as a labelled horizontal line.

    The label (for the legend) gives the number, "expected" where it is not a whole number
    of steps. Draw it after the curves, before :func:`plain_log_ticks`.

    Returns
    -------
    float
        The optimum drawn.
    """
    value = optimal_steps(domain)
    exact = float(value).is_integer()
    label = f"optimal policy: {value:.4g} steps" + ("" if exact else " (expected)")
    colour, style = OPTIMUM_STYLE
    ax.axhline(value, color=colour, ls=style, lw=1.4, zorder=1.5, label=label)
    return value


#: Resolution of the PNG files :func:`write_figures` writes.
FIGURE_DPI = 110
#: Columns that identify one curve of the results table.
KEYS = ("reading", "domain", "method")


@dataclass(frozen=True)
class FigureSpec:
    """One figure of Chapter 4.

    Attributes
    ----------
    number : str
        The thesis' number, e.g. "4.4".
    metric : str
        A column of the results table.
    domain : str
    methods : tuple of str
        The curves, in legend order.
    caption : str
        The thesis' caption.
    ylabel : str
    scale : float
        Factor from the column's unit to the plotted one (1000: seconds to milliseconds).
    log : bool
        Log-scaled y axis.
    """

    number: str
    metric: str
    domain: str
    methods: tuple[str, ...]
    caption: str
    ylabel: str
    scale: float = 1.0
    log: bool = False

    @property
    def filename(self) -> str:
        """``fig4.04_steps_taxi.png``: sortable, and says what it shows."""
        major, minor = self.number.split(".")
        return f"fig{major}.{int(minor):02d}_{self.metric}_{self.domain}.png"


_ALL = ("q", "est", "fest")
_TREES = ("est", "fest")
_DOMAIN_NAMES = {"coffee": "coffee-robot", "taxi": "taxi", "room": "room",
                 "taxi-loc": "taxi (taxi-loc)"}
# (first number, metric, methods, caption (domain filled in), ylabel, scale, log)
_GROUPS = (
    (3, "steps", _ALL, "Comparison of number of steps to reach a goal in {} domain",
     "steps to reach the goal (log scale)", 1.0, True),
    (6, "tree_size", _TREES, "Comparison of factored-EST and EST sizes in {} domain",
     "structure size (units)", 1.0, False),
    (9, "update_seconds", _TREES,
     "Comparison of factored-EST and EST structure update CPU times in {} domain",
     "tree update time per episode (ms)", 1000.0, False),
    (12, "reward_per_step", _ALL, "Comparison of average reward gained per step in {} domain",
     "reward per step", 1.0, False),
    (15, "active_steps", _TREES,
     "Comparison of average active steps of factored-EST and EST in {} domain",
     "active steps per episode", 1.0, False),
    (18, "active_seconds", _TREES,
     "Comparison of average active milliseconds of factored-EST and EST in {} domain",
     "active time per episode (ms)", 1000.0, False),
)
#: The figures of Chapter 4 by number; each triple is ordered coffee, taxi, room as in the thesis.
FIGURES: dict[str, FigureSpec] = {
    f"4.{first + i}": FigureSpec(f"4.{first + i}", metric, domain, methods,
                                 caption.format(_DOMAIN_NAMES[domain]), ylabel, scale, log)
    for first, metric, methods, caption, ylabel, scale, log in _GROUPS
    for i, domain in enumerate(("coffee", "taxi", "room"))
}
FIGURES["4.21"] = FigureSpec(
    "4.21", "steps", "taxi-loc", ("q", "est", "fest", "hexq"),
    "Comparison of learning speeds of different temporal abstraction techniques in taxi domain",
    "steps to reach the goal (log scale)", 1.0, True)


def _panel_note(rows: pd.DataFrame, n_runs: int, smooth: int | None) -> str:
    """The second title line: runs, band and the settings a reader must know."""
    parts = [f"mean of n = {n_runs} runs, band: {BAND_LABEL}"]
    if smooth and smooth > 1:
        parts.append(f"trailing moving average over {smooth} episodes")
    if "max_steps" in rows.columns and len(rows):
        cap = int(rows["max_steps"].max())
        truncated = float(rows["truncated"].mean()) if "truncated" in rows.columns else 0.0
        parts.append(f"max_steps = {cap:,}, {100 * truncated:.0f}% of episodes truncated")
    return "\n".join(parts)


def draw_figure(results: pd.DataFrame, number: str, *, readings: Sequence[str] | None = None,
                smooth: int | None = None, omit_first: bool = False, seed: int = 0,
                n_boot: int = 2000, optimum: bool = True) -> Figure:
    """Draw thesis figure ``number`` (e.g. "4.4") from ``results``: one panel per reading.

    Parameters
    ----------
    results : pandas.DataFrame
        Rows of :func:`fest.experiments.runs.run` with ``reading``, ``domain``, ``method`` (and
        optionally ``max_steps``) columns.
    number : str
        A key of :data:`FIGURES`.
    readings : sequence of str, optional
        Panels, left to right (default: the readings of Table 4.1,
        :data:`fest.settings.READINGS`, that are in ``results``, sorted; other readings, such
        as the pruning-threshold sweep's, have a figure of their own).
    smooth : int, optional
        Trailing moving-average window over episodes (None or 1: no smoothing).
    omit_first : bool
        Drop episode 1, as the thesis does; by default it is drawn and shaded.
    seed : int
        Seed of the bootstrap (each curve gets its own stream from it).
    n_boot : int
        Bootstrap resamples.
    optimum : bool
        On a figure of steps (4.3-4.5, 4.21), draw the domain's optimum as a labelled
        horizontal line (:func:`draw_optimum`).

    Returns
    -------
    matplotlib.figure.Figure
        Made without pyplot (no global state); the suptitle is the thesis caption, each
        panel's title names the reading, the number of runs and the band type.

    Raises
    ------
    UnknownNameError
        If ``number`` is not a figure of :data:`FIGURES`.
    InvalidSettingsError
        If no curve of the figure is in ``results`` or ``smooth`` is invalid.
    """
    if number not in FIGURES:
        raise UnknownNameError(f"unknown figure {number!r}; expected one of {list(FIGURES)}")
    spec = FIGURES[number]
    present = sorted(results["reading"].unique())
    names = ([r for r in present if r in READINGS] or present) if readings is None \
        else list(readings)
    mine = results["reading"].isin(names) & (results["domain"] == spec.domain) \
        & results["method"].isin(spec.methods)
    if not mine.any():
        raise InvalidSettingsError(
            f"no results for figure {number} ({spec.domain}: {', '.join(spec.methods)}) "
            f"in readings {names}")
    width = max(5.2 * len(names), 7.5)  # one panel: room for the caption and the legend
    fig = Figure(figsize=(width, 5.2), layout="constrained")
    axes = fig.subplots(1, max(len(names), 1), squeeze=False)[0]
    for ax, reading in zip(axes, names, strict=False):
        rows = results[(results["reading"] == reading) & (results["domain"] == spec.domain)
                       & results["method"].isin(spec.methods)]
        ax.set_title(f"{reading} reading\n{_panel_note(rows, 0, smooth)}", fontsize=8)
        if "truncated" in rows.columns and len(rows) and rows["truncated"].astype(bool).all():
            runs = rows["run"].nunique() if "run" in rows.columns else 0
            ax.set_title(f"{reading} reading\n{_panel_note(rows, runs, smooth)}", fontsize=8)
            _empty(ax, "every episode truncated at max_steps:\nno history was added, "
                       "nothing to compare")
            continue
        n_runs = 0
        for k, method in enumerate(spec.methods):
            values = episode_matrix(results, reading, spec.domain, method, spec.metric)
            if values is None:
                continue
            episodes = np.arange(1, values.shape[1] + 1)
            if omit_first:
                values, episodes = values[:, 1:], episodes[1:]
            if smooth and smooth > 1:
                values = moving_average(values, smooth)
            rng = np.random.default_rng([seed, int(spec.number.replace(".", "")), k])
            mean, low, high = bootstrap_band(values * spec.scale, rng, n_boot=n_boot)
            colour, style, marker = method_style(method)
            every = max(1, len(episodes) // 10)  # markers of the methods at different episodes
            ax.plot(episodes, mean, color=colour, ls=style, marker=marker, ms=5, lw=1.6,
                    markevery=(k * every // len(spec.methods), every),
                    label=METHOD_LABELS.get(method, method))
            ax.fill_between(episodes, low, high, color=colour, alpha=0.2, linewidth=0)
            n_runs = max(n_runs, values.shape[0])
        if not n_runs:
            _empty(ax, f"no {spec.metric} results of {spec.domain}\nin the {reading} reading")
            continue
        ax.set_title(f"{reading} reading\n{_panel_note(rows, n_runs, smooth)}", fontsize=8)
        if not omit_first:
            ax.axvspan(0.5, 1.5, color="0.88", zorder=0,
                       label="episode 1: run with an empty tree (omitted in the thesis)")
        if spec.metric == "steps" and optimum:
            draw_optimum(ax, spec.domain)
        if spec.log:
            plain_log_ticks(ax)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("episode")
        ax.set_ylabel(spec.ylabel)
    handles: dict[str, object] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    # one legend for the figure, below the panels: it never covers a curve
    fig.legend(handles.values(), handles.keys(), loc="outside lower center",
               ncols=min(len(handles), 3 if len(names) > 1 else 2), fontsize=8, frameon=False)
    timing = spec.metric.endswith("_seconds")
    caption = textwrap.wrap(f"Fig. {spec.number}: {spec.caption}", int(width * 12))
    fig.suptitle("\n".join(caption + (["(measured here as wall-clock time per episode)"]
                                       if timing else [])), fontsize=10)
    return fig


#: Log-axis ticks as plain numbers (10, 100, 1000 rather than powers of ten).
_PLAIN = FuncFormatter(lambda value, _: f"{value:g}")


def plain_log_ticks(ax: Axes) -> None:
    """Put ``ax``'s y axis on a log scale with ticks labelled as plain numbers.

    1-2-5 ticks (10, 20, 50, 100, ...) when the axis spans a decade or more, 1-2-3-5 when it
    spans half a decade or more, and every integer multiple (20, 30, ..., 90) when it spans
    less, so that a curve covering little of it still gets several labels while neighbouring
    labels (90 and 100 are 0.05 decades apart) stay apart. Call it after the curves are drawn
    (the ticks follow the axis limits).
    """
    ax.set_yscale("log")
    low, high = ax.get_ylim()
    subs = (1.0, 2.0, 5.0) if high >= 10 * low else (1.0, 2.0, 3.0, 5.0) \
        if high >= 10 ** 0.5 * low else tuple(range(1, 10))
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=subs))
    ax.yaxis.set_major_formatter(_PLAIN)
    ax.yaxis.set_minor_formatter(NullFormatter())


def _empty(ax: Axes, why: str) -> None:
    """A panel without data: its axes empty, the reason in the middle."""
    ax.set_xticks([])
    ax.set_yticks([])
    ax.text(0.5, 0.5, why, transform=ax.transAxes, ha="center", va="center", fontsize=9,
            color="#A00000")


def figures_with_results(results: pd.DataFrame) -> list[str]:
    """The numbers of the figures at least one of whose curves is in ``results``.

    Examples
    --------
    >>> figures_with_results(pd.DataFrame({"domain": ["taxi"], "method": ["est"]}))
    ['4.4', '4.7', '4.10', '4.13', '4.16', '4.19']
    """
    present = set(results[list(KEYS[1:])].itertuples(index=False, name=None))
    return [number for number, spec in FIGURES.items()
            if any((spec.domain, m) in present for m in spec.methods)]


def write_figures(results: pd.DataFrame, out: Path, numbers: Iterable[str] | None = None,
                  **options: object) -> list[Path]:
    """Draw the figures ``numbers`` (default: every one with results) as PNG files into ``out``.

    Figures none of whose curves are in ``results`` are skipped. ``options`` go to
    :func:`draw_figure`.

    Returns
    -------
    list of Path
        The files written, in figure order.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    available = figures_with_results(results)
    written = []
    for number in FIGURES if numbers is None else numbers:
        if number not in available:
            continue
        spec = FIGURES[number]
        fig = draw_figure(results, number, **options)  # type: ignore[arg-type]
        path = out / spec.filename
        fig.savefig(path, dpi=FIGURE_DPI, metadata={"Software": None})
        written.append(path)
    return written
