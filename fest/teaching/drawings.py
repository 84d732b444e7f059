"""The drawings of ``fest draw``: each kind is one entry of :data:`DRAWINGS`.

A kind draws one structure or value table of a domain into a matplotlib Axes; :func:`draw`
checks the request (kind, domain, arguments, output file) before any work and writes a PNG
or an SVG (text kept as text).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt

from fest.checks import check_output
from fest.domains import ENUMERABLE, make
from fest.errors import UsageError
from fest.models.dp import value_iteration
from fest.models.sdp import structured_value_iteration
from fest.teaching import plotting

__all__ = ["DRAWINGS", "FIGURE_FORMATS", "SDP_TREE_DOMAINS", "Drawing", "draw"]



@dataclass(frozen=True)
class Drawing:
    """One kind of ``fest draw``: what it shows and how.

    Attributes
    ----------
    help : str
        One line for ``fest draw --help``.
    draw : callable (env, ax, *params) -> object
        Draws into the matplotlib Axes; may raise :class:`UsageError`.
    params : tuple of (name, choices)
        The arguments after the domain: a name for messages and a function of the
        environment giving the allowed values.
    domains : tuple of str
        The domains it can draw.
    figsize : tuple of float
    """

    help: str
    draw: Callable[..., Any]
    params: tuple[tuple[str, Callable[[Any], Sequence[str]]], ...] = ()
    domains: tuple[str, ...] = ENUMERABLE
    figsize: tuple[float, float] = (6.4, 4.8)


def _actions(env: Any) -> Sequence[str]:
    return env.actions


def _draw_values(env: Any, ax: Any) -> None:
    solution = value_iteration(env.to_mdp(), theta=1e-8)
    plotting.plot_grid_values(env, solution.values, solution.policy, ax=ax)
    ax.set_title(f"{env.name}: V* and greedy policy (value iteration)")


def _draw_cpt(env: Any, ax: Any, action: str, variable: str) -> None:
    cpts = env.fmdp.dbns[env.actions.index(action)].cpts
    if variable not in cpts:
        raise UsageError(f"variable {variable!r} has no CPT under {action!r} (it keeps its "
                         f"value); variables with one: {', '.join(cpts)}")
    plotting.draw_tree(cpts[variable], ax=ax, title=f"CPT of {variable}' under {action}")


def _draw_sdp_tree(env: Any, ax: Any, which: str) -> None:
    solution = structured_value_iteration(env.fmdp, theta=1e-8)
    nodes, leaves = solution.sizes()[which]
    what = "V*" if which == "value" else "greedy policy (tied actions listed together)"
    plotting.draw_tree(getattr(solution, which), ax=ax, horizontal=True,
                       title=f"{env.name}: {what}, structured value iteration\n"
                             f"{nodes} nodes, {leaves} leaves")


#: Domains whose SVI trees are small enough to read on one page (taxi's value tree has
#: hundreds of leaves; room's, one per cell).
SDP_TREE_DOMAINS = ("coffee", "example")


def _variables(env: Any) -> Sequence[str]:
    return [v.name for v in env.variables]


#: The kinds of ``fest draw``; a new kind is one entry.
DRAWINGS: dict[str, Drawing] = {
    "mdp": Drawing("the enumerated MDP as a graph (Fig. 2.1)",
                   lambda env, ax: plotting.draw_mdp(env.to_mdp(), ax=ax),
                   domains=("example",), figsize=(7, 6)),
    "dbn": Drawing("the DBN of one action (Sec. 2.4.1)",
                   lambda env, ax, action: plotting.draw_dbn(env.fmdp, action, ax=ax),
                   params=(("action", _actions),), figsize=(5, 5)),
    "cpt": Drawing("the CPT tree of a variable under an action (Fig. 4.1)", _draw_cpt,
                   params=(("action", _actions), ("variable", _variables))),
    "reward": Drawing("the reward tree of an action",
                      lambda env, ax, action: plotting.draw_tree(
                          env.fmdp.rewards[env.actions.index(action)], ax=ax,
                          title=f"reward tree of {action}"),
                      params=(("action", _actions),)),
    "values": Drawing("optimal values and greedy policy of a grid domain (value iteration)",
                      _draw_values, domains=("room",), figsize=(6, 5.5)),
    "vtree": Drawing("the value tree of structured value iteration (Sec. 2.4.2)",
                     lambda env, ax: _draw_sdp_tree(env, ax, "value"),
                     domains=SDP_TREE_DOMAINS, figsize=(9, 8)),
    "ptree": Drawing("the policy tree of structured value iteration, ties kept (Sec. 2.4.2)",
                     lambda env, ax: _draw_sdp_tree(env, ax, "policy"),
                     domains=SDP_TREE_DOMAINS, figsize=(9, 5.5)),
}
#: Formats of ``fest draw``, by file extension.
FIGURE_FORMATS = (".png", ".svg")


def draw(kind: str, domain: str, params: Sequence[str], out: Path) -> Path:
    """Draw figure ``kind`` of ``domain`` into the file ``out`` (PNG or SVG, by extension).

    Parameters
    ----------
    kind : str
        A key of :data:`DRAWINGS`.
    domain : str
        One of the kind's domains.
    params : sequence of str
        The kind's parameters (e.g. the action of ``dbn``).
    out : Path
        The file; its folder must exist.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    UsageError
        If the kind, domain, number of parameters or a parameter's value is not allowed, or
        ``out`` cannot be written (no such folder, not writable, not .png/.svg); the message
        names the bad value and the allowed ones.
    """
    if kind not in DRAWINGS:
        raise UsageError(f"unknown kind {kind!r}; expected one of {', '.join(DRAWINGS)}")
    drawing = DRAWINGS[kind]
    if domain not in drawing.domains:
        raise UsageError(f"{kind!r} cannot draw domain {domain!r}; it draws "
                         f"{', '.join(drawing.domains)}")
    names = [name for name, _ in drawing.params]
    if len(params) != len(names):
        wanted = " ".join(n.upper() for n in names) or "no arguments"
        raise UsageError(f"{kind!r} takes {wanted} after the domain, got {list(params)}")
    env = make(domain)
    for (name, choices), value in zip(drawing.params, params, strict=True):
        allowed = list(choices(env))
        if value not in allowed:
            raise UsageError(f"{name} {value!r} is not one of {domain}'s: {', '.join(allowed)}")
    check_output(out, FIGURE_FORMATS)
    # SVG text stays text (searchable, smaller); no date or version in the file
    metadata = {"Software": None} if out.suffix.lower() == ".png" else {"Date": None}
    with plt.rc_context({"svg.fonttype": "none"}):
        fig, ax = plt.subplots(figsize=drawing.figsize)
        try:
            drawing.draw(env, ax, *params)
            fig.tight_layout()
            fig.savefig(out, dpi=120, metadata=metadata)
        finally:
            plt.close(fig)
    return out
