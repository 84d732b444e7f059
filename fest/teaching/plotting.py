"""Drawings for the notebooks: MDP graphs, convergence curves and structure layouts.

Every function draws into a matplotlib Axes (made if not given) and returns it, so notebooks
can compose figures; nothing here computes results, it only shows what the library computed.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence

import matplotlib.pyplot as plt
import networkx as nx
import numpy as np

from fest.checks import is_real
from fest.errors import InvalidActionError, InvalidStateError
from fest.models.factored import FactoredMDP, Tree
from fest.models.mdp import MDP
from fest.structures.diff_graph import DifferenceGraph
from fest.structures.initial_tree import InitialStateTree, value_label

__all__ = [
    "draw_dbn",
    "draw_decision_tree",
    "draw_difference_graph",
    "draw_est",
    "draw_mdp",
    "draw_tree",
    "hierarchy_layout",
    "leaf_text",
    "plot_convergence",
    "plot_grid_values",
    "state_text",
]


def _axes(ax: plt.Axes | None, figsize: tuple[float, float] = (6, 4)) -> plt.Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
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
    nx.draw_networkx_labels(G, pos, ax=ax)
    loops = [e for e in G.edges if e[0] == e[1]]
    nx.draw_networkx_edges(G, pos, edgelist=[e for e in G.edges if e[0] != e[1]], ax=ax,
                           arrows=True, arrowsize=15, node_size=900,
                           connectionstyle="arc3,rad=0.12")
    nx.draw_networkx_edges(G, pos, edgelist=loops, ax=ax, arrows=True, node_size=900)
    nx.draw_networkx_edge_labels(G, pos, {e: "\n".join(v) for e, v in labels.items()
                                          if e[0] != e[1]}, ax=ax, font_size=7,
                                 connectionstyle="arc3,rad=0.12")
    for (s, _), text in ((e, "\n".join(v)) for e, v in labels.items() if e[0] == e[1]):
        x, y = pos[s]
        ax.annotate("loop " + text, (x, y), xytext=(0, 24), textcoords="offset points",
                    ha="center", fontsize=7)
    ax.set_axis_off()
    return ax


def plot_convergence(deltas: Sequence[float] | dict[str, Sequence[float]],
                     ax: plt.Axes | None = None, theta: float | None = None) -> plt.Axes:
    """Largest value change per sweep on a log scale (one curve per named run)."""
    ax = _axes(ax)
    runs = deltas if isinstance(deltas, dict) else {"": deltas}
    for name, d in runs.items():
        ax.semilogy(np.arange(1, len(d) + 1), np.maximum(np.asarray(d, dtype=float), 1e-300),
                    marker=".", label=name or None)
    if theta is not None:
        ax.axhline(theta, color="grey", ls="--", lw=1, label=f"theta = {theta:g}")
    ax.set_xlabel("sweep")
    ax.set_ylabel("max |V_new - V_old|")
    if any(runs) or theta is not None:
        ax.legend()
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


def _tidy_layout(G: nx.DiGraph, text: dict[int, str],
                 horizontal: bool) -> dict[int, tuple[float, float]]:
    """Positions of a tree (root 0): leaves side by side in depth-first order, each given
    room for its text, a parent centred over its children, one level per depth."""
    pos: dict[int, tuple[float, float]] = {}
    edge = 0.0

    def room(n: int) -> float:
        lines = text[n].split("\n")
        return max(1.0, 0.6 * len(lines)) if horizontal \
            else max(1.0, max(map(len, lines)) / 7)

    def place(n: int, depth: int) -> float:
        nonlocal edge
        kids = list(G.successors(n))
        if kids:
            xs = [place(k, depth + 1) for k in kids]
            x = (xs[0] + xs[-1]) / 2
        else:
            width = room(n)
            x, edge = edge + width / 2, edge + width
        pos[n] = (depth, -x) if horizontal else (x, -depth)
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
        Root on the left, leaves in a column on the right: for trees with many leaves
        (give the Axes a tall figure, about 0.4 inch per leaf).
    digits : int
        Significant digits of numeric leaves.
    font_size : float
        Of the node and edge labels, in points.
    """
    ax = _axes(ax, (6, 4))
    G = tree.to_networkx()
    leaves = [n for n, d in G.nodes(data=True) if d["leaf"]]
    inner = [n for n in G if n not in leaves]
    text = {n: leaf_text(G.nodes[n]["data"], digits) for n in leaves}
    pos = _tidy_layout(G, text, horizontal)
    nx.draw_networkx_nodes(G, pos, nodelist=inner, ax=ax, node_color="#aed6f1",
                           node_size=900, edgecolors="k")
    nx.draw_networkx_labels(G, pos, {n: G.nodes[n]["label"] for n in inner}, ax=ax,
                            font_size=font_size)
    # a leaf is its text in a box (as large as the text); arrows stop at the box
    nx.draw_networkx_labels(G, pos, text, ax=ax, font_size=font_size,
                            bbox={"boxstyle": "square,pad=0.4", "fc": "#fdebd0", "ec": "k"})
    for n in leaves:
        lines = text[n].split("\n")
        half = (max(map(len, lines)) * 0.3 if horizontal else len(lines) * 0.6) * font_size
        nx.draw_networkx_edges(G, pos, edgelist=list(G.in_edges(n)), ax=ax, arrows=True,
                               node_size=900, min_target_margin=half + 0.4 * font_size + 2)
    nx.draw_networkx_edges(G, pos, edgelist=[e for e in G.edges if e[1] in inner], ax=ax,
                           arrows=True, node_size=900)
    nx.draw_networkx_edge_labels(G, pos, nx.get_edge_attributes(G, "label"), ax=ax,
                                 font_size=font_size)
    if title:
        ax.set_title(title)
    ax.set_axis_off()
    return ax


def draw_dbn(fmdp: FactoredMDP, action: str, ax: plt.Axes | None = None) -> plt.Axes:
    """Draw the DBN of ``action`` (Sec. 2.4.1): variables at t on the left, t+1 on the right.

    An arrow X_t -> Y_t+1 means the CPT tree of Y under the action tests X; a variable
    without a CPT persists (its only parent is itself, drawn dashed).
    """
    if action not in fmdp.actions:
        raise InvalidActionError(f"unknown action {action!r}; expected one of {list(fmdp.actions)}")
    ax = _axes(ax, (5, 0.6 * len(fmdp.variables) + 1))
    dbn = fmdp.dbns[fmdp.actions.index(action)]
    G = nx.DiGraph()
    pos = {}
    names = [v.name for v in fmdp.variables]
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
    nx.draw_networkx_nodes(G, pos, ax=ax, node_color="#aed6f1", node_size=900, edgecolors="k")
    nx.draw_networkx_labels(G, pos, {n: n[0] + ("'" if n[1] == "t+1" else "") for n in G},
                            ax=ax, font_size=8)
    nx.draw_networkx_edges(G, pos, edgelist=solid, ax=ax, arrows=True, node_size=900)
    nx.draw_networkx_edges(G, pos, edgelist=dashed, ax=ax, arrows=True, node_size=900,
                           style="dashed", edge_color="grey")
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
_BOX = {"boxstyle": "round,pad=0.3", "fc": "#fdebd0", "ec": "k", "lw": 0.8}
_INNER_BOX = {"boxstyle": "circle,pad=0.3", "fc": "#aed6f1", "ec": "k", "lw": 0.8}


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


def _draw_boxes(G: nx.DiGraph, pos: dict, labels: dict, ax: plt.Axes,
                edge_labels: dict | None = None, inner: Sequence | None = None) -> None:
    """Nodes as text boxes (circles for ``inner``), arrows between them, edge labels."""
    inner = set(inner or ())
    nx.draw_networkx_edges(G, pos, ax=ax, arrows=True, arrowsize=12, node_size=700,
                           edge_color="#555555")
    for bbox, nodes in ((_BOX, [n for n in G if n not in inner]),
                        (_INNER_BOX, [n for n in G if n in inner])):
        if nodes:
            nx.draw_networkx_labels(G, pos, {n: labels[n] for n in nodes}, ax=ax,
                                    font_size=7, bbox=bbox)
    if edge_labels:
        nx.draw_networkx_edge_labels(G, pos, edge_labels, ax=ax, font_size=7, rotate=False,
                                     bbox={"fc": "white", "ec": "none", "alpha": 0.8})
    xs = [x for x, _ in pos.values()] or [0.0]
    ys = [y for _, y in pos.values()] or [0.0]
    ax.set_xlim(min(xs) - 0.6, max(xs) + 0.6)
    ax.set_ylim(min(ys) - 0.6, max(ys) + 0.6)
    ax.set_axis_off()


def draw_decision_tree(tree: InitialStateTree, variables: Sequence | None = None,
                       ax: plt.Axes | None = None, names: dict | None = None,
                       title: str | None = None) -> plt.Axes:
    r"""Draw a decision tree of initial states (Sec. 3.1, Fig. 3.4).

    Internal nodes (circles) show the variable tested at that depth, edges its value, and
    leaves (boxes) the leaf's name (the link that graph entries use, e.g. ``node4``), R and
    xi. The layout is :func:`hierarchy_layout`, so the same tree is drawn the same way.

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
    >>> plt.close("all")
    """
    G = tree.to_networkx(variables, names)
    ax = _axes(ax, (max(4.0, 1.3 * max(len(tree), 1)), 1.1 * tree.n_variables + 1.5))
    labels = {n: d["variable"] if d["kind"] == "dt" else
              "\n".join(filter(None, (d["name"], _values_text(d["R"], d["xi"]))))
              for n, d in G.nodes(data=True)}
    inner = [n for n, d in G.nodes(data=True) if d["kind"] == "dt"]
    _draw_boxes(G, hierarchy_layout(G, root=()), labels, ax,
                {(u, w): str(v) for u, w, v in G.edges(data="value")}, inner)
    if title:
        ax.set_title(title)
    return ax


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
    >>> plt.close("all")
    """
    G = graph.to_networkx(variables, names)
    ax = _axes(ax, (max(3.0, 2.2 * max(len(graph), 1)), 2.5))
    labels = {n: "\n".join([f"{d['variable']}:{d['value']}".lstrip(":"),
                            *(f"({e['link']}, {_values_text(e['R'], e['xi'])})"
                              for e in d["entries"])])
              for n, d in G.nodes(data=True)}
    _draw_boxes(G, hierarchy_layout(G, horizontal=True), labels, ax)
    if not len(graph):
        ax.text(0.5, 0.5, "empty graph", ha="center", va="center", transform=ax.transAxes)
    if title:
        ax.set_title(title)
    return ax


def _est_labels(structure, variables: Sequence | None,
                max_lines: int) -> tuple[nx.DiGraph, dict, dict]:
    """(skeleton DiGraph, node labels, edge ``(action, psi)``) of an EST or a Factored-EST."""
    G = structure.to_networkx()
    if "mode" not in G.graph:  # an ExtendedSequenceTree: node 0 is the root
        labels = {n: "\n".join(_clip([f"{state_text(s, variables)} {_values_text(R, xi)}"
                                      for s, (xi, R) in sorted(d["continuation"].items())],
                                     max_lines)) or "root"
                  for n, d in G.nodes(data=True)}
        return G, labels, {(u, v): (d["action"], d["psi"]) for u, v, d in G.edges(data=True)}
    kinds = nx.get_node_attributes(G, "kind")
    skeleton = G.edge_subgraph((u, v) for u, v, k in G.edges(data="kind") if k == "action")
    skeleton = nx.DiGraph(skeleton)
    skeleton.add_node("root")
    labels = {"root": "root"}
    for n in skeleton:
        if kinds[n] == "tree":
            lines = [f"{d['name']} {state_text(d['state'], variables)} "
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
                lines += [f"{head} ({e['link']}) {_values_text(e['R'], e['xi'])}"
                          for e in d["entries"]]
            labels[n] = "\n".join(_clip(lines, max_lines))
    return skeleton, labels, {(u, v): (G.edges[u, v]["action"], G.edges[u, v]["psi"])
                              for u, v in skeleton.edges}


def draw_est(structure, ax: plt.Axes | None = None, variables: Sequence | None = None,
             actions: Sequence[str] | None = None, max_lines: int = 8) -> plt.Axes:
    r"""Draw an Extended Sequence Tree or a Factored-EST (Sec. 2.3.1, Fig. 3.3).

    Edges show the action and its psi. For an :class:`~fest.structures.est.ExtendedSequenceTree`
    every node lists its continuation ``<state> R xi``. For a
    :class:`~fest.structures.factored_est.FactoredEST` the root's children list the leaves of their
    decision tree (``node1 <state> R xi``) and every deeper node its difference graph:
    ``var:value (link) R xi`` per entry and ``var:value → next`` per link; the leaf and
    entry names are those of :meth:`FactoredEST.to_networkx`.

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
    ['root', '<0> R=2 ξ=1', '<1> R=4 ξ=1', 'right\nψ=1', 'left\nψ=1']
    >>> plt.close("all")
    """
    if variables is None:
        variables = getattr(structure, "variables", None)
    G, labels, edges = _est_labels(structure, variables, max_lines)
    pos = hierarchy_layout(G, root=0 if 0 in G else "root", horizontal=True)
    depth = max((x for x, _ in pos.values()), default=0)
    rows = max((-y for _, y in pos.values()), default=1)
    ax = _axes(ax, (3.2 * (depth + 1), max(3.0, 1.2 * rows)))
    _draw_boxes(G, pos, labels, ax,
                {e: f"{_action_text(a, actions)}\nψ={psi:.3g}" for e, (a, psi) in edges.items()})
    return ax
