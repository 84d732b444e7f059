"""Draw docs/figures/overview.png, the picture in the README.

Left: the Fig. 3.2 taxi history added to an Extended Sequence Tree and to a Factored-EST (the
same sub-history, as whole states and as differences). Right: steps to the goal on taxi, Q-learning
against EST and Factored-EST, from the committed quick results of notebook 09.
Usage: ``python tools/make_overview_figure.py`` (writes the file; commit it).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

import fest
from fest.structures.history import History, probable_histories
from fest.teaching import plotting

ROOT = Path(__file__).resolve().parents[1]


def fig32_history() -> tuple[History, object]:
    """The Fig. 3.2 history (east, south x3, pickup) on the thesis' taxi instance."""
    env = fest.make("taxi", start=(3, 4), passenger="B", destination="G")
    obs, _ = env.reset(seed=0)
    states, actions, rewards = [obs], [], []
    for name in ["east", "south", "south", "south", "pickup"]:
        obs, r, _, _, _ = env.step(env.actions.index(name))
        states.append(obs)
        actions.append(env.actions.index(name))
        rewards.append(r)
    return History(states, actions, rewards), env


def main() -> None:
    history, env = fig32_history()
    settings = fest.Settings()
    est, fst = fest.ExtendedSequenceTree(settings), fest.FactoredEST(settings,
                                                                      variables=env.variables)
    for structure in (est, fst):  # Alg. 5 UPDATE-TREE without the decay: all probable histories
        for h in probable_histories(history, settings.gamma):
            structure.add_history(h)
    results = pd.read_csv(ROOT / "data/results/notebook/results.csv")
    taxi = results[(results.domain == "taxi") & (results.reading == "working")]
    fig = plt.figure(figsize=(18, 9))
    grid = fig.add_gridspec(2, 2, width_ratios=[2.4, 1])
    plotting.draw_est(est, ax=fig.add_subplot(grid[0, 0]), variables=env.variables,
                      actions=env.actions, max_lines=3)
    fig.axes[0].set_title(f"EST: continuation sets of whole states (size {est.size()} units)")
    plotting.draw_est(fst, ax=fig.add_subplot(grid[1, 0]), actions=env.actions, max_lines=3)
    fig.axes[1].set_title("Factored-EST: decision trees of initial states + difference graphs "
                          f"(size {fst.size()} units)")
    ax = fig.add_subplot(grid[:, 1])
    for method, label in [("q", "Q-learning"), ("est", "EST"), ("fest", "Factored-EST")]:
        curve = taxi[taxi.method == method].groupby("episode").steps.mean()
        ax.semilogy(curve.index, curve.values, label=label)
    ax.set_xlabel("episode")
    ax.set_ylabel("steps to the goal (mean over runs)")
    ax.set_title(f"taxi, {taxi.run.nunique()} runs (quick size)")
    ax.legend()
    fig.suptitle("fest: the Fig. 3.2 taxi history in both structures, and what the trees buy")
    fig.tight_layout()
    out = ROOT / "docs/figures/overview.png"
    fig.savefig(out, dpi=80)
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
