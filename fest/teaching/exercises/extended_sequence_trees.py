"""Exercise checks of notebook 04 (Extended Sequence Trees): probable histories, ADD-HISTORY on a
dict-based EST and the returns an EST stores.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fest.checks import check_int
from fest.settings import Settings
from fest.structures.est import ExtendedSequenceTree
from fest.structures.history import (
    History,
    probable_histories,
)
from fest.teaching.exercises.base import (
    Case,
    Verdict,
    as_float,
    check_function,
    random_histories,
)

__all__ = ["check_add_history_fn", "check_est_stored_return", "check_probable_histories_fn"]

Paths = dict[tuple[int, ...], tuple[int, ...]]


def check_est_stored_return(histories, settings, sequence: object, state: object,
                            answer: object) -> Verdict:
    """Exercise: the R an EST stores for ``state`` under an action sequence after some adds.

    The reference adds ``histories`` in order to a fresh
    :class:`fest.structures.est.ExtendedSequenceTree` (Alg. 5 ADD-HISTORY) and reads
    :meth:`~fest.structures.est.ExtendedSequenceTree.paths`.
    """
    name = "stored return"
    est = ExtendedSequenceTree(settings)
    for h in histories:
        est.add_history(h)
    sequence, state = tuple(sequence), tuple(state)  # type: ignore[arg-type]
    stored = est.paths().get(sequence, (0.0, {}))[1].get(state)
    if stored is None:
        return Verdict(name, False, f"the EST stores nothing for {state} after {sequence}",
                       "pick a sequence and state that the histories contain")
    expected = stored[1]
    value = as_float(answer)
    if value is None:
        return Verdict(name, False, f"expected a number, got {answer!r}")
    if abs(value - expected) <= 1e-6:
        return Verdict(name, True, f"R of {state} after the sequence {sequence} is {expected:g}")
    k = len(sequence)  # the tuple of s_{k-1} sits in the node reached by actions[:k]
    returns = [h.returns(settings.gamma)[k - 1] for h in histories
               if tuple(h.actions[:k]) == sequence and h.states[k - 1] == state]
    hint = "the first add stores R_i; each later one moves R by alpha (R_i - R)"
    if returns and abs(value - float(np.mean(returns))) <= 1e-6:
        hint = "R is not the mean of the returns: it moves by alpha (R_i - R) per add"
    elif returns and abs(value - returns[-1]) <= 1e-6:
        hint = "the last add does not replace R: it moves it by alpha (R_i - R)"
    return Verdict(name, False, f"got {value:g}, not the stored R", hint)


def _best_paths(history: History, gamma: float, *, strict: bool = True) -> Paths:
    """Alg. 11 written out, as ``{state: actions}``; ``strict=False`` is the usual slip of
    replacing a stored path on a tie too."""
    S, A, r = history.states, history.actions, history.rewards
    best: dict[tuple[int, ...], tuple[int, ...]] = {}
    R: dict[tuple[int, ...], float] = {}
    for i in range(len(A) - 1, -1, -1):
        last = i == len(A) - 1
        value = r[i] + (0.0 if last else gamma * R[S[i + 1]])
        if S[i] not in R or value > R[S[i]] or (not strict and value == R[S[i]]):
            best[S[i]] = (A[i], *(() if last else best[S[i + 1]]))
            R[S[i]] = value
    return best


def _as_paths(history: History, gamma: float) -> Paths:
    return {p.states[0]: tuple(p.actions) for p in probable_histories(history, gamma)}


def _read_paths(out: object, case: Case) -> Paths:
    if isinstance(out, list) and all(isinstance(p, History) for p in out):
        out = {p.states[0]: p.actions for p in out}
    if not isinstance(out, dict):
        raise ValueError(f"expected a dict state -> list of actions, got {type(out).__name__}")
    try:
        return {tuple(int(v) for v in s): tuple(int(a) for a in acts)
                for s, acts in out.items()}
    except (TypeError, ValueError):
        raise ValueError("keys must be states (tuples of ints) and values lists of action "
                         "indices") from None


def check_probable_histories_fn(probable: Callable[[History, float], object],
                                n_cases: int = 20, seed: int = 0) -> Verdict:
    """Exercise: write ``probable(history, gamma)``, GENERATE-PROBABLE-HISTORIES (Alg. 11).

    The function returns ``{state: [actions]}``: for every state that has an action in the
    history, the actions of its best path to the final state (scanning from the end, a
    state's path is replaced only by one of strictly higher discounted return). A list of
    :class:`~fest.structures.history.History` as the library returns is accepted too. The
    reference is :func:`fest.structures.history.probable_histories`, on ``n_cases`` seeded
    random histories whose states recur, plus a history without steps, one step, and a
    loop that pays.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    histories = [*random_histories(rng, n, 1), History([(0,)], [], []),
                 History([(0,), (1,)], [2], [1.0]),
                 History([(0,), (1,), (0,), (2,)], [0, 1, 2], [0.0, 3.0, 0.0])]
    labels = [f"random history {i + 1}" for i in range(n)] + \
        ["a history without steps", "one step", "a loop that pays"]
    cases = []
    for label, h in zip(labels, histories, strict=True):
        gamma = float(rng.choice([0.5, 0.9]))
        ref = _as_paths(h, gamma)
        first = {s: tuple(h.actions[h.states.index(s):]) for s in ref}
        last = {s: tuple(h.actions[len(h.actions) - 1 - h.states[-2::-1].index(s):])
                for s in ref}
        cases.append(Case(f"{label} (gamma {gamma:g})", (h, gamma), ref, {
            "a tie does not replace the stored path: only a strictly higher return does "
            "(line 5)": _best_paths(h, gamma, strict=False),
            "that is the history from each state's first visit: Alg. 11 jumps to a later "
            "visit of the state when its path returns more": first,
            "that is the history from each state's last visit: an earlier visit keeps its "
            "path when that path returns strictly more": last,
            "compare discounted returns: r + gamma * R(s'), not plain sums of rewards":
                _as_paths(h, 1.0),
            "the last step is missing: a path runs to the final state":
                {s: p[:-1] for s, p in ref.items()},
            "off by one: the path of s_i starts with a_i, the action taken in s_i":
                {s: p[1:] for s, p in ref.items()},
            "your dict is empty: every state with an action in the history has a path":
                {} if ref else None,
        }))
    return check_function(
        "probable histories", probable, cases,
        usage="call it as probable(history, gamma) and return {state: [actions]}",
        read=_read_paths, what="every state's best path",
        otherwise="none of the usual slips explains it: work out the best paths of a "
                  "three-step history by hand and compare",
        passed=f"every state's best path matches Alg. 11 on {n + 3} histories")


#: A dict-based EST as the ADD-HISTORY exercise builds it: a node is
#: ``{"edges": {action: {"psi": psi, "node": child}}, "cont": {state: {"xi": xi, "R": R}}}``.
DictNode = dict[str, dict]
Stored = dict[tuple[int, ...], tuple[float, dict[tuple[int, ...], tuple[float, float]]]]


def _add_written_out(root: DictNode, history: History, gamma: float, alpha: float, *,
                     slip: str = "") -> None:
    """ADD-HISTORY (Sec. 2.3.1) on a dict-based EST, with one of the usual slips when
    ``slip`` names it."""
    R = history.returns(1.0 if slip == "undiscounted" else gamma)
    node = root
    for i, (s, a) in enumerate(zip(history.states, history.actions, strict=False)):
        here = root if slip == "from the root" else node
        edge = here["edges"].get(a)
        if edge is None:
            edge = here["edges"][a] = {"psi": 0.0, "node": {"edges": {}, "cont": {}}}
        if not (slip == "psi once" and edge["psi"] > 0):
            edge["psi"] += 1.0
        node = edge["node"]
        stored = node["cont"].get(s)
        if stored is None:
            node["cont"][s] = {"xi": 1.0, "R": R[i]}
        elif slip == "replace":
            stored["xi"], stored["R"] = stored["xi"] + 1.0, R[i]
        elif slip != "first only":
            stored["xi"] += 1.0
            stored["R"] += alpha * (R[i] - stored["R"])


def _stored(root: object) -> Stored:
    """The dict-based EST as ``ExtendedSequenceTree.paths()`` gives it, or ValueError."""
    out: Stored = {}

    def walk(node: object, path: tuple[int, ...]) -> None:
        if not (isinstance(node, dict) and isinstance(node.get("edges"), dict)
                and isinstance(node.get("cont"), dict)):
            raise ValueError('a node must be a dict {"edges": {...}, "cont": {...}}')
        for a, edge in node["edges"].items():
            if not (isinstance(edge, dict) and {"psi", "node"} <= set(edge)):
                raise ValueError('an edge must be a dict {"psi": ..., "node": ...}')
            child, here = edge["node"], (*path, int(a))
            walk(child, here)
            try:
                cont = {tuple(int(v) for v in s): (float(t["xi"]), float(t["R"]))
                        for s, t in child["cont"].items()}
            except (TypeError, KeyError, ValueError):
                raise ValueError('a continuation must map a state to {"xi": ..., "R": ...}'
                                 ) from None
            out[here] = (float(edge["psi"]), cont)

    walk(root, ())
    return out


def _close(got: Stored, want: Stored) -> bool:
    if got.keys() != want.keys():
        return False
    for path, (psi, cont) in want.items():
        psi2, cont2 = got[path]
        if abs(psi - psi2) > 1e-9 or cont.keys() != cont2.keys():
            return False
        if any(abs(a - b) > 1e-9 for s in cont for a, b in zip(cont[s], cont2[s], strict=True)):
            return False
    return True


def check_add_history_fn(add_history: Callable[[DictNode, History, float, float], object],
                         n_cases: int = 12, seed: int = 0) -> Verdict:
    """Exercise: write ``add_history(root, history, gamma, alpha)``, ADD-HISTORY (Sec. 2.3.1,
    Alg. 5 line 4) on a dict-based EST.

    A node is ``{"edges": {action: {"psi": psi, "node": child}}, "cont": {state: {"xi": xi,
    "R": R}}}``; the function changes the tree in place. The check adds several seeded random
    histories (states recur, actions repeat) one after the other to an empty root
    ``{"edges": {}, "cont": {}}`` and compares every edge's psi and every tuple's xi and R
    with :class:`fest.structures.est.ExtendedSequenceTree` after the same adds
    (:meth:`~fest.structures.est.ExtendedSequenceTree.paths`), on ``n_cases`` cases.

    Raises
    ------
    InvalidSettingsError
        If ``n_cases`` is not an integer >= 1.
    """
    n = check_int("n_cases", n_cases, minimum=1)
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(n):
        gamma, alpha = float(rng.choice([0.5, 0.9])), float(rng.choice([0.25, 0.5]))
        histories = random_histories(rng, int(rng.integers(2, 5)), 1)
        if k % 2:  # the same history twice: every edge and tuple is met again
            histories.append(histories[0])
        tree = ExtendedSequenceTree(Settings(alpha=alpha, gamma=gamma))
        for h in histories:
            tree.add_history(h)

        def slipped(slip: str, hs: list[History] = histories, g: float = gamma,
                    a: float = alpha) -> Stored:
            root: DictNode = {"edges": {}, "cont": {}}
            for h in hs:
                _add_written_out(root, h, g, a, slip=slip)
            return _stored(root)

        cases.append(Case(
            f"case {k + 1}, {len(histories)} histories (gamma {gamma:g}, alpha {alpha:g})",
            (histories, gamma, alpha), tree.paths(), {
                "R moves by alpha (R_i - R) when the tuple is there; it is not replaced":
                    slipped("replace"),
                "a tuple met again gets xi + 1 and its R moves by alpha (R_i - R)":
                    slipped("first only"),
                "an existing edge gets psi + 1 each time a history passes it":
                    slipped("psi once"),
                "R_i is the discounted return from s_i: r_i + gamma r_(i+1) + ...":
                    slipped("undiscounted"),
                "walk down: the edge of a_i leaves the node reached by the actions before "
                "it, not the root": slipped("from the root"),
                "the root is still empty: each step of a history adds or passes an edge": {},
            }))

    def run(histories: list[History], gamma: float, alpha: float) -> DictNode:
        root: DictNode = {"edges": {}, "cont": {}}
        for h in histories:
            add_history(root, h, gamma, alpha)
        return root

    return check_function(
        "ADD-HISTORY", run, cases,
        usage='call it as add_history(root, history, gamma, alpha); it changes root in place',
        read=lambda out, case: _stored(out), same=_close,
        what="the EST after these adds (psi, xi and R of every edge and tuple)",
        otherwise="none of the usual slips explains it: add one two-step history by hand "
                  "and compare every psi, xi and R",
        passed=f"psi, xi and R of every edge and tuple match ADD-HISTORY on {n} cases",
        student=add_history)
