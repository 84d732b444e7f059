"""The exercise checks of notebook 04 (Extended Sequence Trees): probable histories and the
stored return."""

from __future__ import annotations

from fest.settings import Settings
from fest.structures.history import History
from fest.teaching import exercises as ex
from tests.helpers.exercises import generic, not_yet


def test_est_stored_return():
    # Two adds of the sequence (a1, a3) from state (0,): returns with gamma 0.5 are
    # 1 + 0.5 * 2 = 2 and then 3 + 0.5 * 2 = 4; with alpha 0.25 R = 2 + 0.25 (4 - 2) = 2.5.
    s = Settings(alpha=0.25, gamma=0.5)
    hs = [History([(0,), (1,), (2,)], [1, 3], [1.0, 2.0]),
          History([(0,), (1,), (2,)], [1, 3], [3.0, 2.0])]
    assert ex.check_est_stored_return(hs, s, (1,), (0,), 2.5)
    assert ex.check_est_stored_return(hs, s, (1, 3), (1,), 2.0)  # both adds store 2
    assert "not the mean" in ex.check_est_stored_return(hs, s, (1,), (0,), 3.0).hint
    assert "does not replace" in ex.check_est_stored_return(hs, s, (1,), (0,), 4.0).hint
    assert not ex.check_est_stored_return(hs, s, (3,), (0,), 2.5)  # nothing stored there
    assert not ex.check_est_stored_return(hs, s, (1,), (0,), "R")


def probable(history, gamma, *, strict=True):
    S, A, r = history.states, history.actions, history.rewards
    best, R = {}, {}
    for i in reversed(range(len(A))):
        tail = [] if i == len(A) - 1 else best[S[i + 1]]
        value = r[i] + (0.0 if i == len(A) - 1 else gamma * R[S[i + 1]])
        if S[i] not in R or value > R[S[i]] or (not strict and value == R[S[i]]):
            best[S[i]], R[S[i]] = [A[i], *tail], value
    return best


def test_probable_histories_fn():
    assert ex.check_probable_histories_fn(probable)
    first = ex.check_probable_histories_fn(
        lambda h, g: {s: h.actions[h.states.index(s):] for s in h.states[:-1]})
    not_yet(first, "first visit")
    generic(first)
    not_yet(ex.check_probable_histories_fn(
        lambda h, g: {s: p[:-1] for s, p in probable(h, g).items()}), "last step is missing")
    not_yet(ex.check_probable_histories_fn(
        lambda h, g: {s: p[1:] for s, p in probable(h, g).items()}), "off by one")
    not_yet(ex.check_probable_histories_fn(lambda h, g: probable(h, 1.0)), "discounted")
    not_yet(ex.check_probable_histories_fn(lambda h, g: probable(h, g, strict=False)),
            "strictly higher")
    not_yet(ex.check_probable_histories_fn(lambda h, g: {}), "empty")
    assert "expected a dict" in ex.check_probable_histories_fn(lambda h, g: 0).message


def add_history(root, history, gamma, alpha, *, slip=""):
    # ADD-HISTORY as Sec. 2.3.1 words it: walk from the root along the actions; an edge met
    # again gets psi + 1, a new one psi = 1; in the node reached by a_i the tuple of s_i gets
    # xi + 1 and R += alpha (R_i - R), or is created as <s_i, 1, R_i>
    n = len(history.actions)
    R = [sum(gamma ** (j - i) * history.rewards[j] for j in range(i, n)) for i in range(n)]
    node = root
    for i in range(n):
        s, a = history.states[i], history.actions[i]
        if a in node["edges"]:
            node["edges"][a]["psi"] += 1
        else:
            node["edges"][a] = {"psi": 1.0, "node": {"edges": {}, "cont": {}}}
        node = node["edges"][a]["node"]
        if s not in node["cont"]:
            node["cont"][s] = {"xi": 1.0, "R": R[i]}
        elif slip == "replace":
            node["cont"][s]["xi"] += 1
            node["cont"][s]["R"] = R[i]
        else:
            node["cont"][s]["xi"] += 1
            node["cont"][s]["R"] += alpha * (R[i] - node["cont"][s]["R"])


def test_add_history_by_hand():
    # two adds of the same one-step history, alpha 0.5: psi 2, xi 2, R stays 3
    root = {"edges": {}, "cont": {}}
    for _ in range(2):
        add_history(root, History([(0,), (1,)], [2], [3.0]), 0.9, 0.5)
    assert root["edges"][2]["psi"] == 2.0
    assert root["edges"][2]["node"]["cont"] == {(0,): {"xi": 2.0, "R": 3.0}}


def test_add_history_fn():
    assert ex.check_add_history_fn(add_history)
    not_yet(ex.check_add_history_fn(lambda r, h, g, a: add_history(r, h, g, a, slip="replace")),
            "not replaced")
    not_yet(ex.check_add_history_fn(lambda r, h, g, a: add_history(r, h, 1.0, a)),
            "discounted return")
    not_yet(ex.check_add_history_fn(lambda r, h, g, a: None), "still empty")
    generic(ex.check_add_history_fn(lambda r, h, g, a: add_history(r, h, g, a / 2)))
    assert "an edge must be" in ex.check_add_history_fn(
        lambda r, h, g, a: r["edges"].update({0: 1})).message


def test_add_history_refuses_the_library():
    from fest.settings import Settings
    from fest.structures.est import ExtendedSequenceTree

    def shortcut(root, history, gamma, alpha):
        ExtendedSequenceTree(Settings(alpha=alpha, gamma=gamma)).add_history(history)

    assert not ex.check_add_history_fn(shortcut)
