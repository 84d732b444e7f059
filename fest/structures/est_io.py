"""Restoring and exporting an EST: what loading and drawing need, apart from Alg. 5.

:class:`ESTIO` is a base of :class:`~fest.structures.est.ExtendedSequenceTree`:
:meth:`ESTIO.restore_child` rebuilds a saved tree node by node (:mod:`fest.serialize` calls
it) and :meth:`ESTIO.to_networkx` draws it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any

import networkx as nx

from fest.errors import InvalidModelError
from fest.structures.decay import Saved, restore

__all__ = ["ESTIO"]

State = tuple[int, ...]


class ESTIO:
    """Restore and export methods of :class:`~fest.structures.est.ExtendedSequenceTree`."""

    # what the tree provides (declared for the type checker)
    _units: int
    _new_child: Callable[[Any, int], Any]
    _new_tuple: Callable[[Any, State, float], Any]
    _walk: Callable[[], Iterator[tuple[tuple[int, ...], float, Any]]]

    def restore_child(self, parent: Any, action: int, psi: Saved,
                      continuation: Sequence[tuple[State, Saved, float]]) -> Any:
        """Rebuild one stored node below ``parent`` (loading a saved tree).

        Parameters
        ----------
        parent : ESTNode
            The root or a node restored before.
        action : int
            The action of the new edge.
        psi : Saved
            The edge's psi (:attr:`clock` must be restored first under lazy decay).
        continuation : sequence of (state, Saved, float)
            The tuples ``<s, xi, R>`` of the node, in their stored order.

        Returns
        -------
        ESTNode

        Raises
        ------
        InvalidModelError
            If ``parent`` has an edge ``action`` already, the continuation is empty or
            repeats a state, or a value does not fit the decay
            (:func:`fest.structures.decay.restore`).
        """
        if action in parent.children:
            raise InvalidModelError(f"action {action} appears twice under one node")
        if not continuation:
            raise InvalidModelError("a node without continuation is never stored")
        node = self._new_child(parent, action)
        self._units += 3
        restore(parent.children[action], "psi", psi)
        for state, xi, R in continuation:
            if state in node.continuation:
                raise InvalidModelError(f"state {state} appears twice in a continuation")
            entry = node.continuation[state] = self._new_tuple(node, state, float(R))
            self._units += len(state) + 2
            restore(entry, "xi", xi)
        return node

    def to_networkx(self) -> nx.DiGraph:
        """The tree as a DiGraph: node 0 is the root; nodes carry ``continuation`` (a dict
        state -> (xi, R)) and ``sequence`` (the action path); edges carry ``action``, ``psi``.

        Examples
        --------
        >>> from fest.settings import Settings
        >>> from fest.structures.est import ExtendedSequenceTree
        >>> from fest.structures.history import History
        >>> est = ExtendedSequenceTree(Settings())
        >>> est.add_history(History([(0,), (1,), (2,)], [2, 0], [0.0, 1.0]))
        >>> g = est.to_networkx()
        >>> sorted(g.edges(data="action"))
        [(0, 1, 2), (1, 2, 0)]
        """
        g = nx.DiGraph()
        g.add_node(0, continuation={}, sequence=())
        ids = {(): 0}
        for path, psi, node in sorted(self._walk(), key=lambda item: (len(item[0]), item[0])):
            ids[path] = len(ids)
            g.add_node(ids[path], sequence=path,
                       continuation={s: (e.xi, e.R) for s, e in node.continuation.items()})
            g.add_edge(ids[path[:-1]], ids[path], action=path[-1], psi=psi)
        return g
