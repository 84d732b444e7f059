"""The lock-in table: a results table counted by hand."""

from __future__ import annotations

import pandas as pd
import pytest

from fest.errors import InvalidSettingsError, UnknownNameError
from fest.report.lock_in import lock_in_runs, lock_in_table


def _table():
    # run 0 replays 19 steps (never near 15, locked in); run 1 finds 15 after 16
    return pd.DataFrame({"reading": "r", "domain": "d", "method": "est",
                         "run": [0] * 4 + [1] * 4, "episode": [1, 2, 3, 4] * 2,
                         "steps": [90, 19, 19, 19, 70, 16, 15, 15],
                         "active_steps": [0, 19, 18, 19, 0, 15, 15, 15]})


def test_lock_in_table_counted_by_hand():
    row = lock_in_table(_table(), "r", "d", ["est"], 15).loc["est"]
    assert row["runs"] == 2
    assert row["never near optimal"] == 1  # 1.25 x 15 = 18.75 < 19
    assert row["locked in"] == 1  # medians 19 and 15.5 against 15 + 2
    assert row["share chosen by the tree"] == pytest.approx((19 + 18 + 19 + 15 * 3) / (57 + 46))
    assert row["share repeating episode 2"] == pytest.approx(4 / 6)
    assert row["runs ever shorter than episode 2"] == 1
    # two episodes >= 2 of six have a step the tree did not choose: 18 of 19, 15 of 16
    assert row["share of episodes with a step not chosen by the tree"] == pytest.approx(2 / 6)


def test_lock_in_runs_counted_by_hand():
    runs = lock_in_runs(_table(), "r", "d", "est", 15)
    assert runs["episode 2"].tolist() == [19, 16]
    assert runs["median of the last 10"].tolist() == [19, 15.5]  # all 4 episodes: (15+16)/2
    assert runs["locked in"].tolist() == [True, False]
    assert runs["first near-optimal episode"].isna().tolist() == [True, False]
    assert runs["first near-optimal episode"][1] == 2  # 16 <= 1.25 x 15


def test_lock_in_table_errors():
    with pytest.raises(UnknownNameError, match="r/d/fest"):
        lock_in_table(_table(), "r", "d", ["fest"], 15)
    with pytest.raises(UnknownNameError, match="r/d/fest"):
        lock_in_runs(_table(), "r", "d", "fest", 15)
    with pytest.raises(InvalidSettingsError, match="optimum"):
        lock_in_table(_table(), "r", "d", ["est"], 0)
    with pytest.raises(InvalidSettingsError, match="at least 2"):
        lock_in_table(_table().query("episode == 1"), "r", "d", ["est"], 15)
