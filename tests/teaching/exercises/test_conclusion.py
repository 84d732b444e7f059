"""The exercise checks of notebook 14 accept right answers and reject the usual slips with
their hint, never showing the expected answer."""

from __future__ import annotations

import itertools
import statistics

import numpy as np
import pandas as pd
import pytest

from fest.errors import InvalidSettingsError
from fest.report.claims.rules.optimal import locked_in as library_locked_in
from fest.teaching import exercises as ex
from tests.helpers.exercises import generic, not_yet


@pytest.fixture
def results() -> pd.DataFrame:
    # 4 paired runs x 4 episodes; episode 1 makes factored-EST look larger in run 0
    size = {"est": [[50, 10, 10, 10], [1, 20, 20, 20], [1, 30, 30, 30], [1, 5, 5, 5]],
            "fest": [[90, 8, 8, 8], [1, 25, 25, 25], [1, 29, 29, 29], [1, 9, 9, 9]]}
    rows = [{"reading": "working", "domain": "room", "method": m, "run": r, "episode": e + 1,
             "tree_size": float(size[m][r][e]),
             "tree_bytes": float(size[m][r][e] * (300 if m == "fest" else 100))}
            for m, r, e in itertools.product(("est", "fest"), range(4), range(4))]
    return pd.DataFrame(rows)


def test_smaller_share_by_hand(results: pd.DataFrame) -> None:
    # units, episodes 2-4: factored-EST smaller in runs 0 and 2 -> 2 of 4; in bytes (x3 vs x1)
    # in none of them
    assert ex.check_smaller_share(results, "working", "room", (0.5, 0.0))
    not_yet(ex.check_smaller_share(results, "working", "room", (0.0, 0.5)), "other way round")
    # with episode 1: run 0's means are 20 (EST) and 26 (factored-EST): only run 2 is smaller
    not_yet(ex.check_smaller_share(results, "working", "room", (0.25, 0.0)), "episode 1")
    not_yet(ex.check_smaller_share(results, "working", "room", (0.5, 1.0)), "EST is the smaller")
    not_yet(ex.check_smaller_share(results, "working", "room", (2, 0)), "not a count")
    wrong = ex.check_smaller_share(results, "working", "room", (0.7, 0.1))
    assert not wrong and "0.5" not in repr(wrong)
    assert not ex.check_smaller_share(results, "working", "room", 0.5)
    assert not ex.check_smaller_share(results, "working", "room", (0.5, 0.0, 1.0))
    with pytest.raises(InvalidSettingsError):
        ex.check_smaller_share(results, "working", "taxi", (0.5, 0.0))


def by_hand(steps, shortest):
    return [statistics.median(row[-10:]) >= shortest + 2 for row in np.asarray(steps).tolist()]


def test_locked_in_accepts_the_definition() -> None:
    assert ex.check_locked_in_fn(by_hand)
    assert ex.check_locked_in_fn(lambda s, b: np.array(by_hand(s, b)))


@pytest.mark.parametrize(("wrong", "hint"), [
    (lambda s, b: [np.mean(r[-10:]) >= b + 2 for r in s], "the median, not the mean"),
    (lambda s, b: [np.median(r[-10:]) > b + 2 for r in s], "a median of exactly that counts"),
    (lambda s, b: [np.median(r[-10:]) >= b for r in s], "plus 2 steps"),
    (lambda s, b: [np.median(r) >= b + 2 for r in s], "only the last 10"),
])
def test_locked_in_names_the_usual_slip(wrong, hint) -> None:
    not_yet(ex.check_locked_in_fn(wrong), hint)


def test_locked_in_refuses_the_library_and_bad_shapes() -> None:
    verdict = ex.check_locked_in_fn(lambda s, b: library_locked_in(s, b))
    assert not verdict and "yourself" in verdict.message
    assert not ex.check_locked_in_fn(lambda s, b: [True])
    generic(ex.check_locked_in_fn(lambda s, b: [False] * len(s)))
    with pytest.raises(InvalidSettingsError):
        ex.check_locked_in_fn(by_hand, n_cases=0)
