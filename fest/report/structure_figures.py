"""Learning speed of the structure learners next to the thesis' methods (Fig. 4.21 extended).

Fig. 4.21 compares Q-learning, EST, factored-EST and HEXQ on taxi-loc. SPITI and TeXDYNA
(thesis Sec. 2.4.2, 2.4.2.2, Alg. 7) learn the model's structure instead; this figure puts
all six side by side, one panel per domain, steps per episode on a log scale, each curve the
mean over runs with a 95% percentile bootstrap band (:func:`fest.experiments.stats.bootstrap_band`),
and the domain's optimum as a labelled horizontal line (:func:`fest.report.figures.draw_optimum`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from fest.errors import InvalidSettingsError
from fest.experiments.reproduction import STRUCTURE_DOMAINS, STRUCTURE_METHODS
from fest.experiments.stats import bootstrap_band, episode_matrix, moving_average
from fest.learning.methods import METHOD_LABELS
from fest.report.figures import draw_optimum, method_style, plain_log_ticks

__all__ = ["COMPARISON_METHODS", "draw_structure_comparison", "write_structure_figures"]

#: The methods of the comparison, in legend order.
COMPARISON_METHODS = ("q", "est", "fest", "hexq", *STRUCTURE_METHODS)


def draw_structure_comparison(results: pd.DataFrame, reading: str = "working",
                              domains: Sequence[str] = STRUCTURE_DOMAINS,
                              methods: Sequence[str] = COMPARISON_METHODS, *,
                              smooth: int | None = None, seed: int = 0,
                              n_boot: int = 2000, optimum: bool = True) -> Figure:
    """Steps per episode of ``methods`` on ``domains`` under ``reading``, with bands.

    Parameters
    ----------
    results : pandas.DataFrame
        Rows of :func:`fest.experiments.runs.run` with ``reading``, ``domain`` and ``method``
        columns (what ``fest reproduce`` saves).
    reading : str
    domains, methods : sequence of str
        Panels, and curves per panel (a method without results is left out).
    smooth : int, optional
        Trailing moving average over episodes.
    seed, n_boot : int
        The bootstrap's seed (each curve its own stream) and resamples.
    optimum : bool
        Draw each domain's optimum (:func:`fest.report.figures.optimal_steps`) as a labelled
        horizontal line in every panel that has a curve (the one legend, below the panels,
        names the domain of each when there are several).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidSettingsError
        If no curve is in ``results``.
    """
    # one panel: wide enough for the caption
    fig = Figure(figsize=(max(5.0 * len(domains), 7.5), 4.4), layout="constrained")
    axes = fig.subplots(1, max(len(domains), 1), squeeze=False)[0]
    drawn = 0
    for d, (ax, domain) in enumerate(zip(axes, domains, strict=False)):
        for k, method in enumerate(methods):
            values = episode_matrix(results, reading, domain, method, "steps")
            if values is None:
                continue
            if smooth and smooth > 1:
                values = moving_average(values, smooth)
            episodes = np.arange(1, values.shape[1] + 1)
            mean, low, high = bootstrap_band(values, np.random.default_rng([seed, d, k]),
                                             n_boot=n_boot)
            colour, style, marker = method_style(method)
            ax.plot(episodes, mean, color=colour, ls=style, marker=marker,
                    markevery=max(len(episodes) // 10, 1), ms=5,
                    label=f"{METHOD_LABELS.get(method, method)} (n = {values.shape[0]})")
            ax.fill_between(episodes, low, high, color=colour, alpha=0.2, linewidth=0)
            drawn += 1
        if ax.lines and optimum:
            draw_optimum(ax, domain)
            if len(domains) > 1:  # one legend for all panels: say whose optimum it is
                ax.lines[-1].set_label(f"{domain}: {ax.lines[-1].get_label()}")
        plain_log_ticks(ax)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("episode")
        ax.set_ylabel("steps to reach the goal (log scale)")
        ax.set_title(f"{domain}, {reading} reading\nmean of n runs, band: 95% percentile "
                     "bootstrap CI of the mean", fontsize=8)
    handles: dict[str, object] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    # one legend for the figure, below the panels: it never covers a curve or the optimum
    fig.legend(handles.values(), handles.keys(), loc="outside lower center",
               ncols=min(max(len(handles), 1), 4), fontsize=8, frameon=False)
    if not drawn:
        raise InvalidSettingsError(f"no results of {list(methods)} on {list(domains)} under "
                                   f"reading {reading!r}")
    fig.suptitle("Learning speed: the thesis' methods and the structure learners SPITI and "
                 "TeXDYNA", fontsize=10)
    return fig


def write_structure_figures(results: pd.DataFrame, out: Path, **options: object) -> list[Path]:
    """One PNG per reading whose results hold SPITI or TeXDYNA, into ``out``.

    ``options`` go to :func:`draw_structure_comparison`.

    Returns
    -------
    list of Path
        ``structure_learners_<reading>.png`` per reading (none without such results).
    """
    out = Path(out)
    written = []
    rows = results[results["method"].isin(STRUCTURE_METHODS)] if len(results) else results
    for reading in sorted(set(rows["reading"])) if len(rows) else []:
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"structure_learners_{reading}.png"
        fig = draw_structure_comparison(results, reading, **options)  # type: ignore[arg-type]
        fig.savefig(path, dpi=110, metadata={"Software": None})
        written.append(path)
    return written
