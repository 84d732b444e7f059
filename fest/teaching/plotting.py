"""Drawings for the notebooks: MDP graphs, convergence curves and structure layouts.

Every function draws into a matplotlib Axes (made if not given) and returns it, so notebooks
can compose figures; nothing here computes results, it only shows what the library computed.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import matplotlib.pyplot as plt
import networkx as nx
import numpy as np
from matplotlib.font_manager import FontProperties
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrowPatch
from matplotlib.textpath import TextToPath

from fest.checks import is_real
from fest.errors import InvalidActionError, InvalidStateError
from fest.models.factored import FactoredMDP, Tree
from fest.models.mdp import MDP
from fest.structures.diff_graph import DifferenceGraph
from fest.structures.factored_est import FactoredEST
from fest.structures.initial_tree import InitialStateTree, value_label

__all__ = [
    "VARIABLE_NAMES",
    "draw_dbn",
    "draw_decision_tree",
    "draw_difference_graph",
    "draw_est",
    "draw_fest_node",
    "draw_layered",
    "draw_mdp",
    "draw_tree",
    "hierarchy_layout",
    "leaf_text",
    "path_nodes",
    "plot_convergence",
    "plot_grid_values",
    "state_text",
]


def _axes(ax: plt.Axes | None, figsize: tuple[float, float] = (6, 4)) -> plt.Axes:
    if ax is None:  # constrained: the figure makes room for a key beside or below the axes
        _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def hierarchy_layout(G: nx.DiGraph, root: Hashable | None = None,
                     horizontal: bool = False) -> dict[Hashable, tuple[float, float]]:
    """Positions for a tree or DAG drawn top-down (or left-to-right with ``horizontal``).

    Layers are the topological generations from ``root`` (default: the nodes without
    predecessors); within a layer nodes keep the order of a depth-first walk, so sibling
    subtrees do not cross. Deterministic: no random layout is involved.

    Examples
    --------
    >>> G = nx.DiGraph([("r", "a"), ("r", "b"), ("a", "c")])
    >>> pos = hierarchy_layout(G)
    >>> pos["r"][1] > pos["a"][1] > pos["c"][1]
    True
    """
    if G.number_of_nodes() == 0:
        return {}
    roots = [root] if root is not None else [n for n in G if G.in_degree(n) == 0] or [next(iter(G))]
    order: dict[Hashable, int] = {}
    for r in roots:
        for n in nx.dfs_preorder_nodes(G, r):
            order.setdefault(n, len(order))
    for n in G:  # nodes not reachable from the roots (cycles) go last
        order.setdefault(n, len(order))
    depth: dict[Hashable, int] = {}
    for r in roots:
        for n, d in nx.single_source_shortest_path_length(G, r).items():
            depth[n] = max(depth.get(n, 0), d)
    for n in G:
        depth.setdefault(n, 0)
    layers: dict[int, list[Hashable]] = {}
    for n in sorted(G, key=order.__getitem__):
        layers.setdefault(depth[n], []).append(n)
    width = max(len(v) for v in layers.values())
    pos = {}
    for d, nodes in layers.items():
        for i, n in enumerate(nodes):
            x = (i + 0.5) * width / len(nodes)
            pos[n] = (d, -x) if horizontal else (x, -d)
    return pos


def draw_mdp(mdp: MDP, ax: plt.Axes | None = None, pos: dict | None = None,
             min_prob: float = 1e-12) -> plt.Axes:
    """Draw a tabular MDP as in thesis Fig. 2.1: states as nodes, an arrow per (a, p) transition.

    Parallel transitions between the same two states are merged into one arrow whose label
    lists every ``action: probability``; terminal states are drawn as double circles.
    """
    ax = _axes(ax, (6, 5))
    G = nx.DiGraph()
    G.add_nodes_from(mdp.states)
    labels: dict[tuple[str, str], list[str]] = {}
    for a, s, s2 in zip(*np.nonzero(mdp.P > min_prob), strict=True):
        if mdp.terminal[s]:
            continue
        edge = (mdp.states[s], mdp.states[s2])
        G.add_edge(*edge)
        labels.setdefault(edge, []).append(f"{mdp.actions[a]}: {mdp.P[a, s, s2]:.2g}")
    pos = pos or nx.circular_layout(G)
    colors = ["#f4d03f" if t else "#aed6f1" for t in mdp.terminal]
    nx.draw_networkx_nodes(G, pos, ax=ax, node_color=colors, node_size=900, edgecolors="k")
    terminal = [s for s, t in zip(mdp.states, mdp.terminal, strict=True) if t]
    nx.draw_networkx_nodes(G, pos, nodelist=terminal, ax=ax, node_size=1300, node_color="none",
                           edgecolors="k")
    nx.draw_networkx_labels(G, pos, ax=ax, font_size=10)
    loops = [e for e in G.edges if e[0] == e[1]]
    # two-way transitions bend apart (rad 0.25) and carry their label near their source,
    # so the two labels of a pair sit on different arcs
    bend = "arc3,rad=0.25"
    nx.draw_networkx_edges(G, pos, edgelist=[e for e in G.edges if e[0] != e[1]], ax=ax,
                           arrows=True, arrowsize=15, node_size=900, connectionstyle=bend)
    nx.draw_networkx_edges(G, pos, edgelist=loops, ax=ax, arrows=True, node_size=900)
    drawn = nx.draw_networkx_edge_labels(
        G, pos, {e: "\n".join(v) for e, v in labels.items() if e[0] != e[1]}, ax=ax,
        font_size=8, connectionstyle=bend, label_pos=0.3,
        bbox={"fc": "white", "ec": "0.7", "alpha": 0.9, "boxstyle": "round,pad=0.2"})
    for t in drawn.values():
        t.set_clip_on(False)
    centre = np.mean([pos[n] for n in G], axis=0)
    for (s, _), text in ((e, "\n".join(v)) for e, v in labels.items() if e[0] == e[1]):
        x, y = pos[s]
        out = np.array([x, y]) - centre  # a self-loop's label sits outside the drawing
        dx, dy = out / (np.hypot(*out) or 1.0)
        ax.annotate("loop " + text, (x, y), xytext=(30 * dx, 30 * dy),
                    textcoords="offset points", fontsize=8,
                    ha="left" if dx > 0.3 else "right" if dx < -0.3 else "center",
                    va="bottom" if dy > 0.3 else "top" if dy < -0.3 else "center")
    ax.margins(0.15)
    ax.legend([Line2D([], [], color="k", lw=1),
               Line2D([], [], ls="none", marker="o", mfc="none", mec="k", ms=14)],
              ["s -> s': label 'action: probability', near s",
               "double circle: terminal state"], loc="upper center",
              bbox_to_anchor=(0.5, 0.0), fontsize=9, frameon=False)
    ax.set_axis_off()
    return ax


def plot_convergence(deltas: Sequence[float] | dict[str, Sequence[float]],
                     ax: plt.Axes | None = None, theta: float | None = None) -> plt.Axes:
    """Largest value change per sweep on a log scale (one curve per named run).

    The key is placed below the axes: give the figure room for it (``layout="constrained"``
    or ``tight_layout``).
    """
    ax = _axes(ax)
    runs = deltas if isinstance(deltas, dict) else {"": deltas}
    for name, d in runs.items():
        ax.semilogy(np.arange(1, len(d) + 1), np.maximum(np.asarray(d, dtype=float), 1e-300),
                    marker=".", label=name or None)
    if theta is not None:
        ax.axhline(theta, color="grey", ls="--", lw=1, label=f"theta = {theta:g}")
    ax.set_xlabel("sweep")
    ax.set_ylabel("max |V_new - V_old|")
    if any(runs) or theta is not None:  # below the axes: the curves and theta fill the panel
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncols=2, fontsize=9,
                  frameon=False)
    return ax


def leaf_text(data: object, digits: int = 4) -> str:
    """The text of a tree leaf on a drawing: numbers to ``digits`` significant digits.

    A distribution (mapping) gives one ``value: probability`` line per outcome; a tuple (a
    policy leaf: the set of best actions) one line per element, and ``"none"`` when empty
    (a terminal state of a structured solution).

    Examples
    --------
    >>> leaf_text(0.7902439024), leaf_text(0.0), leaf_text(True)
    ('0.7902', '0', 'True')
    >>> print(leaf_text(("Move", "GetUmbrella")))
    Move
    GetUmbrella
    >>> print(leaf_text({"on": 0.7, "off": 0.30000000000000004}))
    on: 0.7
    off: 0.3
    """
    def number(x: object) -> str:
        return f"{float(x):.{digits}g}" if is_real(x) else str(x)

    if isinstance(data, Mapping):
        return "\n".join(f"{k}: {number(v)}" for k, v in data.items())
    if isinstance(data, tuple):
        return "\n".join(number(x) for x in data) if data else "none"
    return number(data)


def _tidy_layout(G: nx.DiGraph, text: dict[int, str]) -> dict[int, tuple[float, float]]:
    """Positions of a tree drawn top-down (root 0): leaves side by side in depth-first
    order, each given room for its text, a parent centred over its children."""
    pos: dict[int, tuple[float, float]] = {}
    edge = 0.0

    def room(n: int) -> float:
        return max(1.0, max(map(len, text[n].split("\n"))) / 7)

    def place(n: int, depth: int) -> float:
        nonlocal edge
        kids = list(G.successors(n))
        if kids:
            xs = [place(k, depth + 1) for k in kids]
            x = (xs[0] + xs[-1]) / 2
        else:
            width = room(n)
            x, edge = edge + width / 2, edge + width
        pos[n] = (x, -depth)
        return x

    place(0, 0)
    return pos


def draw_tree(tree: Tree, ax: plt.Axes | None = None, title: str | None = None, *,
              horizontal: bool = False, digits: int = 4, font_size: float = 8) -> plt.Axes:
    """Draw a decision tree (a CPT, reward, policy or value tree; Figs. 2.3, 2.4, 4.1).

    Internal nodes show the tested variable (primed when it is tested after the action),
    edges the branch value, leaves their data (:func:`leaf_text`: numbers to ``digits``
    significant digits, an action set one name per line).

    Parameters
    ----------
    tree : Tree
    ax : matplotlib Axes, optional
    title : str, optional
    horizontal : bool
        Root on the left, leaves in a column on the right (:func:`draw_layered`; without
        ``ax`` the figure is sized to the tree): for trees with many leaves.
    digits : int
        Significant digits of numeric leaves.
    font_size : float
        Of the node and edge labels, in points.
    """
    G = tree.to_networkx()
    leaves = [n for n, d in G.nodes(data=True) if d["leaf"]]
    inner = [n for n in G if n not in leaves]
    text = {n: leaf_text(G.nodes[n]["data"], digits) for n in leaves}
    if horizontal:
        return draw_layered(G, {**text, **{n: G.nodes[n]["label"] for n in inner}}, ax,
                            roots=[0], edge_labels=nx.get_edge_attributes(G, "label"),
                            inner=inner, font_size=font_size, max_children=12, max_rows=200,
                            title=title)
    ax = _axes(ax, (6, 4))
    pos = _tidy_layout(G, text)
    nx.draw_networkx_nodes(G, pos, nodelist=inner, ax=ax, node_color=_INNER,
                           node_size=900, edgecolors="k")
    drawn = [*nx.draw_networkx_labels(G, pos, {n: G.nodes[n]["label"] for n in inner}, ax=ax,
                                      font_size=font_size).values(),
             # a leaf is its text in a box (as large as the text); arrows stop at the box
             *nx.draw_networkx_labels(G, pos, text, ax=ax, font_size=font_size,
                                      bbox={"boxstyle": "square,pad=0.4", "fc": _LEAF,
                                            "ec": "k"}).values()]
    for n in leaves:
        half = len(text[n].split("\n")) * 0.6 * font_size
        nx.draw_networkx_edges(G, pos, edgelist=list(G.in_edges(n)), ax=ax, arrows=True,
                               node_size=900, min_target_margin=half + 0.4 * font_size + 2)
    nx.draw_networkx_edges(G, pos, edgelist=[e for e in G.edges if e[1] in inner], ax=ax,
                           arrows=True, node_size=900)
    drawn += nx.draw_networkx_edge_labels(G, pos, nx.get_edge_attributes(G, "label"), ax=ax,
                                          font_size=font_size).values()
    for t in drawn:  # room is made by the margins, not by cutting the text
        t.set_clip_on(False)
    ax.margins(0.12, 0.2)
    if title:
        ax.set_title(title)
    ax.set_axis_off()
    return ax


#: What the short variable names of the domains stand for (the key of :func:`draw_dbn`).
VARIABLE_NAMES = {"HOC": "HasOwnerCoffee", "HRC": "HasRobotCoffee", "U": "HasRobotUmbrella",
                  "W": "IsRobotWet", "L": "Location", "R": "IsItRaining",
                  "Dest": "destination", "Pass": "passenger location", "loc": "taxi cell",
                  "x": "column", "y": "row", "s": "state"}


def draw_dbn(fmdp: FactoredMDP, action: str, ax: plt.Axes | None = None) -> plt.Axes:
    """Draw the DBN of ``action`` (Sec. 2.4.1): variables at t on the left, t+1 on the right.

    An arrow X -> Y' means the CPT tree of Y under the action tests X; a variable without a
    CPT persists (its only parent is itself, drawn dashed). A key below the drawing says so
    and spells out the variable names (:data:`VARIABLE_NAMES`).

    Examples
    --------
    >>> from fest.domains import make
    >>> ax = draw_dbn(make("coffee").fmdp, "GetUmbrella")
    >>> print(ax.get_legend().texts[0].get_text())
    X -> Y': the CPT tree of Y tests X
    >>> plt.close("all")
    """
    if action not in fmdp.actions:
        raise InvalidActionError(f"unknown action {action!r}; expected one of {list(fmdp.actions)}")
    names = [v.name for v in fmdp.variables]
    ax = _axes(ax, (5.5, 0.7 * len(names) + 2.2))
    dbn = fmdp.dbns[fmdp.actions.index(action)]
    G = nx.DiGraph()
    pos = {}
    for i, name in enumerate(names):
        G.add_node((name, "t"))
        G.add_node((name, "t+1"))
        pos[(name, "t")] = (0.0, -i)
        pos[(name, "t+1")] = (1.0, -i)
    solid, dashed = [], []
    for name in names:
        for parent in dbn.parents(name):
            (solid if name in dbn.cpts else dashed).append(((parent, "t"), (name, "t+1")))
    G.add_edges_from(solid + dashed)
    nx.draw_networkx_nodes(G, pos, ax=ax, node_color=_INNER, node_size=900, edgecolors="k")
    nx.draw_networkx_labels(G, pos, {n: n[0] + ("'" if n[1] == "t+1" else "") for n in G},
                            ax=ax, font_size=9)
    nx.draw_networkx_edges(G, pos, edgelist=solid, ax=ax, arrows=True, node_size=900)
    nx.draw_networkx_edges(G, pos, edgelist=dashed, ax=ax, arrows=True, node_size=900,
                           style="dashed", edge_color="grey")
    for x, when in ((0.0, "t"), (1.0, "t+1")):
        ax.text(x, 0.75, when, ha="center", va="bottom", fontsize=10)
    spelled = ", ".join(f"{n}: {VARIABLE_NAMES[n]}" for n in names if n in VARIABLE_NAMES)
    handles = [Line2D([], [], color="k", lw=1), Line2D([], [], color="grey", ls="--", lw=1)]
    texts = ["X -> Y': the CPT tree of Y tests X", "dashed: no CPT, Y keeps its value"]
    if spelled:
        handles.append(Line2D([], [], ls="none"))
        texts.append("\n".join(textwrap.wrap(spelled, 44)))
    ax.legend(handles, texts, loc="upper center", bbox_to_anchor=(0.5, 0.0), fontsize=9,
              frameon=False)
    ax.set_xlim(-0.45, 1.45)
    ax.set_ylim(-len(names) + 0.5, 1.2)
    ax.set_title(f"DBN of {action}: t -> t+1")
    ax.set_axis_off()
    return ax


#: Direction of each move on the drawing (north is up, whichever way the domain's y grows).
_MOVES = {"north": (0, 1), "south": (0, -1), "east": (1, 0), "west": (-1, 0)}


def plot_grid_values(env, values: np.ndarray, policy: np.ndarray | None = None,
                     ax: plt.Axes | None = None, y_down: bool | None = None,
                     cmap: str = "viridis") -> plt.Axes:
    """Heat map of state values over a grid domain with ``x, y`` variables, and policy arrows.

    Parameters
    ----------
    env : FactoredEnv
        A domain whose variables include ``x`` and ``y`` (room, taxi); for taxi the map is of
        the states that share the first reachable values of the other variables, so pass the
        values of one slice (see the notebooks).
    values : ndarray, shape (S,)
        One value per ``env.valid_states()`` entry (as ``to_mdp`` orders them).
    policy : ndarray of int, shape (S,), optional
        An action per state; moves named north/south/east/west are drawn as arrows.
    y_down : bool, optional
        Whether y grows downwards on the drawing (room: True, taxi: False); by default taken
        from ``env.y_down`` when the domain says, else False.
    """
    states = env.valid_states()
    if len(values) != len(states):
        raise InvalidStateError(f"got {len(values)} values for {env.name}'s {len(states)} valid "
                                "states (one per env.valid_states() entry)")
    ax = _axes(ax, (5, 5))
    names = [v.name for v in env.variables]
    ix, iy = names.index("x"), names.index("y")
    xs, ys = env.variables[ix].values, env.variables[iy].values
    y_down = getattr(env, "y_down", False) if y_down is None else y_down
    grid = np.full((len(ys), len(xs)), np.nan)
    for s, obs in enumerate(states):
        grid[obs[iy], obs[ix]] = values[s]
    ax.imshow(grid, origin="lower", cmap=cmap,
              extent=(xs[0] - 0.5, xs[-1] + 0.5, ys[0] - 0.5, ys[-1] + 0.5))
    if y_down:
        ax.invert_yaxis()
    if policy is not None:
        for s, obs in enumerate(states):
            x, y = xs[obs[ix]], ys[obs[iy]]
            if env.is_terminal(obs):
                ax.text(x, y, "goal", ha="center", va="center", fontsize=7, color="w")
                continue
            move = _MOVES.get(env.actions[policy[s]])
            if move is None:  # not a move (pickup, putdown): write its name
                ax.text(x, y, env.actions[policy[s]][:2], ha="center", va="center",
                        fontsize=7, color="w")
                continue
            dx, dy = move[0], -move[1] if y_down else move[1]  # north is up on the drawing
            ax.annotate("", (x + 0.35 * dx, y + 0.35 * dy), (x - 0.35 * dx, y - 0.35 * dy),
                        arrowprops={"arrowstyle": "->", "color": "w"})
    ax.set_xticks(list(xs))
    ax.set_yticks(list(ys))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    plt.colorbar(ax.images[0], ax=ax, fraction=0.046, label="V(s)")
    return ax


# -- sequence structures (Ch. 3): EST, decision trees of initial states, difference graphs --
_LEAF, _INNER = "#fdebd0", "#aed6f1"
#: Padding of a text box, in font sizes.
_PAD = 0.3
_TEXT_TO_PATH = TextToPath()


def state_text(state: Sequence[int], variables: Sequence | None = None) -> str:
    """``<B, B, 3, 4>``: a state as value labels in the variable order (indices without them).

    Examples
    --------
    >>> state_text((1, 4))
    '<1, 4>'
    """
    if variables is not None and len(state) != len(variables):
        raise InvalidStateError(f"state {tuple(state)!r} has {len(state)} values, expected one "
                                f"per variable ({len(variables)})")
    return "<" + ", ".join(str(value_label(variables, i, v)[1])
                           for i, v in enumerate(state)) + ">"


def _values_text(R: float, xi: float) -> str:
    return f"R={R:.3g} ξ={xi:.3g}"


def _action_text(action: int, actions: Sequence[str] | None) -> str:
    return actions[action] if actions is not None else f"a{action}"


def _clip(lines: list[str], max_lines: int) -> list[str]:
    """At most ``max_lines`` lines, the rest counted in a last line."""
    if len(lines) <= max_lines:
        return lines
    return [*lines[:max_lines - 1], f"… +{len(lines) - max_lines + 1} more"]


_TREE_KEY = (("edge", "variable tested (blue) -> its value -> next test"),
             ("", "leaf: R return, ξ weight"))
_ENTRY_KEY = ("", "(link: leaf of the initial state, R return, ξ weight)")
_GRAPH_KEY = (("edge", "var:value changed -> the next change of the same set"), _ENTRY_KEY)
#: The key of a graph without links: every stored difference set changes one variable.
_UNLINKED_GRAPH_KEY = (("", "box: var:value, a difference set of one change"), _ENTRY_KEY)
#: Colour of the path a cursor follows (Okabe-Ito vermillion: colour-blind safe).
PATH_COLOUR = "#d55e00"
#: Widest structure drawing, in inches: at 9 pt text that is still 9 px high when a
#: 1,000 px notebook cell shows it scaled down (:mod:`fest.teaching.legibility`).
MAX_WIDTH_IN = 13.0


@lru_cache(maxsize=4096)
def _line_width(line: str, font_size: float) -> float:
    """Width of one line of text in points (DejaVu Sans, matplotlib's default font)."""
    return _TEXT_TO_PATH.get_text_width_height_descent(
        line, FontProperties(size=font_size), ismath=False)[0]


def _box_size(text: str, font_size: float) -> tuple[float, float]:
    """(width, height) in points of ``text`` in a box padded by :data:`_PAD` font sizes."""
    lines = text.split("\n")
    pad = 2 * _PAD * font_size
    return (max(_line_width(x, font_size) for x in lines) + pad,
            1.2 * font_size * len(lines) + pad)


def _descendants(tree: dict, n: Hashable) -> int:
    return sum(1 + _descendants(tree, k) for k in tree.get(n, ()))


@dataclass
class _Layers:
    """A tree cut to fit the page: kept children per node, "+k more" leaves, depths."""

    children: dict
    depth: dict
    more: dict


def _spanning_tree(G: nx.DiGraph, roots: Sequence[Hashable],
                   order: Callable[[Hashable, Hashable], float]) -> dict:
    """Children of each node in a depth-first spanning tree of ``G`` (best ``order`` first)."""
    tree: dict = {}
    seen = set(roots)
    stack = list(reversed(roots))
    while stack:
        n = stack.pop()
        kids = sorted((k for k in G.successors(n) if k not in seen), key=lambda k: order(n, k))
        seen.update(kids)
        tree[n] = kids
        stack.extend(reversed(kids))
    return tree


def _cut(tree: dict, roots: Sequence[Hashable], max_depth: int, max_children: int) -> _Layers:
    """Keep ``max_children`` children per node and ``max_depth`` levels; count the rest."""
    children, depth, more = {}, {}, {}
    todo = [(r, 0) for r in roots]
    while todo:
        n, d = todo.pop()
        depth[n] = d
        kids = tree.get(n, [])
        kept = kids[:max_children] if d < max_depth else []
        hidden = [k for k in kids if k not in kept]
        if hidden:
            more[n] = sum(1 + _descendants(tree, k) for k in hidden)
        children[n] = kept
        todo += [(k, d + 1) for k in kept]
    return _Layers(children, depth, more)


def _rows(layers: _Layers, roots: Sequence[Hashable]) -> int:
    def count(n: Hashable) -> int:
        kids = layers.children[n]
        return max(1, sum(map(count, kids)) + (n in layers.more and bool(kids)))
    return sum(map(count, roots))


def _more_text(k: int) -> str:
    return f"+{k} more"


def draw_layered(G: nx.DiGraph, labels: Mapping[Hashable, str], ax: plt.Axes | None = None, *,
                 roots: Sequence[Hashable] | None = None,
                 edge_labels: Mapping[tuple, str] | None = None,
                 inner: Sequence[Hashable] = (), path: Sequence[Hashable] = (),
                 key: Sequence[tuple[str, str]] = (), font_size: float = 9,
                 max_children: int = 4, max_rows: int = 30,
                 max_width: float = MAX_WIDTH_IN, title: str | None = None) -> plt.Axes:
    """Draw a tree (or a DAG, along a spanning tree) left to right in layers, boxes of text.

    The drawing is measured before it is drawn: each column is as wide as its widest box
    plus its widest edge label, each leaf gets a row as tall as its box. What does not fit
    (more than ``max_children`` children of a node, deeper levels past ``max_width`` inches
    or ``max_rows`` rows) is left out and counted: "+12 more" beside the node whose
    descendants were cut. Without ``ax`` the figure is made to the drawing's size; in a
    given Axes the text is scaled down to fit (check the result with
    :func:`fest.teaching.legibility.check_legibility`).

    Parameters
    ----------
    G : networkx.DiGraph
    labels : mapping of node to str
        The text of each node's box.
    ax : matplotlib Axes, optional
    roots : sequence of node, optional
        The first column, top to bottom (default: the nodes without predecessors).
    edge_labels : mapping of (u, v) to str, optional
        Written just before the arrow's head, above it.
    inner : sequence of node
        Nodes drawn in blue (tests of a decision tree), the others in sand.
    path : sequence of node
        Nodes of a path to highlight (thick vermillion arrows); kept whatever is cut.
    key : sequence of (style, text)
        Entries of the key below the drawing; style "path", "edge", "dashed" or "" (text only).
    font_size : float
        In points.
    max_children, max_rows : int
    max_width : float
        Inches.
    title : str, optional

    Returns
    -------
    matplotlib Axes
    """
    edge_labels = dict(edge_labels or {})
    on_path = set(path)
    roots = list(roots) if roots is not None else [n for n in G if G.in_degree(n) == 0]
    if not roots and len(G):
        roots = [next(iter(G))]
    psi = nx.get_edge_attributes(G, "psi")
    tree = _spanning_tree(G, roots, lambda u, v: (v not in on_path, -psi.get((u, v), 0.0)))
    fs = font_size
    size = {n: _box_size(labels[n], fs) for n in tree}
    gap = {n: 18.0 + (_line_width(edge_labels[(p, n)], fs) if (p, n) in edge_labels else 0.0)
           for p, kids in tree.items() for n in kids}
    layers = _cut(tree, roots, 10 ** 6, max_children)
    deepest = max(layers.depth.values(), default=0)

    def columns(layers: _Layers) -> list[float]:
        cols: list[float] = []
        for n, d in layers.depth.items():
            cols += [0.0] * (d + 1 - len(cols))
            extra = _line_width(_more_text(layers.more[n]), fs) + 24 if n in layers.more else 0
            cols[d] = max(cols[d], size[n][0] + extra)
        return cols

    for depth in range(deepest, -1, -1):
        layers = _cut(tree, roots, depth, max_children)
        cols = columns(layers)
        widths = [w + max((gap[n] for n in layers.depth if layers.depth[n] == d + 1),
                          default=0.0) for d, w in enumerate(cols)]
        if depth == 0 or (sum(widths) <= 72 * max_width - 20 and _rows(layers, roots) <= max_rows):
            break
    col_gap = [max((gap.get(n, 0.0) for n in layers.depth if layers.depth[n] == d), default=0.0)
               for d in range(len(cols))]
    col_x = list(np.cumsum([0.0, *[cols[d] + col_gap[d + 1] for d in range(len(cols) - 1)]]))
    pitch = 2.4 * fs  # a row holds a box and, above its arrow, the edge label
    pos: dict[Hashable, tuple[float, float]] = {}
    more_pos: dict[Hashable, tuple[float, float]] = {}

    def place(n: Hashable, top: float) -> float:
        """Lay out the subtree of ``n`` from ``top`` down; its height."""
        own = max(size[n][1], pitch) + 0.6 * fs
        kids = layers.children[n]
        used = 0.0
        for k in kids:
            used += place(k, top - used)
        if n in layers.more and kids:
            more_pos[n] = (col_x[layers.depth[n] + 1], top - used - own / 2)
            used += own
        height = max(own, used)
        y = top - height / 2
        pos[n] = (col_x[layers.depth[n]], y)
        if n in layers.more and not kids:
            more_pos[n] = (col_x[layers.depth[n]] + size[n][0] + 24, y)
        return height

    top = 0.0
    for r in roots:
        top -= place(r, top)
    key_h = (1.9 * fs * len(key) + 1.2 * fs) if key else 0.0
    width = max([x + cols[layers.depth[n]] for n, (x, _) in pos.items()]
                + [x + _line_width(_more_text(layers.more[n]), fs) + 4
                   for n, (x, _) in more_pos.items()]
                + [max((_line_width(t, fs) for _, t in key), default=0.0) + 4 * fs]
                + [_line_width(line, fs + 1) for line in (title or "").split("\n")])
    height = -top + key_h
    margin, title_h = 6.0, (40.0 if title else 0.0)
    if ax is None:
        fig = plt.figure(figsize=((width + 2 * margin) / 72, (height + 2 * margin + title_h) / 72))
        ax = fig.add_axes((0, 0, 1, (height + 2 * margin) / (height + 2 * margin + title_h)))
    box = ax.get_window_extent()
    box_w, box_h = box.width * 72 / ax.figure.dpi, box.height * 72 / ax.figure.dpi  # points
    shrink = min(1.0, box_w / (width + 2 * margin), box_h / (height + 2 * margin))
    span_x = max(width + 2 * margin, box_w / shrink)
    span_y = max(height + 2 * margin, box_h / shrink)
    ax.set_xlim(-margin, span_x - margin)
    ax.set_ylim(-span_y + margin, margin)
    text = fs * shrink
    order, stack = [], list(reversed(roots))
    while stack:  # depth-first, parents before children: texts in reading order
        order.append(stack.pop())
        stack.extend(reversed(layers.children[order[-1]]))
    for n in order:
        x, y = pos[n]
        ax.text(x + _PAD * fs, y, labels[n], ha="left", va="center", fontsize=text,
                bbox={"boxstyle": f"round,pad={_PAD}", "fc": _INNER if n in inner else _LEAF,
                      "ec": PATH_COLOUR if n in on_path else "k",
                      "lw": 2.0 if n in on_path else 0.8})
        for k in layers.children[n]:
            _draw_link(ax, (x + size[n][0], y), pos[k], col_x[layers.depth[n]] + cols[
                layers.depth[n]], (n in on_path and k in on_path), edge_labels.get((n, k)), text)
    for n, (x, y) in more_pos.items():
        ax.text(x, y, _more_text(layers.more[n]), ha="left", va="center", fontsize=text,
                style="italic", color="#444444")
        if layers.children[n]:
            _draw_link(ax, (pos[n][0] + size[n][0], pos[n][1]), (x, y),
                       col_x[layers.depth[n]] + cols[layers.depth[n]], False, None, text,
                       style="dotted")
        else:
            ax.plot([x - 22, x - 8], [y, y], color="#555555", lw=0.9, ls="dotted")
            _arrow_head(ax, (x - 2, y), "#555555", 0.9)
    if key:
        ax.legend(handles=[_key_handle(style) for style, _ in key], labels=[t for _, t in key],
                  loc="lower left", fontsize=text, handlelength=2.2, frameon=True,
                  borderaxespad=0.3)
    if title:
        ax.set_title(title, fontsize=text + 1)
    ax.set_axis_off()
    return ax


def _key_handle(style: str) -> Line2D:
    if style == "path":
        return Line2D([], [], color=PATH_COLOUR, lw=2.5)
    if style in ("edge", "dashed", "dotted"):
        return Line2D([], [], color="#555555", lw=1.0,
                      ls={"edge": "-", "dashed": "--", "dotted": ":"}[style])
    return Line2D([], [], ls="none")


def _arrow_head(ax: plt.Axes, tip: tuple[float, float], colour: str, lw: float) -> None:
    """A short horizontal arrow ending at ``tip`` (its head is what shows)."""
    ax.add_patch(FancyArrowPatch((tip[0] - 7, tip[1]), tip, arrowstyle="-|>", color=colour,
                                 lw=lw, shrinkA=0, shrinkB=0, mutation_scale=8, zorder=1))


def _draw_link(ax: plt.Axes, start: tuple[float, float], end: tuple[float, float],
               trunk: float, highlight: bool, label: str | None, font_size: float,
               style: str = "solid") -> None:
    """An elbow arrow from ``start`` (a box's right edge) to ``end`` (the next box's left),
    the vertical part at x = ``trunk``, the label above the last horizontal part."""
    (x0, y0), (x1, y1) = start, end
    colour, lw = (PATH_COLOUR, 2.2) if highlight else ("#555555", 0.9)
    trunk = min(trunk + 6, x1 - 8)
    ax.plot([x0, trunk, trunk, x1 - 6], [y0, y0, y1, y1], color=colour, lw=lw, ls=style,
            solid_capstyle="butt", zorder=1)
    _arrow_head(ax, (x1, y1), colour, lw)
    if label:
        ax.text(x1 - 6, y1 + 1.5, label, ha="right", va="bottom", fontsize=font_size,
                color=colour if highlight else "k")


def draw_decision_tree(tree: InitialStateTree, variables: Sequence | None = None,
                       ax: plt.Axes | None = None, names: dict | None = None,
                       title: str | None = None) -> plt.Axes:
    r"""Draw a decision tree of initial states (Sec. 3.1, Fig. 3.4).

    Internal nodes (blue) show the variable tested at that depth, edges its value, and
    leaves (sand) the leaf's name (the link that graph entries use, e.g. ``node4``), R and
    xi; drawn left to right by :func:`draw_layered`, with a key.

    Parameters
    ----------
    tree : InitialStateTree
    variables : sequence of Variable, optional
        Names and value labels; without them ``x0, x1, ...`` and value indices.
    ax : matplotlib Axes, optional
    names : dict of Leaf to str, optional
        Leaf names (as in the thesis figures).
    title : str, optional

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> t = InitialStateTree(2)
    >>> _ = t.insert((0, 1), R=5.0, alpha=0.1)
    >>> sorted(x.get_text() for x in draw_decision_tree(t).texts)
    ['0', '1', 'R=5 ξ=1', 'x0', 'x1']
    >>> [x.get_text() for x in draw_decision_tree(t).get_legend().texts]
    ['variable tested (blue) -> its value -> next test', 'leaf: R return, ξ weight']
    >>> plt.close("all")
    """
    return _draw_initial_tree(tree.to_networkx(variables, names), ax, title)


def _draw_initial_tree(G: nx.DiGraph, ax: plt.Axes | None, title: str | None) -> plt.Axes:
    """A decision tree of initial states from its networkx form (root ``()``)."""
    labels = {n: d["variable"] if d["kind"] == "dt" else
              "\n".join(filter(None, (d["name"], _values_text(d["R"], d["xi"]))))
              for n, d in G.nodes(data=True)}
    inner = [n for n, d in G.nodes(data=True) if d["kind"] == "dt"]
    return draw_layered(G, labels, ax, roots=[()], inner=inner, title=title,
                        edge_labels={(u, w): str(v) for u, w, v in G.edges(data="value")
                                     if v is not None},
                        key=_TREE_KEY, max_children=6, max_rows=40)


def draw_difference_graph(graph: DifferenceGraph, variables: Sequence | None = None,
                          ax: plt.Axes | None = None, names: dict | None = None,
                          title: str | None = None) -> plt.Axes:
    r"""Draw a state difference graph (Sec. 3.2, Figs. 3.5, 3.6).

    Every box is a graph node ``var:value`` with one line per entry ``(link, R, xi)``;
    arrows are the links between nodes (a chain spells a difference set of several
    variables), laid out left to right in the variable order.

    Parameters
    ----------
    graph : DifferenceGraph
    variables : sequence of Variable, optional
    ax : matplotlib Axes, optional
    names : dict, optional
        Names of entries' links (e.g. ``{leaf: "node4"}``); unnamed links show as "?".
    title : str, optional

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> g = DifferenceGraph()
    >>> _ = g.add(((0, 1), (1, 4)), link="node1", R=3.0)
    >>> [x.get_text() for x in draw_difference_graph(g, names={"node1": "node1"}).texts]
    ['x0:1', 'x1:4\n(node1, R=3 ξ=1)']
    >>> print(*(x.get_text() for x in draw_difference_graph(g).get_legend().texts), sep="\n")
    var:value changed -> the next change of the same set
    (link: leaf of the initial state, R return, ξ weight)

    Without links (every set changes one variable) the key shows no line:

    >>> one = DifferenceGraph()
    >>> _ = one.add(((1, 4),), link="node1", R=3.0)
    >>> print(*(x.get_text() for x in draw_difference_graph(one).get_legend().texts), sep="\n")
    box: var:value, a difference set of one change
    (link: leaf of the initial state, R return, ξ weight)
    >>> plt.close("all")
    """
    return _draw_graph(graph.to_networkx(variables, names), ax, title)


def _draw_graph(G: nx.DiGraph, ax: plt.Axes | None, title: str | None) -> plt.Axes:
    """A state difference graph from its networkx form."""
    labels = {n: "\n".join([f"{d['variable']}:{d['value']}".lstrip(":"),
                            *(f"({e['link']}, {_values_text(e['R'], e['xi'])})"
                              for e in d["entries"])])
              for n, d in G.nodes(data=True)}
    key = _GRAPH_KEY if G.number_of_edges() else _UNLINKED_GRAPH_KEY
    if not len(G):
        G, labels, key = nx.DiGraph(), {"empty": "empty graph"}, ()
        G.add_node("empty")
    return draw_layered(G, labels, ax, title=title, key=key, max_children=6, max_rows=40)


def path_nodes(G: nx.DiGraph, root: Hashable, actions: Sequence[int]) -> list[Hashable]:
    """The nodes of ``G`` reached from ``root`` by following edges whose ``action`` is each
    of ``actions`` in turn (as far as there are such edges), ``root`` first.

    Examples
    --------
    >>> G = nx.DiGraph()
    >>> G.add_edge(0, 1, action=2)
    >>> G.add_edge(1, 2, action=0)
    >>> path_nodes(G, 0, [2, 0, 5])
    [0, 1, 2]
    """
    nodes = [root]
    for action in actions:
        step = [v for v in G.successors(nodes[-1]) if G.edges[nodes[-1], v].get("action")
                == action]
        if not step:
            break
        nodes.append(step[0])
    return nodes


def draw_fest_node(structure: FactoredEST, node: str, ax: plt.Axes | None = None,
                   title: str | None = None) -> plt.Axes:
    """Draw what node ``node`` of a Factored-EST holds: a decision tree of initial states or
    a state difference graph, with the leaf and entry names of the whole structure
    (:meth:`~fest.structures.factored_est.FactoredEST.to_networkx`, as :func:`draw_est`).

    Parameters
    ----------
    structure : FactoredEST
    node : str
        A node id of ``structure.to_networkx()`` of kind "tree" or "graph" (e.g. the second
        of :func:`path_nodes`).
    ax : matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib Axes
    """
    G = structure.to_networkx()
    kind = G.nodes[node]["kind"] if node in G else None
    if kind not in ("tree", "graph"):
        raise InvalidStateError(f"node {node!r} of the Factored-EST holds no tree or graph")
    part = _ordered_subgraph(G, [n for n in G if isinstance(n, tuple) and n[0] == node],
                             lambda n: n[1])
    return (_draw_initial_tree if kind == "tree" else _draw_graph)(part, ax, title)


def _ordered_subgraph(G: nx.DiGraph, nodes: Sequence[Hashable],
                      rename: Callable[[Hashable], Hashable] = lambda n: n,
                      edges: Sequence[tuple[Hashable, Hashable]] | None = None) -> nx.DiGraph:
    """A copy of ``G`` on ``nodes``, in their order, and on ``edges`` (default: every edge
    between them), each node renamed by ``rename``.

    Not ``G.subgraph``: a view on a small node set iterates that set, whose order depends on
    the hash seed, and the layout follows node order.
    """
    keep = set(nodes)
    edges = [(u, v) for u, v in G.edges(nodes) if v in keep] if edges is None else edges
    part = nx.DiGraph()
    part.add_nodes_from((rename(n), G.nodes[n]) for n in nodes if n in G)
    part.add_edges_from((rename(u), rename(v), G.edges[u, v]) for u, v in edges)
    return part


def _est_labels(structure, variables: Sequence | None, max_lines: int,
                names: Mapping | None = None) -> tuple[nx.DiGraph, dict, dict]:
    """(skeleton DiGraph, node labels, edge ``(action, psi)``) of an EST or a Factored-EST."""
    G = structure.to_networkx()
    if "mode" not in G.graph:  # an ExtendedSequenceTree: node 0 is the root
        labels = {n: "\n".join(_clip([f"{state_text(s, variables)} {_values_text(R, xi)}"
                                      for s, (xi, R) in sorted(d["continuation"].items())],
                                     max_lines)) or "root"
                  for n, d in G.nodes(data=True)}
        return G, labels, {(u, v): (d["action"], d["psi"]) for u, v, d in G.edges(data=True)}
    kinds = nx.get_node_attributes(G, "kind")
    # the leaf names asked for, by initial state; entries link to leaves by these names
    rename = {d["name"]: names[tuple(d["state"])] for _, d in G.nodes(data=True)
              if d["kind"] == "leaf" and names and tuple(d["state"]) in names}
    actions = [(u, v) for u, v, k in G.edges(data="kind") if k == "action"]
    skeleton = _ordered_subgraph(G, ["root", *dict.fromkeys(n for e in actions for n in e)],
                                 edges=actions)
    skeleton.add_node("root")
    labels = {"root": "root"}
    for n in skeleton:
        if kinds[n] == "tree":
            lines = [f"{rename.get(d['name'], d['name'])} {state_text(d['state'], variables)} "
                     f"{_values_text(d['R'], d['xi'])}"
                     for m, d in G.nodes(data=True) if d["kind"] == "leaf" and m[0] == n]
            labels[n] = "\n".join(["decision tree", *_clip(lines, max_lines)])
        elif kinds[n] == "graph":
            lines = []
            for m in (m for m in G.successors(n) if G.edges[n, m]["kind"] == "contains"):
                d = G.nodes[m]
                head = f"{d['variable']}:{d['value']}".lstrip(":")
                after = [G.nodes[t] for t in G.successors(m)]
                lines += [f"{head} → " + ", ".join(f"{t['variable']}:{t['value']}"
                                                   for t in after)] if after else []
                lines += [f"{head} ({rename.get(e['link'], e['link'])}) "
                          f"{_values_text(e['R'], e['xi'])}"
                          for e in d["entries"]]
            labels[n] = "\n".join(_clip(lines, max_lines))
    return skeleton, labels, {(u, v): (G.edges[u, v]["action"], G.edges[u, v]["psi"])
                              for u, v in skeleton.edges}


def draw_est(structure, ax: plt.Axes | None = None, variables: Sequence | None = None,
             actions: Sequence[str] | None = None, max_lines: int = 8,
             path: Sequence[int] = (), title: str | None = None,
             names: Mapping | None = None) -> plt.Axes:
    r"""Draw an Extended Sequence Tree or a Factored-EST (Sec. 2.3.1, Fig. 3.3).

    Drawn left to right by :func:`draw_layered`, with a key; edges show the action and
    its psi. For an :class:`~fest.structures.est.ExtendedSequenceTree`
    every node lists its continuation ``<state> R xi``. For a
    :class:`~fest.structures.factored_est.FactoredEST` the root's children list the leaves of their
    decision tree (``node1 <state> R xi``) and every deeper node its difference graph:
    ``var:value (link) R xi`` per entry and ``var:value → next`` per link; the leaf and
    entry names are those of :meth:`FactoredEST.to_networkx` unless ``names`` renames the
    leaves.

    Parameters
    ----------
    structure : ExtendedSequenceTree or FactoredEST
    ax : matplotlib Axes, optional
    variables : sequence of Variable, optional
        Value labels; default the structure's own ``variables`` (Factored-EST), if any.
    actions : sequence of str, optional
        Action names (e.g. ``env.actions``); default ``a0, a1, ...``.
    max_lines : int
        Lines per node; longer contents end with "… +n more".
    path : sequence of int
        Actions from the root (e.g. those a cursor took): their edges are highlighted and
        kept when the drawing is cut (:func:`draw_layered` shows the first levels that fit).
    title : str, optional
    names : mapping {initial state: str}, optional
        Factored-EST only: the name of the leaf of each of these initial states (a state is
        a tuple of value indices), also where an entry links to it (e.g. the names of the
        histories, so that drawings of one notebook agree); other leaves keep theirs.

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> from fest import ExtendedSequenceTree, Settings
    >>> from fest.structures.history import History
    >>> est = ExtendedSequenceTree(Settings(gamma=0.5))
    >>> est.add_history(History([(0,), (1,), (2,)], [1, 0], [0.0, 4.0]))
    >>> [x.get_text() for x in draw_est(est, actions=["left", "right"]).texts]
    ['root', 'right ψ=1', '<0> R=2 ξ=1', 'left ψ=1', '<1> R=4 ξ=1']
    >>> plt.close("all")
    """
    if variables is None:
        variables = getattr(structure, "variables", None)
    G, labels, edges = _est_labels(structure, variables, max_lines, names)
    root = 0 if 0 in G else "root"
    nodes = path_nodes(G, root, path)
    return draw_layered(
        G, labels, ax, roots=[root], path=nodes if len(nodes) > 1 else (), title=title,
        edge_labels={e: f"{_action_text(a, actions)} ψ={psi:.3g}" for e, (a, psi) in edges.items()},
        key=[("edge", "action ψ: the edge and its weight (times seen, decayed)"),
             *([("path", "the path the cursor follows")] if len(nodes) > 1 else []),
             ("", "<state>: values in variable order; R return, ξ weight")])
