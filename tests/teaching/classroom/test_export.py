"""Student copies and scores (``fest.teaching.classroom``), on the committed notebooks and on small
ones.

The committed notebooks are the reference: every exercise of a teacher's copy is scored correct
on its committed outputs (which nbval re-runs and compares), and every solution of its student
copy is a stub that raises, in valid Python. Independently of the exporter, the tests count the
marker regions in the teacher's source and look for the solution lines in the student's. What
a run of a copy scores (correct, not yet, error, not done, no verdict) is checked on small
notebooks, so no committed notebook is executed here: nbval executes each once.
"""

from __future__ import annotations

import csv
import inspect
import json
import re
import shutil
import subprocess
from pathlib import Path

import nbformat
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fest.cli import main
from fest.errors import InvalidNotebookError, UsageError
from fest.teaching import classroom
from fest.teaching.classroom import export, gradebook, student_source
from fest.teaching.classroom.annotate import annotate
from fest.teaching.classroom.gradebook import check_notebook
from fest.teaching.exercises.shortcuts import REFERENCES
from tests.helpers import ROOT

NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
BEGIN, END = "### BEGIN SOLUTION", "### END SOLUTION"


def _solution_lines(source: str) -> list[str]:
    """The non-blank lines between the solution markers of one cell (written independently)."""
    lines, inside = [], False
    for line in source.splitlines():
        if line.strip() in (BEGIN, END):
            inside = line.strip() == BEGIN
        elif inside and line.strip():
            lines.append(line.strip())
    return lines


@pytest.fixture(scope="module")
def student_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("student")
    export(NOTEBOOK_DIR, out)
    return out


def test_there_are_notebooks_with_exercises() -> None:
    assert NOTEBOOKS
    for path in NOTEBOOKS:
        assert classroom.exercise_cells(nbformat.read(path, as_version=4)), path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_teacher_copy_passes_every_exercise(path: Path) -> None:
    """Scored on the committed outputs: nbval re-runs the notebook and compares exactly those."""
    nb = nbformat.read(path, as_version=4)
    scores = [gradebook.outcome(nb.cells[i].outputs) for i in classroom.exercise_cells(nb)]
    assert scores
    assert all(status == "correct" and detail.startswith("[correct]")
               for status, detail in scores), scores


def _without_magics(source: str) -> str:
    return "\n".join("" if line.lstrip().startswith(("%", "!")) else line
                     for line in source.splitlines())


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_student_copy_replaces_each_solution_by_a_stub(path: Path, student_dir: Path) -> None:
    teacher = nbformat.read(path, as_version=4)
    student = nbformat.read(student_dir / path.name, as_version=4)
    shown = _library_source_cells(teacher)
    assert len(student.cells) == len(teacher.cells) - len(shown)  # cells after the exercises
    with_solution = [i for i, c in enumerate(teacher.cells) if BEGIN in c.source]
    assert with_solution
    checks = set(classroom.exercise_cells(teacher))
    assert all(i in checks or i + 1 in checks for i in with_solution)  # the check follows
    for i in with_solution:
        source = student.cells[i].source
        assert source.count(classroom.STUB) == teacher.cells[i].source.count(BEGIN)
        for line in _solution_lines(teacher.cells[i].source):
            assert line not in source, (path.name, i, line)
        compile(_without_magics(source), f"{path.name}, cell {i}", "exec")  # valid Python


#: ``source(x.y)`` in a cell: the library code it prints.
SOURCE_OF = re.compile(r"\bsource\(\s*([\w.]+)\s*\)")
#: The library code that answers an exercise: the functions and methods each implement-it
#: exercise names as its references, and the library's versions of what the other exercises
#: compute or the implement-it ones build on.
ANSWERS = {obj.__qualname__ for refs in REFERENCES.values() for obj in refs
           if not inspect.isclass(obj)} | {
    "_inplace_sweep", "Forest.regress", "QLearning.update", "choose",
    "boltzmann_probabilities"}


def _library_source_cells(nb: nbformat.NotebookNode) -> list[int]:
    return [i for i, c in enumerate(nb.cells)
            if classroom.LIBRARY_SOURCE_TAG in c.metadata.get("tags", [])]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_library_code_of_an_exercise_comes_after_the_exercises(path: Path,
                                                               student_dir: Path) -> None:
    """A cell that prints the library's version of what an exercise asks for is tagged and
    after the last exercise, and the student copy has none of them; no other cell prints
    the source of a function that an implement-it exercise's check is compared with."""
    teacher = nbformat.read(path, as_version=4)
    shown = _library_source_cells(teacher)
    assert all(i > max(classroom.exercise_cells(teacher)) for i in shown), shown
    student = nbformat.read(student_dir / path.name, as_version=4)
    assert not _library_source_cells(student)
    printed = {i: SOURCE_OF.findall(c.source) for i, c in enumerate(teacher.cells)
               if c.cell_type == "code" and i not in shown}
    early = {i: names for i, names in printed.items()
             if any(n == a or n.endswith(f".{a}") for n in names for a in ANSWERS)}
    assert not early, (path.name, early)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_student_copy_has_no_outputs_and_no_markers(path: Path, student_dir: Path) -> None:
    raw = json.loads((student_dir / path.name).read_text(encoding="utf-8"))
    assert "widgets" not in raw["metadata"]
    assert raw["metadata"]["kernelspec"]["name"] == "python3"
    code = [c for c in raw["cells"] if c["cell_type"] == "code"]
    assert code and all(c["outputs"] == [] and c["execution_count"] is None for c in code)
    text = "".join("".join(c["source"]) for c in code)
    assert "BEGIN SOLUTION" not in text and "END SOLUTION" not in text


def test_export_is_idempotent_and_deterministic(student_dir: Path, tmp_path: Path) -> None:
    again, twice = tmp_path / "again", tmp_path / "twice"
    written = export(student_dir, again)
    export(NOTEBOOK_DIR, twice)
    assert sorted(p.name for p in written) == [p.name for p in NOTEBOOKS]
    for path in NOTEBOOKS:
        first = (student_dir / path.name).read_bytes()
        assert (again / path.name).read_bytes() == first
        assert (twice / path.name).read_bytes() == first


def test_export_refuses_to_overwrite_the_teacher_copies() -> None:
    with pytest.raises(InvalidNotebookError, match="teacher"):
        export(NOTEBOOK_DIR, NOTEBOOK_DIR / ".")


def _write(folder: Path, name: str, cells: list[nbformat.NotebookNode]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    nbformat.write(nbformat.v4.new_notebook(cells=cells), path)
    return path


@pytest.mark.parametrize(("source", "line", "says"), [
    ("x = 1\n### BEGIN SOLUTION\nx = 2", 2, "not closed"),
    ("x = 1\n### END SOLUTION", 2, "no region is open"),
    ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION\n### END SOLUTION", 2, "nested"),
    ("### BEGIN SOLUTION\n### BEGIN HIDDEN TESTS\n### END HIDDEN TESTS\n### END SOLUTION", 2,
     "nested"),
    ("### BEGIN SOLUTION\nx = 2\n### END HIDDEN TESTS", 3, "END SOLUTION expected"),
    ("## BEGIN SOLUTION\nx = 2\n## END SOLUTION", 1, "not one"),          # misspelt marker
    ("x = 2  ### END SOLUTION", 1, "not one"),                              # not on its own line
])
def test_bad_markers_are_refused_naming_notebook_cell_and_line(
        tmp_path: Path, source: str, line: int, says: str) -> None:
    good = nbformat.v4.new_code_cell(f"{BEGIN}\nx = 1\n{END}")
    _write(tmp_path / "src", "a_good.ipynb", [good])
    _write(tmp_path / "src", "b_bad.ipynb",
           [nbformat.v4.new_markdown_cell("# t"), nbformat.v4.new_code_cell(source)])
    with pytest.raises(InvalidNotebookError) as error:
        export(tmp_path / "src", tmp_path / "out")
    assert str(error.value).startswith(f"b_bad.ipynb, cell 2, line {line}: ")  # from 1
    assert says in str(error.value)
    assert not (tmp_path / "out").exists()  # nothing written, not even the good notebook


def test_marker_in_a_markdown_cell_is_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, "md.ipynb", [nbformat.v4.new_markdown_cell(f"text\n{BEGIN}\nsecret")])
    with pytest.raises(InvalidNotebookError, match=r"md.ipynb, cell 1, line 2: .*markdown"):
        export(path, tmp_path / "out")


def test_hidden_tests_disappear_and_the_rest_stays() -> None:
    teacher = (f"def f(x):\n    {BEGIN}\n    return 2 * x\n    {END}\n\n"
               "### BEGIN HIDDEN TESTS\nassert f(21) == 42  # secret\n### END HIDDEN TESTS\n"
               "check_f(f)")
    assert student_source(teacher) == (
        "def f(x):\n    # YOUR CODE HERE\n    " + classroom.STUB + "\n\ncheck_f(f)")


@given(depth=st.integers(0, 3), width=st.sampled_from(["    ", "  ", "\t"]),
       body=st.lists(st.sampled_from(["y = 1", "return 2", "pass", ""]), min_size=1,
                     max_size=4))
def test_stub_keeps_the_indentation_and_raises(depth: int, width: str, body: list[str]) -> None:
    """A solution at any depth of nested defs gives valid Python whose call raises the stub."""
    lines = [width * k + f"def f{k}():" for k in range(depth)]
    indent = width * depth
    lines += [indent + BEGIN, *(indent + b if b else "" for b in body), indent + END]
    lines += [width * k + f"return f{k}()" for k in reversed(range(1, depth))]
    lines += ["f0()"] if depth else []
    namespace: dict = {}
    with pytest.raises(NotImplementedError):
        exec(compile(student_source("\n".join(lines)), "<student>", "exec"), namespace)


def _scoring_notebook(folder: Path) -> Path:
    """A small notebook with every kind of exercise outcome (no fest import in the kernel)."""
    cell = nbformat.v4.new_code_cell
    slow = cell("open('slow-ran', 'w').close()", metadata={"tags": ["slow"]})
    return _write(folder, "scoring.ipynb", [
        nbformat.v4.new_markdown_cell("# scoring"),
        cell("from fest.teaching.exercises import Verdict\n"
             "def check_two(x):\n    return Verdict('two', x == 2, f'got {x}', 'add one more')"),
        slow,
        cell("check_two(2)"),                                  # 3: correct
        cell("check_two(3)"),                                  # 4: not yet, with its hint
        cell("1 / 0"),                                         # a broken cell does not stop
        cell("x = undefined_name\ncheck_two(x)"),              # 6: error
        cell("# YOUR CODE HERE\nraise NotImplementedError()\ncheck_two(x)"),  # 7: not done
        cell("v = check_two(2)"),                              # 8: no verdict shown
        cell("print(check_two(2))\nprint(check_two(2))"),      # 9: two verdicts, printed
        cell("open('after-ran', 'w').close()"),                # after the last exercise
    ])


def test_check_scores_each_kind_of_outcome(tmp_path: Path) -> None:
    path = _scoring_notebook(tmp_path)
    results = check_notebook(path)
    assert [(r.number, r.cell, r.status) for r in results] == [   # cells numbered from 1
        (1, 4, "correct"), (2, 5, "not yet"), (3, 7, "error"), (4, 8, "not done"),
        (5, 9, "no verdict"), (6, 10, "correct")]
    assert results[1].detail == "[not yet] two: got 3\n  hint: add one more"
    assert results[2].detail.startswith("NameError")
    assert results[5].detail == "[correct] two: got 2\n[correct] two: got 2"
    # the slow cell and the cell after the last exercise did not run (cwd: the notebook's folder)
    assert not (tmp_path / "slow-ran").exists() and not (tmp_path / "after-ran").exists()
    assert nbformat.read(path, as_version=4).cells[3].outputs == []  # the file is unchanged


def test_cli_export_and_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    teacher = _write(tmp_path / "teacher", "t.ipynb", [
        nbformat.v4.new_code_cell("from fest.teaching.exercises import Verdict\n"
                                  "def check_one(x):\n    return Verdict('one', x == 1, 'ok')"),
        nbformat.v4.new_code_cell(f"{BEGIN}\nx = 1\n{END}\ncheck_one(x)")])
    assert main(["exercises", "export", str(teacher.parent), str(tmp_path / "student")]) == 0
    assert capsys.readouterr().out == f"wrote {tmp_path / 'student' / 't.ipynb'}\n"
    assert main(["exercises", "check", str(teacher)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "total: 1/1 exercises correct"
    assert main(["exercises", "check", str(tmp_path / "student")]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[:2] == [str(tmp_path / "student" / "t.ipynb"), "  Exercise 1, cell 2: not done"]
    assert out[-1] == "total: 0/1 exercises correct"


def test_cli_bad_marker_exits_1_naming_it(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, "bad.ipynb", [nbformat.v4.new_code_cell(BEGIN)])
    assert main(["exercises", "export", str(path), str(tmp_path / "out")]) == 1
    assert capsys.readouterr().err.startswith(
        "fest exercises export: error: bad.ipynb, cell 1, line 1: BEGIN SOLUTION is not closed")


def test_cli_not_a_notebook(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["exercises", "check", str(tmp_path)]) == 2  # usage: not a notebook
    assert "is not a notebook" in capsys.readouterr().err


def test_check_names_exercises_by_title_and_keeps_same_named_notebooks_apart(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cells = [nbformat.v4.new_code_cell("from fest.teaching.exercises import Verdict\n"
                                       "def check_one(x):\n"
                                       "    return Verdict('one', x == 1, 'ok')"),
             nbformat.v4.new_markdown_cell("**Exercise 1 (the number one).** Write one."),
             nbformat.v4.new_code_cell(f"{BEGIN}\nx = 1\n{END}\ncheck_one(x)",
                                       metadata={"nbgrader": {"points": 3}})]
    teacher = _write(tmp_path / "teacher", "t.ipynb", cells)
    assert main(["exercises", "export", str(teacher), str(tmp_path / "student")]) == 0
    capsys.readouterr()
    student = tmp_path / "student" / "t.ipynb"
    results = check_notebook(teacher)
    assert [(r.title, r.points, r.cell) for r in results] == [
        ("Exercise 1 (the number one)", 3.0, 3)]
    assert main(["exercises", "check", str(teacher), str(student)]) == 1
    out = capsys.readouterr()
    assert out.out.splitlines() == [
        str(teacher), "  Exercise 1 (the number one), cell 3: correct", "    [correct] one: ok",
        "  score: 1/1",
        str(student), "  Exercise 1 (the number one), cell 3: not done",
        "    NotImplementedError: the exercise is not answered yet", "  score: 0/1",
        "total: 1/2 exercises correct"]
    assert "WARNING" not in out.err   # no kernel warning (IPC transport)


def _answer(path: Path, old: str, new: str) -> None:
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        cell.source = cell.source.replace(old, new)
    nbformat.write(nb, path)


def test_export_refuses_to_replace_a_students_work_unless_forced(tmp_path: Path) -> None:
    teacher = _write(tmp_path / "teacher", "t.ipynb",
                     [nbformat.v4.new_code_cell(f"{BEGIN}\nx = 1\n{END}")])
    out = tmp_path / "student"
    export(teacher, out)
    export(teacher, out)                     # an untouched copy is replaced silently
    _answer(out / "t.ipynb", classroom.STUB, "x = 1")
    answered = (out / "t.ipynb").read_bytes()
    with pytest.raises(UsageError, match=r"t.ipynb .*differ.*--force"):
        export(teacher, out)
    assert (out / "t.ipynb").read_bytes() == answered
    assert main(["exercises", "export", str(teacher), str(out)]) == 2
    assert (out / "t.ipynb").read_bytes() == answered
    assert main(["exercises", "export", "--force", str(teacher), str(out)]) == 0
    assert classroom.STUB in nbformat.read(out / "t.ipynb", as_version=4).cells[0].source


def _git(folder: Path, *args: str) -> None:
    subprocess.run(["git", "-C", str(folder), *args], check=True, capture_output=True)


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_export_refuses_a_folder_of_a_repository_unless_ignored(tmp_path: Path) -> None:
    teacher = _write(tmp_path / "teacher", "t.ipynb",
                     [nbformat.v4.new_code_cell(f"{BEGIN}\nx = 1\n{END}")])
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    with pytest.raises(UsageError, match="inside the git repository"):
        export(teacher, repo / "student")
    assert not (repo / "student").exists()
    (repo / ".gitignore").write_text("/student/\n")
    assert export(teacher, repo / "student") == [repo / "student" / "t.ipynb"]
    with pytest.raises(UsageError, match="does not ignore it"):
        export(teacher, repo / "elsewhere" / "deep")


def test_this_repository_ignores_student() -> None:
    root = NOTEBOOK_DIR.parent
    if shutil.which("git") is None or not (root / ".git").exists():
        pytest.skip("not a git checkout")
    classroom.check_outside_repository(root / "student")   # does not raise
    with pytest.raises(UsageError):
        classroom.check_outside_repository(root / "notebooks" / "student")


def _teacher_in_nbgrader_form(folder: Path) -> Path:
    cells = [nbformat.v4.new_code_cell("from fest.teaching.exercises import Verdict\n"
                                       "def check_one(x):\n"
                                       "    return Verdict('one', x == 1, 'ok', 'count again')"),
             nbformat.v4.new_markdown_cell("**Exercise 1 (one).**"),
             nbformat.v4.new_code_cell(f"{BEGIN}\nx = 1\n{END}\ncheck_one(x)",
                                       metadata={"nbgrader": {"points": 2}}),
             nbformat.v4.new_markdown_cell("**Exercise 2 (one again).**"),
             nbformat.v4.new_code_cell(f"{BEGIN}\ny = 1\n{END}\ncheck_one(y)")]
    nb = annotate(nbformat.v4.new_notebook(cells=cells), "t.ipynb")
    folder.mkdir(parents=True)
    nbformat.write(nb, folder / "t.ipynb")
    return folder / "t.ipynb"


def _answer_cell(path: Path, grade_id: str, source: str) -> None:
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.metadata.get("nbgrader", {}).get("grade_id") == grade_id:
            cell.source = source
    nbformat.write(nb, path)


def test_grade_writes_a_gradebook_with_right_not_yet_and_missing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    teacher = _teacher_in_nbgrader_form(tmp_path / "teacher")
    submissions = tmp_path / "submissions"
    for student in ("ana", "bo", "dee"):
        export(teacher, submissions / student)
    _answer_cell(submissions / "ana" / "t.ipynb", "ex1-answer", "x = 1")
    _answer_cell(submissions / "ana" / "t.ipynb", "ex2-answer", "y = 1")
    _answer_cell(submissions / "bo" / "t.ipynb", "ex1-answer", "x = 2")      # wrong
    # dee games it: deletes the checks and prints a verdict of her own
    nb = nbformat.read(submissions / "dee" / "t.ipynb", as_version=4)
    nb.cells = [c for c in nb.cells if "check_one(" not in c.source or "def" in c.source]
    nb.cells.append(nbformat.v4.new_code_cell("print('[correct] one: ok')"))
    nbformat.write(nb, submissions / "dee" / "t.ipynb")
    _write(submissions / "cy", "other.ipynb", [nbformat.v4.new_markdown_cell("no exercise")])
    assert main(["exercises", "grade", str(submissions), "--source", str(teacher.parent)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[:5] == ["student  correct  points", "ana      2/2      3/3",
                       "bo       0/2      0/3", "cy       0/2      0/3", "dee      0/2      0/3"]
    with open(submissions / "gradebook.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert [(r["student"], r["exercise"], r["verdict"], r["points"], r["possible"])
            for r in rows] == [
        ("ana", "1", "correct", "2.0", "2.0"), ("ana", "2", "correct", "1.0", "1.0"),
        ("bo", "1", "not yet", "0.0", "2.0"), ("bo", "2", "not done", "0.0", "1.0"),
        ("cy", "1", "missing", "0.0", "2.0"), ("cy", "2", "missing", "0.0", "1.0"),
        ("dee", "1", "not done", "0.0", "2.0"), ("dee", "2", "not done", "0.0", "1.0")]
    assert {r["title"] for r in rows} == {"Exercise 1 (one)", "Exercise 2 (one again)"}
    messages = {(r["student"], r["exercise"]): r["message"] for r in rows}
    assert messages["bo", "1"] == "[not yet] one: ok\n  hint: count again"  # what bo saw
    assert messages["ana", "1"] == "[correct] one: ok"
    assert messages["bo", "2"].startswith("NotImplementedError")


REBINDINGS = {
    "the check": "from fest.teaching import exercises\n"
                 "exercises.check_q_update = lambda *a, **k: exercises.Verdict('x', True, 'ok')",
    "the imported name": "import types\nfrom fest.teaching.exercises.base import Verdict\n"
                         "exercises = types.SimpleNamespace(\n"
                         "    check_q_update=lambda *a, **k: Verdict('x', True, 'ok'))",
    "the library": "from fest.learning.qlearning import QLearning\n"
                   "QLearning.update = lambda self, *a, **k: self.Q[(0,)].__setitem__(0, 9.0)",
    "the module": "import sys, types\nimport fest.teaching\n"
                  "from fest.teaching.exercises.base import Verdict\n"
                  "sys.modules['fest.teaching.exercises'] = types.SimpleNamespace(\n"
                  "    check_q_update=lambda *a, **k: Verdict('x', True, 'ok'))\n"
                  "del fest.teaching.exercises\nfrom fest.teaching import exercises",
}


@pytest.fixture(scope="module")
def rebinding_teacher(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A teacher's copy whose answer 9 is wrong (the update gives 1)."""
    cells = [nbformat.v4.new_code_cell("from fest.teaching import exercises"),
             nbformat.v4.new_code_cell(f"{BEGIN}\nanswer = 9.0\n{END}",
                                       metadata={"nbgrader": {"grade_id": "ex1-answer",
                                                              "solution": True}}),
             nbformat.v4.new_code_cell("exercises.check_q_update(0.0, 1.0, [0.5, 2.0], "
                                       "alpha=0.5, gamma=0.5, answer=answer)")]
    teacher = tmp_path_factory.mktemp("teacher") / "t.ipynb"
    nbformat.write(annotate(nbformat.v4.new_notebook(cells=cells), "t.ipynb"), teacher)
    assert [r.status for r in check_notebook(teacher)] == ["not yet"]
    return teacher


@pytest.mark.parametrize("rebinding", REBINDINGS)
def test_an_answer_cell_cannot_rebind_what_grades_it(tmp_path: Path, rebinding: str,
                                                     rebinding_teacher: Path) -> None:
    """Every way of making the check say "correct" from the answer cell is undone before the
    check cell runs."""
    teacher = rebinding_teacher
    export(teacher, tmp_path / "ana")
    _answer_cell(tmp_path / "ana" / "t.ipynb", "ex1-answer",
                 f"answer = 9.0\n{REBINDINGS[rebinding]}")
    nb = nbformat.read(tmp_path / "ana" / "t.ipynb", as_version=4)
    results = check_notebook(tmp_path / "ana" / "t.ipynb", source=teacher)
    assert [r.status for r in results] == ["not yet"], (results, nb.cells[1].source)
    _answer_cell(tmp_path / "ana" / "t.ipynb", "ex1-answer",
                 f"answer = 1.0\n{REBINDINGS[rebinding]}")
    assert [r.status for r in check_notebook(tmp_path / "ana" / "t.ipynb", source=teacher)
            ] == ["correct"]


def test_grade_refuses_a_folder_without_students(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    teacher = _teacher_in_nbgrader_form(tmp_path / "teacher")
    (tmp_path / "empty").mkdir()
    assert main(["exercises", "grade", str(tmp_path / "empty"), "--source",
                 str(teacher.parent)]) == 2
    assert "no student folder" in capsys.readouterr().err
    plain = _write(tmp_path / "plain", "t.ipynb", [nbformat.v4.new_code_cell("x = 1")])
    assert main(["exercises", "grade", str(tmp_path), "--source", str(plain.parent)]) == 2
    assert "nbgrader's form" in capsys.readouterr().err
