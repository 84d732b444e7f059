"""The claims of Chapter 4 (fest.report.claims): rules on tables with known answers, paired
comparisons, explanations worked by hand, and the claims picture."""

from __future__ import annotations

import matplotlib.colors
import numpy as np
import pandas as pd
import pytest

from fest.errors import InvalidSettingsError
from fest.experiments import reproduction as P
from fest.report import claims as C
from fest.teaching.legibility import check_legibility
from tests.helpers import ROOT
from tests.helpers.results import EPISODES, RUNS, table


def verdict(claim_id: str, results: pd.DataFrame) -> str:
    claims = C.evaluate_claims(results, [c for c in C.CLAIMS if c.id == claim_id])
    assert len(claims) == 1
    return claims.iloc[0]["verdict"]


def test_shortest_steps_by_hand() -> None:
    # taxi: (1,1) -> G: north 2 (the wall right of Y), east 4, north 2; pickup; G -> R: south 2
    # (the wall between columns 2 and 3 at the top), west 4, north 2; putdown: 8+1+8+1
    assert C.shortest_steps("taxi") == 18
    # taxi-loc: cell 5 (x=1, y=4) -> B (4,1): south 1, east 3, south 2; pickup; B -> Y (1,1):
    # north 2 (the wall left of B), west 3, south 2; putdown: 6+1+7+1
    assert C.shortest_steps("taxi-loc") == 15


# --- claim rules on known tables ---------------------------------------------------------------


def _steps_table(q: float, est: float, fest: float, domains=("taxi", "room")) -> pd.DataFrame:
    return table({(d, m): {"steps": v} for d in domains
                  for m, v in (("q", q), ("est", est), ("fest", fest))})


def test_steps_claim_holds_partly_and_not() -> None:
    assert verdict("steps-taxi-room", _steps_table(100, 20, 22)) == "holds"
    assert verdict("steps-taxi-room", _steps_table(100, 20, 150)) == "partly"
    assert verdict("steps-taxi-room", _steps_table(20, 20, 20)) == "does not hold"
    # every measured case holds, but room was not run: not enough for "holds"
    assert verdict("steps-taxi-room", _steps_table(100, 20, 22, domains=("taxi",))) == "partly"
    assert verdict("steps-taxi-room", _steps_table(20, 20, 20, domains=("coffee",))) \
        == "not measured"


def domain_verdicts(claim_id: str, results: pd.DataFrame) -> str:
    claims = C.evaluate_claims(results, [c for c in C.CLAIMS if c.id == claim_id])
    return claims.iloc[0]["domain_verdicts"]


def test_each_domain_has_its_own_verdict() -> None:
    """Per domain by the same tally as overall: a partly claim is whole in one domain only."""
    both = pd.concat([_steps_table(100, 20, 22, domains=("taxi",)),
                      _steps_table(20, 20, 20, domains=("room",))])
    assert verdict("steps-taxi-room", both) == "partly"
    assert domain_verdicts("steps-taxi-room", both) == "taxi: holds; room: does not hold"
    # within room, one of its two cases holds: partly there
    mixed = pd.concat([_steps_table(100, 20, 22, domains=("taxi",)),
                       _steps_table(100, 20, 150, domains=("room",))])
    assert domain_verdicts("steps-taxi-room", mixed) == "taxi: holds; room: partly"
    assert domain_verdicts("steps-taxi-room", _steps_table(100, 20, 22, domains=("taxi",))) \
        == "taxi: holds; room: not measured"
    # a rule about one domain gives that domain its verdict
    sizes = table({("coffee", "est"): {"tree_size": 200.0},
                   ("coffee", "fest"): {"tree_size": 100.0}})
    assert domain_verdicts("coffee-fest-smaller", sizes) == "coffee: holds"


def test_steps_claim_is_not_measured_when_every_episode_is_truncated() -> None:
    results = _steps_table(300, 300, 300).assign(truncated=True)
    claims = C.evaluate_claims(results, [c for c in C.CLAIMS if c.id == "steps-taxi-room"])
    assert claims.iloc[0]["verdict"] == "not measured"
    assert C.TRUNCATED in claims.iloc[0]["measured"]


def test_coffee_q_as_good_by_the_7th_episode() -> None:
    episodes = np.arange(1, EPISODES + 1)
    catches_up = np.where(episodes < 7, 50.0, 6.2)
    results = table({("coffee", "q"): {"steps": catches_up}, ("coffee", "est"): {"steps": 6.0},
                     ("coffee", "fest"): {"steps": 6.0}})
    assert verdict("coffee-q-by-7th", results) == "holds"  # 6.2 is within 10% of 6
    assert verdict("steps-coffee-early", results) == "holds"  # faster before the 7th
    slow = table({("coffee", "q"): {"steps": 9.0}, ("coffee", "est"): {"steps": 6.0},
                  ("coffee", "fest"): {"steps": 6.0}})
    assert verdict("coffee-q-by-7th", slow) == "does not hold"


def test_taxi_optimality_claims() -> None:
    episodes = np.arange(1, EPISODES + 1)
    fast = np.where(episodes < 3, 200.0, 18.0)  # optimal (18 steps) from episode 3
    results = table({("taxi", "q"): {"steps": 30.0}, ("taxi", "est"): {"steps": fast},
                     ("taxi", "fest"): {"steps": fast}})
    assert verdict("taxi-est-optimal-soon", results) == "holds"
    assert verdict("taxi-q-not-optimal", results) == "holds"  # 30 > 1.25 * 18
    late = np.where(episodes < 10, 200.0, 18.0)
    results = table({("taxi", "q"): {"steps": 19.0}, ("taxi", "est"): {"steps": late},
                     ("taxi", "fest"): {"steps": 200.0}})
    assert verdict("taxi-est-optimal-soon", results) == "partly"  # EST reaches it, late
    assert verdict("taxi-q-not-optimal", results) == "does not hold"
    never = table({("taxi", "est"): {"steps": 200.0}, ("taxi", "fest"): {"steps": 200.0}})
    assert verdict("taxi-est-optimal-soon", never) == "does not hold"


def test_size_claims() -> None:
    episodes = np.arange(1, EPISODES + 1)
    results = table({("coffee", "est"): {"tree_size": 300.0},
                     ("coffee", "fest"): {"tree_size": 200.0}})
    assert verdict("coffee-fest-smaller", results) == "holds"
    crossing = table({("coffee", "est"): {"tree_size": 300.0},
                      ("coffee", "fest"): {"tree_size": np.where(episodes <= 5, 400.0, 200.0)}})
    assert verdict("coffee-fest-smaller", crossing) == "partly"  # 15 of 20 episodes
    reversed_ = table({("coffee", "est"): {"tree_size": 200.0},
                       ("coffee", "fest"): {"tree_size": 300.0}})
    assert verdict("coffee-fest-smaller", reversed_) == "does not hold"
    # taxi and room: larger early, smaller late, a drop after a peak at episode 3
    est = np.where(episodes <= 3, 1000.0, 600.0)
    fest = np.where(episodes <= 3, 1500.0, 400.0)
    both = table({(d, m): {"tree_size": v} for d in ("taxi", "room")
                  for m, v in (("est", est), ("fest", fest))})
    assert verdict("fest-larger-early", both) == "holds"
    assert verdict("fest-smaller-after-pruning", both) == "holds"
    assert verdict("pruning-drop-before-5th", both) == "holds"
    assert verdict("taxi-fest-stable-by-5th", both) == "holds"
    growing = table({("taxi", "fest"): {"tree_size": 100.0 * 1.2 ** episodes}})
    assert verdict("taxi-fest-stable-by-5th", growing) == "does not hold"
    assert verdict("pruning-drop-before-5th", growing) == "does not hold"


def test_similarity_claims() -> None:
    same = table({(d, m): {"active_steps": 5.0} for d in ("coffee", "taxi", "room")
                  for m in ("est", "fest")})
    assert verdict("active-steps-similar", same) == "holds"
    twice = table({(d, m): {"active_steps": 5.0 * (2 if m == "fest" and d == "room" else 1)}
                   for d in ("coffee", "taxi", "room") for m in ("est", "fest")})
    assert verdict("active-steps-similar", twice) == "partly"


def test_update_time_claims() -> None:
    episodes = np.arange(1, EPISODES + 1, dtype=float)
    size = 100 * episodes
    results = table({(d, m): {"tree_size": size, "update_seconds": size * (2e-5 if m == "fest"
                                                                          else 1e-5)}
                     for d in ("coffee", "taxi", "room") for m in ("est", "fest")})
    assert verdict("fest-update-slower", results) == "holds"
    assert verdict("update-time-follows-size", results) == "holds"
    assert verdict("taxi-update-times-converge", results) == "does not hold"  # ratio 2
    flat = table({(d, m): {"tree_size": size, "update_seconds": 0.01}
                  for d in ("coffee", "taxi", "room") for m in ("est", "fest")})
    assert verdict("fest-update-slower", flat) == "does not hold"
    assert verdict("update-time-follows-size", flat) == "does not hold"


def test_coffee_reward_claims() -> None:
    wet = np.tile([0.9, 1.0], EPISODES // 2)  # wet every other episode
    results = table({("coffee", "q"): {"reward": 1.0, "steps": 5.0},
                     ("coffee", "est"): {"reward": wet, "steps": 5.0},
                     ("coffee", "fest"): {"reward": wet, "steps": 5.0}})
    assert verdict("coffee-est-gets-wet", results) == "holds"
    assert verdict("coffee-q-more-reward", results) == "holds"
    dry = table({(("coffee", m)): {"reward": 1.0, "steps": 5.0} for m in ("q", "est", "fest")})
    assert verdict("coffee-est-gets-wet", dry) == "does not hold"


def test_hexq_claims() -> None:
    episodes = np.arange(1, EPISODES + 1)
    hexq = np.where(episodes < 10, 100.0, 16.0)  # near 15 from episode 10
    results = table({("taxi-loc", "q"): {"steps": 40.0}, ("taxi-loc", "hexq"): {"steps": hexq},
                     ("taxi-loc", "est"): {"steps": np.where(episodes == 1, 300.0, 15.0)},
                     ("taxi-loc", "fest"): {"steps": np.where(episodes == 1, 300.0, 40.0)}})
    assert verdict("hexq-about-10-episodes", results) == "holds"
    assert verdict("hexq-better-than-q", results) == "does not hold"  # mean 51 over 2-20; Q 40
    assert verdict("taxi-loc-est-first-episode", results) == "partly"  # EST yes, F-EST no
    none = C.evaluate_claims(results[results.method != "hexq"],
                             [c for c in C.CLAIMS if c.id.startswith("hexq")])
    assert set(none["verdict"]) == {"not measured"}


def test_claims_table_has_a_verdict_per_claim_and_reading() -> None:
    # max_steps 200: the whys that re-run the learners (greedy Q on taxi) stay short
    results = pd.concat([_steps_table(100, 20, 22), _steps_table(20, 20, 20).assign(
        reading="literal")]).assign(max_steps=200)
    claims = C.evaluate_claims(results)
    assert set(claims["verdict"]) <= set(C.VERDICTS)
    assert len(claims) == 2 * len(C.CLAIMS) and len({c.id for c in C.CLAIMS}) == len(C.CLAIMS)
    again = C.evaluate_claims(results)  # seeded: same table
    pd.testing.assert_frame_equal(claims, again)
    text = C.claims_markdown(claims, "# header")
    section = text.split("## The claims")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    assert len(rows) == len(C.CLAIMS)
    assert text.index("## Summary") < text.index("## The claims")
    header = next(line for line in text.splitlines() if line.startswith("| claim"))
    assert "verdict (literal)" in header and "verdict (working)" in header
    steps = next(r for r in rows if "`steps-taxi-room`" in r)
    assert steps.count("**holds**") == 1 and steps.count("**does not hold**") == 1


def _row(claims: pd.DataFrame, claim_id: str) -> pd.Series:
    return claims[claims["claim"] == claim_id].iloc[0]


def test_claims_compare_paired_runs_run_by_run() -> None:
    """Runs with shared luck: a small, consistent difference holds paired, not unpaired."""
    luck = np.random.default_rng(5).normal(0, 30, (RUNS, 1)) + np.zeros((RUNS, EPISODES))
    results = table({(d, m): {"steps": 100 + luck + (3 if m == "q" else 0)}
                     for d in ("taxi", "room") for m in ("q", "est", "fest")})
    row = _row(C.evaluate_claims(results, [c for c in C.CLAIMS if c.id == "steps-taxi-room"]),
               "steps-taxi-room")
    assert row["verdict"] == "holds" and row["previous_verdict"] == "does not hold"
    assert "paired" in row["rule"] and "separately" in row["previous_rule"]


def test_first_significant_drop_and_the_pruning_claims() -> None:
    episodes = np.arange(1, EPISODES + 1)
    early = np.where(episodes <= 3, 1000.0, 600.0)   # drops at episode 4
    late = np.where(episodes <= 8, 1000.0, 600.0)    # drops at episode 9
    assert C.first_drop(early[None])[0] == 4 and C.first_drop(late[None])[0] == 9
    wiggle = early.copy()
    wiggle[1] = 995.0  # a 0.5% dip is not a drop
    assert C.first_drop(wiggle[None])[0] == 4 and C.first_drop(wiggle[None], depth=0)[0] == 2
    mixed = table({("taxi", "est"): {"tree_size": late}, ("taxi", "fest"): {"tree_size": early},
                   ("room", "est"): {"tree_size": early}, ("room", "fest"): {"tree_size": early}})
    assert verdict("pruning-drop-before-5th", mixed) == "partly"  # taxi EST drops at 9
    assert verdict("est-prunes-later", mixed) == "holds"  # taxi: 9 against 4
    swapped = table({("taxi", "est"): {"tree_size": early},
                     ("taxi", "fest"): {"tree_size": late}})
    assert verdict("est-prunes-later", swapped) == "does not hold"
    growing = table({("taxi", m): {"tree_size": 100.0 * episodes} for m in ("est", "fest")})
    assert verdict("est-prunes-later", growing) == "not measured"  # neither ever drops


def test_stability_is_the_largest_change_and_the_previous_rule_is_shown() -> None:
    """A 15% drop from episode 5 to 6, flat otherwise: the mean relative change over 45
    episodes is small (the previous rule holds), the largest one is not."""
    episodes = np.arange(1, 51)
    sizes = np.where(episodes <= 5, 1000.0, 850.0)
    results = table({("taxi", "fest"): {"tree_size": sizes}}, episodes=50)
    row = _row(C.evaluate_claims(results, [c for c in C.CLAIMS
                                           if c.id == "taxi-fest-stable-by-5th"]),
               "taxi-fest-stable-by-5th")
    assert row["verdict"] == "does not hold" and row["previous_verdict"] == "holds"
    assert "at episode 6" in row["measured"]


def test_time_follows_size_only_where_size_varies() -> None:
    episodes = np.arange(1, EPISODES + 1, dtype=float)
    flat = np.where(episodes == 1, 5000.0, 100.0)  # only episode 1 differs
    results = table({(d, m): {"tree_size": flat, "update_seconds": flat * 1e-5}
                     for d in ("coffee", "taxi", "room") for m in ("est", "fest")})
    row = _row(C.evaluate_claims(results, [c for c in C.CLAIMS
                                           if c.id == "update-time-follows-size"]),
               "update-time-follows-size")
    assert row["verdict"] == "not measured" and "size flat" in row["measured"]
    assert row["previous_verdict"] == "holds"  # episode 1 alone made r = 1


def _threshold_table(sizes: dict, reading: str = "working") -> pd.DataFrame:
    parts = [table({(d, m): {"tree_size": v} for d in ("taxi", "room") for m in ("est", "fest")},
                   reading=P.threshold_label(reading, factor), seed=k)
             for k, (factor, v) in enumerate(sizes.items())]
    return pd.concat(parts, ignore_index=True)


def test_threshold_claims() -> None:
    episodes = np.arange(1, EPISODES + 1)
    steady = 1000.0 * 0.98 ** episodes                     # a little pruning every episode
    sharp = np.where(episodes % 5 == 0, 600.0, 1500.0)     # big sudden drops
    ordered = _threshold_table({0.1: sharp, 1.0: sharp * 0.8, 10.0: steady * 0.5})
    claims = C.evaluate_claims(ordered, [c for c in C.CLAIMS if "threshold" in c.id])
    assert list(claims["reading"]) == ["working", "working"]  # scaled readings not decided
    assert set(claims["verdict"]) == {"holds"}
    reversed_ = _threshold_table({0.1: steady * 0.5, 1.0: sharp * 0.8, 10.0: sharp})
    claims = C.evaluate_claims(reversed_, [c for c in C.CLAIMS if "threshold" in c.id])
    assert set(claims["verdict"]) == {"does not hold"}
    plain = C.evaluate_claims(table({("taxi", "est"): {}}),
                              [c for c in C.CLAIMS if "threshold" in c.id])
    assert set(plain["verdict"]) == {"not measured"}


def test_memory_claims_have_a_bytes_and_a_packed_twin() -> None:
    """Each twin reads its own column: a verdict in units, live bytes and packed bytes may
    all differ."""
    units = table({(d, m): {"tree_size": 300.0 if m == "est" else 200.0}
                   for d in ("coffee", "taxi", "room") for m in ("est", "fest")})
    ids = ("fest-less-memory", "fest-less-memory-bytes", "fest-less-memory-packed")
    twins = [c for c in C.CLAIMS if c.id in ids]
    claims = C.evaluate_claims(units, twins).set_index("claim")
    assert claims.loc["fest-less-memory", "verdict"] == "holds"
    assert claims.loc[list(ids[1:]), "verdict"].tolist() == ["not measured"] * 2  # not recorded
    est = units["method"] == "est"
    # live: F-EST 3 x the bytes per unit (larger); packed: 1.2 x (still smaller: 240 < 300)
    measured = units.assign(tree_bytes=np.where(est, 100.0, 300.0) * units["tree_size"],
                            tree_packed_bytes=np.where(est, 5.0, 6.0) * units["tree_size"])
    claims = C.evaluate_claims(measured, twins).set_index("claim")
    assert claims.loc["fest-less-memory-bytes", "verdict"] == "does not hold"
    assert claims.loc["fest-less-memory-packed", "verdict"] == "holds"
    assert "Bytes per unit" in claims.loc["fest-less-memory-bytes", "why"]
    swapped = measured.assign(tree_bytes=measured["tree_packed_bytes"],
                              tree_packed_bytes=measured["tree_bytes"])
    claims = C.evaluate_claims(swapped, twins).set_index("claim")
    assert claims.loc[list(ids[1:]), "verdict"].tolist() == ["holds", "does not hold"]
    assert "Packed bytes per unit" in claims.loc["fest-less-memory-packed", "why"]
    assert "room factored-EST 300.0" in claims.loc["fest-less-memory-packed", "why"]
    ids = [c.id for c in C.CLAIMS]
    for claim in ("coffee-fest-smaller", "fest-larger-early", "fest-smaller-after-pruning",
                  "taxi-sizes-similar-after-15", "fest-less-memory"):
        assert ids.index(f"{claim}-bytes") == ids.index(claim) + 1
        assert ids.index(f"{claim}-packed") == ids.index(claim) + 2


def test_the_coffee_tie_by_hand() -> None:
    """gamma 0.9, delivery succeeds with 0.8: wet 0.9^3 x 0.72 / 0.82, dry 0.9^4 x 0.8 / 0.82."""
    from fest.report.claims.explanations import coffee_plans

    umbrella, wet = coffee_plans()
    assert umbrella.value == pytest.approx(0.9 ** 4 * 0.8 / 0.82, abs=1e-9)
    assert wet.value == pytest.approx(0.9 ** 3 * 0.9 * 0.8 / 0.82, abs=1e-9)
    assert (umbrella.steps, wet.steps) == pytest.approx((4 + 1 / 0.8, 3 + 1 / 0.8))
    assert (umbrella.reward, wet.reward) == pytest.approx((1.0, 0.9))
    dry = table({(("coffee", m)): {"reward": 1.0, "steps": 5.0} for m in ("q", "est", "fest")})
    row = _row(C.evaluate_claims(dry, [c for c in C.CLAIMS if c.id == "coffee-est-gets-wet"]),
               "coffee-est-gets-wet")
    assert row["verdict"] == "does not hold" and f"{wet.reward_per_step:.3f}" in row["why"]
    text = C.claims_markdown(C.evaluate_claims(dry), "# h", figures="../figs")
    assert "## Why a claim does not hold (fully)" in text and "## Rules that changed" in text
    assert "](../figs/fig4.12_reward_per_step_coffee.png)" in text


def test_why_names_the_once_per_episode_decay_of_the_literal_reading() -> None:
    """Decay once per episode: an edge needs 90 decays (0.95 to below 0.01), a tuple 459."""
    from fest.report.claims.explanations import decays_to_prune

    assert decays_to_prune(0.95, 0.01) == 90 and 0.95 ** 89 >= 0.01 > 0.95 ** 90
    growing = np.arange(1, EPISODES + 1) * 100.0
    results = table({(d, m): {"tree_size": growing} for d in ("taxi", "room")
                     for m in ("est", "fest")}, reading="literal")
    claims = C.evaluate_claims(results, [c for c in C.CLAIMS
                                         if c.id in ("pruning-drop-before-5th",
                                                     "pruning-follows-thresholds")])
    for row in claims.itertuples():
        assert row.verdict != "holds" and "after 90 decays" in row.why
    working = C.evaluate_claims(results.assign(reading="working"), [
        c for c in C.CLAIMS if c.id == "pruning-drop-before-5th"])
    assert "decays" not in working.iloc[0]["why"]  # the working reading decays per history


def test_the_claims_picture_is_a_legible_grid_of_verdicts() -> None:

    from fest.report.claims.picture import VERDICT_COLOURS, draw_claims
    claims = pd.read_csv(ROOT / "data/results/full/claims.csv",
                         keep_default_na=False)
    fig = draw_claims(claims, "working")
    report = check_legibility(fig, dpi=100)
    assert report.ok, report
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    # one name-and-verdict per claim, the measured numbers in the domain's cell
    working = claims[claims.reading == "working"].set_index("claim")
    assert f"steps-taxi-room\n{working.loc['steps-taxi-room', 'verdict']}" in texts
    room = [part.removeprefix("room: ").replace("Q-learning", "Q").replace("factored-EST", "F-EST")
            for part in working.loc["steps-taxi-room", "measured"].split("; ")
            if part.startswith("room: ")]
    assert "\n".join(room) in texts  # room's cell holds room's two parts
    hexq = working.loc["hexq-better-than-q", "measured"].removeprefix("taxi-loc: ")
    assert hexq.replace("Q-learning", "Q") in texts  # taxi-loc's, from its figure 4.21
    fills = {matplotlib.colors.to_hex(p.get_facecolor()) for p in ax.patches}
    per_domain = {part.split(": ", 1)[1] for text in working["domain_verdicts"]
                  for part in text.split("; ")}
    assert fills == {VERDICT_COLOURS[v] for v in per_domain} | {"#f7f7f7"}  # + empty cells
    # a cell has its domain's verdict: one "partly" claim, whole in taxi, not in room
    row = working.loc[["steps-taxi-room"]].reset_index().assign(
        verdict="partly", domain_verdicts="taxi: holds; room: does not hold")
    cells = draw_claims(row.assign(reading="working"), "working").axes[0].patches
    colours = [matplotlib.colors.to_hex(p.get_facecolor()) for p in cells]
    assert colours[1:3] == [VERDICT_COLOURS["holds"], VERDICT_COLOURS["does not hold"]]
    with pytest.raises(InvalidSettingsError, match="no claims under reading 'nosuch'"):
        draw_claims(claims, "nosuch")


def test_a_why_names_only_the_domains_of_its_claim() -> None:
    """Truncated taxi runs and taxi's bytes do not explain a claim about coffee."""
    units = table({(d, m): {"tree_size": 300.0 if m == "est" else 200.0}
                   for d in ("coffee", "taxi", "room") for m in ("est", "fest")})
    measured = units.assign(
        tree_bytes=np.where(units["method"] == "est", 100.0, 300.0) * units["tree_size"],
        truncated=units["domain"] == "taxi")
    claims = C.evaluate_claims(measured, [c for c in C.CLAIMS if c.id in (
        "coffee-fest-smaller-bytes", "fest-less-memory-bytes")]).set_index("claim")
    coffee = claims.loc["coffee-fest-smaller-bytes"]
    assert coffee["verdict"] == "does not hold"
    assert "coffee factored-EST 300" in coffee["why"]
    assert "taxi" not in coffee["why"] and "room" not in coffee["why"]
    every = claims.loc["fest-less-memory-bytes", "why"]
    assert "taxi EST" in every and "room factored-EST 300" in every
