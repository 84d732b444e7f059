"""``fest reproduce``: a quick run never writes into the full size's folders."""

from __future__ import annotations

import argparse

import pytest

from fest.commands import reproduce as R
from fest.errors import ResultsError, UsageError
from fest.experiments import reproduction as P


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    R.add_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.mark.slow
def test_quick_never_writes_into_full(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(P.PLANS, "quick", P.Plan(runs=2, episodes=3, max_steps={"literal": 40}))
    full = tmp_path / "data" / "results" / "full"
    full.mkdir(parents=True)
    (full / "sentinel").write_text("full results")
    assert R.main(_args("--quick", "--domains", "coffee")) == 0
    printed = capsys.readouterr().out
    assert "V*(start)" in printed and "wall time" in printed
    written = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()}
    assert "data/results/full/sentinel" in written
    assert all(p.startswith(("data/results/quick/", "data/figures/quick/"))
               for p in written - {"data/results/full/sentinel"})
    assert "data/results/quick/claims.md" in written and "docs/claims.md" not in written
    assert "data/figures/quick/fig4.03_steps_coffee.png" in written
    results = P.load_reproduction(tmp_path / "data/results/quick", "quick")
    assert set(results["domain"]) == {"coffee"} and results["run"].nunique() == 2
    assert results.groupby("reading")["max_steps"].first().to_dict() == {"literal": 40,
                                                                        "working": 10_000}
    with pytest.raises(ResultsError, match="not 'full'"):
        P.load_reproduction(tmp_path / "data/results/quick", "full")
    with pytest.raises(UsageError, match="full"):
        R.main(_args("--quick", "--out", "data/results/full"))
    # redrawing from the saved quick results changes no full output either
    assert R.main(_args("--quick", "--domains", "coffee", "--from-results")) == 0
    assert (full / "sentinel").read_text() == "full results"
    assert not (tmp_path / "docs").exists()


@pytest.mark.slow
def test_given_folders_hold_everything_the_run_writes(tmp_path, monkeypatch, capsys) -> None:
    repo, elsewhere = tmp_path / "repo", tmp_path / "mine"
    repo.mkdir()
    monkeypatch.chdir(repo)
    monkeypatch.setitem(P.PLANS, "quick", P.Plan(runs=2, episodes=3, max_steps={"literal": 40}))
    assert R.main(_args("--quick", "--domains", "coffee", "--methods", "q",
                        "--out", str(elsewhere / "results"),
                        "--figures", str(elsewhere / "figures"))) == 0
    assert f"claims -> {elsewhere / 'results' / 'claims.md'}" in capsys.readouterr().out
    assert not any(repo.rglob("*"))
    assert (elsewhere / "results" / "claims.md").exists()
    assert (elsewhere / "figures" / "fig4.03_steps_coffee.png").exists()
