"""Bad input everywhere: a typed fest error (or exit code 2) that names the bad value.

Each library case requires the most specific ``fest.errors`` class, a message containing the
bad value (or what names it), and that the exception was raised by fest itself (the last
traceback frame is in ``fest/``, not deep inside numpy, pandas or nbformat). Each command
line case requires exit code 2 and the bad value on stderr (argparse's usage error), or, for
a file whose *content* is bad, exit code 1 with fest's message.

Sweeps, determinism and worker counts are tested in test_experiments.py
(``test_sweep_equals_serial_run_for_any_worker_count``), the marker errors of notebooks in
test_classroom.py, the usage errors of ``fest draw`` in test_cli.py.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from concurrent.futures import Executor, Future
from pathlib import Path

import numpy as np
import pytest

import fest
from fest import errors
from fest.cli import main
from fest.errors import UsageError
from fest.experiments import results
from fest.experiments import runs as experiments
from fest.learning import policies
from fest.learning.qlearning import QLearning
from fest.models.dp import policy_evaluation, policy_iteration, value_iteration
from fest.models.mdp import MDP
from fest.settings import Settings
from fest.structures.est import ExtendedSequenceTree, update_tree
from fest.structures.factored_est import FactoredEST
from fest.structures.history import History, history_diff, probable_histories, state_diff
from fest.teaching import classroom, drawings
from fest.teaching.classroom import gradebook
from fest.teaching.drawings import draw
from fest.teaching.widgets import draw_episode_frame, play_actions, plot_settings_run

FEST_DIR = Path(fest.__file__).resolve().parent
H = History([(0, 0), (1, 0)], [0], [1.0])
P = np.full((1, 2, 2), 0.5)
R = np.zeros((1, 2))


def _taxi() -> fest.domains.base.FactoredEnv:
    env = fest.make("taxi")
    env.reset(seed=0)
    return env


def _run(**changes: object) -> Callable[[], object]:
    kw = {"domain": "example", "method": "q", "runs": 1, "episodes": 1, "seed": 0,
          "progress": False, **changes}
    return lambda: experiments.run(**kw)


# (id, call, exception class, text the message must contain)
CASES: list[tuple[str, Callable[[], object], type[Exception], str]] = [
    # domains: names, options, actions, states
    ("make: unknown domain", lambda: fest.make("tax"), errors.UnknownNameError, "'tax'"),
    ("make: unknown option", lambda: fest.make("taxi", nosuch=1), errors.UnknownNameError,
     "'nosuch'"),
    ("make: distractors k < 0", lambda: fest.make("distractors", k=-1),
     errors.InvalidModelError, "k=-1"),
    ("make: distractors flip > 1", lambda: fest.make("distractors", flip=2.0),
     errors.InvalidModelError, "flip=2.0"),
    ("to_mdp: too many states", lambda: fest.make("distractors", k=30).to_mdp(),
     errors.StateSpaceTooLargeError, "536870912000"),
    ("step: action 6 of 6", lambda: _taxi().step(6), errors.InvalidActionError, "action 6"),
    ("step: action -1", lambda: _taxi().step(-1), errors.InvalidActionError, "action -1"),
    ("step: action 1.5", lambda: _taxi().step(1.5), errors.InvalidActionError, "1.5"),
    ("step: before reset", lambda: fest.make("room").step(0), errors.InvalidStateError,
     "reset()"),
    ("reset: x outside 1..5", lambda: _taxi().reset(seed=0, options={"state": (0, 0, 9, 0)}),
     errors.InvalidStateError, "x = 9"),
    ("reset: state too short", lambda: _taxi().reset(seed=0, options={"state": (0, 0)}),
     errors.InvalidStateError, "(0, 0)"),
    ("reset: unknown option", lambda: _taxi().reset(seed=0, options={"stat": 1}),
     errors.UnknownNameError, "'stat'"),
    ("encode: missing variables", lambda: fest.make("coffee").encode({"HOC": "maybe"}),
     errors.InvalidStateError, "'HRC'"),
    ("decode: value outside", lambda: fest.make("coffee").decode((5,) * 6),
     errors.InvalidStateError, "HOC = 5"),
    ("state_index: outside", lambda: _taxi().state_index((0, 0, 9, 0)),
     errors.InvalidStateError, "x = 9"),
    # settings: every range of Table 4.1
    ("Settings: alpha 0", lambda: Settings(alpha=0), errors.InvalidSettingsError,
     "alpha must be in (0, 1], got 0"),
    ("Settings: alpha 1.5", lambda: Settings(alpha=1.5), errors.InvalidSettingsError, "1.5"),
    ("Settings: gamma -0.1", lambda: Settings(gamma=-0.1), errors.InvalidSettingsError,
     "gamma must be in [0, 1], got -0.1"),
    ("Settings: gamma 1.1", lambda: Settings(gamma=1.1), errors.InvalidSettingsError, "1.1"),
    ("Settings: lambda 2", lambda: Settings(lambda_=2), errors.InvalidSettingsError,
     "lambda_ must be in [0, 1], got 2"),
    ("Settings: epsilon nan", lambda: Settings(epsilon=float("nan")),
     errors.InvalidSettingsError, "epsilon must be a number, got nan"),
    ("Settings: psi_decay 0", lambda: Settings(psi_decay=0), errors.InvalidSettingsError,
     "psi_decay must be in (0, 1], got 0"),
    ("Settings: xi_decay 1.01", lambda: Settings(xi_decay=1.01), errors.InvalidSettingsError,
     "xi_decay must be in (0, 1], got 1.01"),
    ("Settings: psi_threshold -1", lambda: Settings(psi_threshold=-1),
     errors.InvalidSettingsError, "psi_threshold must be in [0, inf], got -1"),
    ("Settings: xi_threshold -0.5", lambda: Settings(xi_threshold=-0.5),
     errors.InvalidSettingsError, "got -0.5"),
    ("Settings: max_steps 0", lambda: Settings(max_steps=0), errors.InvalidSettingsError,
     "max_steps must be an integer >= 1, got 0"),
    ("Settings: decay_every", lambda: Settings(decay_every="step"),
     errors.InvalidSettingsError, "'step'"),
    ("Settings.replace: unknown", lambda: Settings().replace(alfa=1),
     errors.InvalidSettingsError, "'alfa'"),
    # tabular MDPs and dynamic programming
    ("MDP: row sums to 0.8", lambda: MDP(np.full((1, 2, 2), 0.4), R, 0.9),
     errors.InvalidMDPError, "sums to 0.8"),
    ("MDP: gamma 1.5", lambda: MDP(P, R, 1.5), errors.InvalidMDPError, "1.5"),
    ("MDP: P not square", lambda: MDP(np.ones((1, 2, 3)) / 3, R, 0.9), errors.InvalidMDPError,
     "(1, 2, 3)"),
    ("MDP: negative P", lambda: MDP(np.array([[[1.5, -0.5], [0.5, 0.5]]]), R, 0.9),
     errors.InvalidMDPError, "-0.5"),
    ("value_iteration: theta -1", lambda: value_iteration(MDP(P, R, 0.9), theta=-1),
     errors.InvalidMDPError, "theta must be > 0, got -1"),
    ("value_iteration: theta 0", lambda: value_iteration(MDP(P, R, 0.9), theta=0),
     errors.InvalidMDPError, "got 0"),
    ("value_iteration: 0 iterations", lambda: value_iteration(MDP(P, R, 0.9), max_iterations=0),
     errors.InvalidMDPError, "max_iterations must be an integer >= 1, got 0"),
    ("value_iteration: not an MDP", lambda: value_iteration("mdp"), errors.InvalidMDPError,
     "str"),
    ("policy_iteration: -1 iterations",
     lambda: policy_iteration(MDP(P, R, 0.9), max_iterations=-1), errors.InvalidMDPError,
     "got -1"),
    ("policy_evaluation: action 3 of 1", lambda: policy_evaluation(MDP(P, R, 0.9), [0, 3]),
     errors.InvalidMDPError, "policy[1] = 3"),
    # histories
    ("History: 2 actions for 2 states", lambda: History([(0,), (1,)], [0, 1], [1.0, 1.0]),
     errors.InvalidHistoryError, "got 2 actions"),
    ("History: no state", lambda: History([], [], []), errors.InvalidHistoryError,
     "at least one state"),
    ("History: ragged states", lambda: History([(0, 0), (1,)], [0], [1.0]),
     errors.InvalidHistoryError, "states[1] has 1 values"),
    ("History: action -1", lambda: History([(0,), (1,)], [-1], [1.0]),
     errors.InvalidHistoryError, "got -1"),
    ("History: reward nan", lambda: History([(0,), (1,)], [0], [float("nan")]),
     errors.InvalidHistoryError, "got nan"),
    ("probable_histories: a list", lambda: probable_histories([(0,)], 0.9),
     errors.InvalidHistoryError, "[(0,)]"),
    ("state_diff: lengths 2 and 1", lambda: state_diff((0, 0), (0,)),
     errors.InvalidHistoryError, "(0,)"),
    # sequence structures
    ("EST: settings a dict", lambda: ExtendedSequenceTree({"alpha": 0.1}),
     errors.InvalidSettingsError, "{'alpha': 0.1}"),
    ("EST: decay 'soon'", lambda: ExtendedSequenceTree(Settings(), decay_mode="soon"),
     errors.InvalidSettingsError, "'soon'"),
    ("EST.add_history: a str", lambda: ExtendedSequenceTree(Settings()).add_history("h"),
     errors.InvalidHistoryError, "'h'"),
    ("EST.activate: no such action", lambda: ExtendedSequenceTree(Settings()).activate(
        (0, 0), 3), errors.InvalidActionError, "action 3"),
    ("FactoredEST: mode 'fast'", lambda: FactoredEST(Settings(), mode="fast"),
     errors.InvalidSettingsError, "'fast'"),
    ("FactoredEST: state outside the variables",
     lambda: FactoredEST(Settings(), variables=fest.make("coffee").variables).add_history(
         History([(9,) * 6, (0,) * 6], [0], [1.0])), errors.InvalidStateError, "value 9"),
    ("FactoredEST.activate: no such action", lambda: FactoredEST(Settings()).activate(
        (0, 0), 3), errors.InvalidActionError, "action 3"),
    ("update_tree: a str", lambda: update_tree(ExtendedSequenceTree(Settings()), "h",
                                               Settings()), errors.InvalidHistoryError, "'h'"),
    # learners and policies
    ("epsilon_greedy: epsilon 2", lambda: policies.epsilon_greedy(
        np.zeros(3), 2.0, np.random.default_rng(0)), errors.InvalidSettingsError, "got 2.0"),
    ("epsilon_greedy: no actions", lambda: policies.epsilon_greedy(
        np.zeros(0), 0.1, np.random.default_rng(0)), errors.InvalidSettingsError, "(0,)"),
    ("boltzmann: temperature 0", lambda: policies.boltzmann(
        np.zeros(3), 0.0, np.random.default_rng(0)), errors.InvalidSettingsError, "got 0.0"),
    ("QLearning: 0 actions", lambda: QLearning(0, Settings()), errors.InvalidActionError,
     "got 0"),
    ("QLearning.update: action 5 of 2", lambda: QLearning(2, Settings()).update(
        (0,), 5, 1.0, (1,), terminated=True), errors.InvalidActionError, "action 5"),
    # experiments
    ("run: unknown method", _run(method="sarsa"), errors.UnknownNameError, "'sarsa'"),
    ("run: unknown domain", _run(domain="tax"), errors.UnknownNameError, "'tax'"),
    ("run: runs 0", _run(runs=0), errors.InvalidSettingsError, "runs must be an integer >= 1"),
    ("run: runs -2", _run(runs=-2), errors.InvalidSettingsError, "got -2"),
    ("run: episodes 0", _run(episodes=0), errors.InvalidSettingsError, "episodes must be"),
    ("run: episodes 2.5", _run(episodes=2.5), errors.InvalidSettingsError, "got 2.5"),
    ("run: seed -1", _run(seed=-1), errors.InvalidSettingsError, "seed must be"),
    ("run: settings a dict", _run(settings={"alpha": 1}), errors.InvalidSettingsError,
     "{'alpha': 1}"),
    ("run: unknown domain option", _run(domain_options={"nosuch": 1}),
     errors.UnknownNameError, "'nosuch'"),
    ("run_one: run -1", lambda: experiments.run_one("example", "q", -1, 1, 0),
     errors.InvalidSettingsError, "run must be an integer >= 0, got -1"),
    ("Job: runs 0", lambda: experiments.Job("taxi", "q", 0, 1), errors.InvalidSettingsError,
     "got 0"),
    ("Job: unknown method", lambda: experiments.Job("taxi", "qq", 1, 1),
     errors.UnknownNameError, "'qq'"),
    ("grid: readings not Settings", lambda: experiments.grid(["taxi"], ["q"], 1, 1,
                                                             readings={"x": 3}),
     errors.InvalidSettingsError, "got 3"),
    ("sweep: 0 workers", lambda: experiments.sweep([], out="unused", workers=0),
     errors.InvalidSettingsError, "workers must be an integer >= 1, got 0"),
    ("sweep: on_code_change", lambda: experiments.sweep([], out="unused",
                                                        on_code_change="maybe"),
     errors.InvalidSettingsError, "'maybe'"),
    # drawings
    ("draw: unknown kind", lambda: draw("nosuch", "example", [], Path("x.png")), UsageError,
     "'nosuch'"),
    ("draw: domain of another kind", lambda: draw("values", "taxi", [], Path("x.png")),
     UsageError, "'taxi'"),
    ("draw: unknown action", lambda: draw("dbn", "coffee", ["Fly"], Path("x.png")),
     UsageError, "'Fly'"),
    # widgets (their pure functions)
    ("plot_settings_run: unknown method", lambda: plot_settings_run("room", "sarsa", Settings()),
     errors.UnknownNameError, "'sarsa'"),
    ("plot_settings_run: runs 0", lambda: plot_settings_run("room", "q", Settings(), runs=0),
     errors.InvalidSettingsError, "runs must be an integer >= 1, got 0"),
    ("play_actions: unknown action", lambda: play_actions(fest.make("taxi"), ["fly"]),
     errors.InvalidActionError, "'fly'"),
    ("draw_episode_frame: t 2 of 1", lambda: draw_episode_frame(fest.make("taxi"), H, 2),
     errors.InvalidSettingsError, "got 2"),
    ("draw_episode_frame: state of another domain",
     lambda: draw_episode_frame(fest.make("taxi"), H, 0), errors.InvalidStateError, "(0, 0)"),
    ("draw: bad extension", lambda: draw("mdp", "example", [], Path("x.jpg")), UsageError,
     "'x.jpg'"),
    ("draw_dbn: unknown action", lambda: drawings.draw_dbn(fest.make("coffee").fmdp, "Fly"),
     errors.InvalidActionError, "'Fly'"),
    ("state_text: 1 value for 6 variables",
     lambda: drawings.state_text((0,), fest.make("coffee").variables), errors.InvalidStateError,
     "(0,)"),
    ("plot_grid_values: 3 values for room",
     lambda: drawings.plot_grid_values(fest.make("room"), np.zeros(3)),
     errors.InvalidStateError, "3"),
    ("History.returns: gamma 2", lambda: H.returns(2.0), errors.InvalidSettingsError, "2"),
    ("probable_histories: gamma -1", lambda: probable_histories(H, -1.0),
     errors.InvalidSettingsError, "-1"),
    ("history_diff: a str", lambda: history_diff("h"), errors.InvalidHistoryError, "'h'"),
    ("load_run_files: missing folder", lambda: results.load_run_files("no/such/folder"),
     errors.ResultsError, "no/such/folder"),
]

def _raised_by_fest(excinfo: pytest.ExceptionInfo) -> Path:
    return Path(str(excinfo.traceback[-1].path)).resolve()


def _check(call: Callable[[], object], error: type[Exception], text: str) -> None:
    with pytest.raises(errors.FestError) as excinfo:
        call()
    assert isinstance(excinfo.value, error), repr(excinfo.value)
    assert text in str(excinfo.value), str(excinfo.value)
    raised_in = _raised_by_fest(excinfo)
    assert FEST_DIR in raised_in.parents, f"raised in {raised_in}, not by a check of fest"


@pytest.mark.parametrize(("call", "error", "text"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input_raises_a_fest_error_naming_it(call: Callable[[], object],
                                                 error: type[Exception], text: str) -> None:
    _check(call, error, text)


def test_every_error_class_is_a_value_or_key_error() -> None:
    for name in errors.__all__:
        cls = getattr(errors, name)
        assert issubclass(cls, errors.FestError)
        assert cls is errors.FestError or issubclass(cls, ValueError | KeyError), name


def test_a_decay_of_1_is_allowed_and_forgets_nothing() -> None:
    """(0, 1] includes 1: psi and xi stay as they are, nothing is pruned, whatever the count."""
    settings = Settings(psi_decay=1, xi_decay=1, psi_threshold=0.5, xi_threshold=0.5)
    for structure in (ExtendedSequenceTree(settings), FactoredEST(settings)):
        structure.add_history(History([(0, 0), (1, 0), (1, 1)], [0, 1], [1.0, 2.0]))
        before = structure.size(detail=True)
        for _ in range(50):
            structure.update()
        assert structure.size(detail=True) == before and structure.size() > 0
    # and a decay just below 1 does forget: 0.99 ** 70 < 0.5
    settings = settings.replace(psi_decay=0.99, xi_decay=0.99)
    structure = ExtendedSequenceTree(settings)
    structure.add_history(History([(0, 0), (1, 0)], [0], [1.0]))
    for _ in range(70):
        structure.update()
    assert structure.size() == 0


# --- results files ---------------------------------------------------------------------------

class _Serial(Executor):
    def submit(self, fn, /, *args, **kwargs):
        future: Future = Future()
        future.set_result(fn(*args, **kwargs))
        return future


@pytest.fixture
def results_dir(tmp_path: Path) -> Path:
    experiments.sweep([experiments.Job("example", "q", runs=2, episodes=2)], executor=_Serial(),
                      out=tmp_path, progress=False)
    return tmp_path


def _edit_number(text: str) -> str:
    data = json.loads(text)
    data["data"]["steps"][0] += 1  # still valid JSON, but not what was computed
    return json.dumps(data)


@pytest.mark.parametrize(("damage", "says"), [
    (lambda text: text[: len(text) // 2], "unreadable or corrupt"),   # truncated
    (lambda text: "", "unreadable or corrupt"),                        # empty
    (lambda text: "[1, 2]", "is not a 'fest-run/3' file"),            # JSON, not a run file
    (_edit_number, "do not match"),                                    # edited: checksum
], ids=["truncated", "empty", "not a run file", "edited"])
def test_a_corrupt_results_file_is_named(results_dir: Path, damage: Callable[[str], str],
                                         says: str) -> None:
    assert len(results.load_run_files(results_dir)) == 4  # intact: 2 runs x 2 episodes
    path = sorted(results_dir.rglob("run-*.json"))[1]
    path.write_text(damage(path.read_text()))
    with pytest.raises(errors.ResultsError) as excinfo:
        results.load_run_files(results_dir)
    assert str(path) in str(excinfo.value) and says in str(excinfo.value)
    with pytest.raises(errors.ResultsError, match=says):
        results.read_run(path)


# --- notebooks for the classroom -------------------------------------------------------------

@pytest.mark.parametrize("text", ["{not json", "[]", "{}", '{"nbformat": 4, "cells": 3}',
                                  "\udcff".encode("utf-8", "surrogateescape").decode("latin-1")],
                         ids=["not JSON", "a list", "no cells", "cells not a list", "not UTF-8"])
def test_a_broken_notebook_is_named(tmp_path: Path, text: str) -> None:
    path = tmp_path / "broken.ipynb"
    path.write_text(text, encoding="latin-1")
    for call in (lambda: gradebook.check_notebook(path), lambda: classroom.read_notebook(path),
                 lambda: classroom.export(path, tmp_path / "out")):
        _check(call, errors.InvalidNotebookError, str(path))
    assert not (tmp_path / "out").exists()


def test_a_missing_notebook_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "nosuch.ipynb"
    _check(lambda: classroom.read_notebook(missing), errors.InvalidNotebookError, str(missing))
    _check(lambda: classroom.notebook_paths(missing), errors.InvalidNotebookError, str(missing))


# --- the command line ------------------------------------------------------------------------

USAGE = [
    (["run", "tax", "q"], "'tax'"),
    (["run", "taxi", "sarsa"], "'sarsa'"),
    (["run", "taxi", "q", "--runs", "0"], "--runs: must be an integer >= 1, got '0'"),
    (["run", "taxi", "q", "--runs", "-3"], "got '-3'"),
    (["run", "taxi", "q", "--episodes", "0"], "--episodes: must be an integer >= 1, got '0'"),
    (["run", "taxi", "q", "--episodes", "x"], "got 'x'"),
    (["run", "taxi", "q", "--seed", "-1"], "--seed: must be an integer >= 0, got '-1'"),
    (["run", "taxi", "q", "--reading", "fancy"], "'fancy'"),
    (["run", "taxi", "q", "--max-steps", "0"], "--max-steps: must be an integer >= 1"),
    (["reproduce", "--domains", "tax"], "'tax'"),
    (["reproduce", "--readings", "fancy"], "'fancy'"),
    (["reproduce", "--runs", "0"], "--runs: must be an integer >= 1, got '0'"),
    (["reproduce", "--episodes", "-1"], "--episodes: must be an integer >= 1, got '-1'"),
    (["reproduce", "--seed", "-1"], "--seed: must be an integer >= 0, got '-1'"),
    (["reproduce", "--workers", "0"], "--workers: must be an integer >= 1, got '0'"),
    (["bench", "--repeats", "0"], "--repeats: must be an integer >= 5, got '0'"),
    (["bench", "--seed", "-1"], "--seed: must be an integer >= 0, got '-1'"),
    (["bench", "--only", "nosuch"], "'nosuch'"),
    (["draw", "nosuch", "example", "x.png"], "'nosuch'"),
    (["exercises", "check", "--timeout", "0", "x.ipynb"], "--timeout: must be an integer >= 1"),
    (["exercises"], "COMMAND"),
]


@pytest.mark.parametrize(("argv", "named"), USAGE, ids=[" ".join(a) for a, _ in USAGE])
def test_bad_usage_exits_2_naming_the_value(argv: list[str], named: str, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: fest") and named in err, err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_bad_file_content_exits_1_naming_the_file(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    broken = tmp_path / "broken.ipynb"
    broken.write_text("{not json")
    for argv in (["exercises", "check", str(broken)],
                 ["exercises", "export", str(broken), str(tmp_path / "out")]):
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert err.startswith(f"fest {' '.join(argv[:2])}: error: '{tmp_path}") \
            and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def _after_parsing(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """A user error found once the arguments are parsed: exit 2 and one line, no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fest {argv[0]}") and err.count("\n") == 1 \
        and "Traceback" not in err, err
    return err


def test_draw_into_a_missing_folder_exits_2(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "nonexistent" / "m.png"
    err = _after_parsing(["draw", "mdp", "example", str(out)], capsys)
    assert f"'{out}'" in err and f"'{out.parent}' does not exist" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [["draw", "mdp", "example"], ["run", "example", "q", "--out"],
                                  ["bench", "--quick", "--out"]], ids=lambda a: a[0])
def test_a_folder_given_as_the_output_file_exits_2(argv: list[str], tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / ("a.csv" if argv[0] == "run" else "a.png")
    folder.mkdir()
    err = _after_parsing([*argv, str(folder)], capsys)
    assert f"'{folder}': it is a folder, expected a file" in err
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("flag", ["--out", "--figures"])
def test_reproduce_into_a_folder_under_a_file_exits_2_before_any_work(
        flag: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("x")
    other = "--figures" if flag == "--out" else "--out"
    err = _after_parsing(["reproduce", "--quick", "--domains", "example", flag,
                          str(tmp_path / "file" / "sub"), other, str(tmp_path / "ok")], capsys)
    assert "cannot be created" in err and "is a file" in err
    assert capsys.readouterr().out == "" and sorted(tmp_path.iterdir()) == [tmp_path / "file"]


def test_exercises_export_of_a_missing_source_exits_2(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    err = _after_parsing(["exercises", "export", str(tmp_path / "nosuch.ipynb"),
                          str(tmp_path / "out")], capsys)
    assert "is not a notebook" in err and list(tmp_path.iterdir()) == []


def test_run_into_a_missing_folder_exits_2_before_any_work(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    err = _after_parsing(["run", "taxi", "q", "--out", "no/such/folder/x.csv"], capsys)
    assert "'no/such/folder/x.csv'" in err and "'no/such/folder' does not exist" in err
    assert capsys.readouterr().out == "" and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flag", ["--out", "--profile-out"])
def test_bench_into_a_missing_folder_exits_2_before_any_work(
        flag: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nosuch" / "b.json"
    err = _after_parsing(["bench", "--quick", flag, str(missing)], capsys)
    assert f"'{tmp_path / 'nosuch'}' does not exist" in err
    assert capsys.readouterr().out == "" and list(tmp_path.iterdir()) == []


def test_draw_of_an_unknown_action_exits_2(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    err = _after_parsing(["draw", "dbn", "coffee", "Fly", str(tmp_path / "x.png")], capsys)
    assert "'Fly'" in err and list(tmp_path.iterdir()) == []


def test_draw_under_a_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("x")
    err = _after_parsing(["draw", "mdp", "example", str(tmp_path / "file" / "m.png")], capsys)
    assert "does not exist" in err and not (tmp_path / "m.png").exists()


@pytest.mark.parametrize("name", ["nosuch.ipynb", "notes.txt", "empty-folder"])
def test_exercises_check_of_a_non_notebook_exits_2(name: str, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / name
    if name == "notes.txt":
        path.write_text("not a notebook")
    elif name == "empty-folder":
        path.mkdir()
    err = _after_parsing(["exercises", "check", str(path)], capsys)
    assert f"'{path}'" in err and "is not a notebook" in err


def test_from_results_of_a_missing_folder_exits_2_before_any_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nosuch"
    err = _after_parsing(["reproduce", "--quick", "--from-results", "--out", str(missing),
                          "--figures", str(tmp_path / "f")], capsys)
    assert f"'{missing}' does not exist" in err
    assert list(tmp_path.iterdir()) == []  # not even the value-iteration summary


@pytest.mark.parametrize("smooth", ["-3", "0"])
def test_negative_smooth_exits_2(smooth: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["reproduce", "--smooth", smooth])
    assert exit_info.value.code == 2
    assert "--smooth: must be an integer >= 1" in capsys.readouterr().err
