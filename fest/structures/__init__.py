"""Structures: histories, Extended Sequence Trees and Factored-EST (thesis Ch. 3).

Histories of events and their probable and factored forms (Alg. 8, 11); the Extended
Sequence Tree (:class:`ExtendedSequenceTree`, Alg. 5); decision trees of initial states and
state difference graphs (Sec. 3.1-3.2, Alg. 9, 10); Factored-EST (:class:`FactoredEST`,
Alg. 12, 15), and their compact read-only copies (:mod:`fest.structures.packed`). Both
trees decay their eligibilities eagerly (the reference) or lazily (:mod:`fest.structures.decay`,
docs/internals.md#decay).
"""

from __future__ import annotations

from fest.structures.decay import DECAY_MODES, LazyDecay
from fest.structures.delta_starts import DeltaStarts
from fest.structures.diff_graph import DifferenceGraph
from fest.structures.est import Cursor, ExtendedSequenceTree, update_tree
from fest.structures.factored_est import MODES, STARTS, FactoredEST, conflation_share
from fest.structures.factored_parts import FactoredCursor
from fest.structures.history import (
    FactoredHistory,
    History,
    ProbableHistories,
    apply_diff,
    check_history,
    history_diff,
    probable_histories,
    probable_paths,
    state_diff,
)
from fest.structures.initial_tree import InitialStateTree
from fest.structures.packed import PackedEST, PackedFactoredEST
from fest.structures.sequence import SequenceStructure, deep_sizeof

__all__ = [
    "DECAY_MODES",
    "MODES",
    "STARTS",
    "Cursor",
    "DeltaStarts",
    "DifferenceGraph",
    "ExtendedSequenceTree",
    "FactoredCursor",
    "FactoredEST",
    "FactoredHistory",
    "History",
    "InitialStateTree",
    "LazyDecay",
    "PackedEST",
    "PackedFactoredEST",
    "ProbableHistories",
    "SequenceStructure",
    "apply_diff",
    "check_history",
    "conflation_share",
    "deep_sizeof",
    "history_diff",
    "probable_histories",
    "probable_paths",
    "state_diff",
    "update_tree",
]
