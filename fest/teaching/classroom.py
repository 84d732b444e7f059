"""Student copies of the notebooks and their scores (``fest exercises export|check|grade``).

The committed notebooks are the teacher's copies: each exercise's answer sits between nbgrader's
markers, in code cells only::

    ### BEGIN SOLUTION
    answer = ...
    ### END SOLUTION

and ``### BEGIN HIDDEN TESTS`` / ``### END HIDDEN TESTS`` enclose checks a student does not see.
:func:`export` writes the student copies: a solution region becomes a stub that raises
``NotImplementedError`` (at the indentation of its ``BEGIN`` line, so a stub inside a ``def``
is valid Python), a hidden-test region disappears, and outputs and execution counts are
cleared. A student copy has no markers left, so exporting it again changes nothing.
:func:`export` refuses a folder inside a git repository unless git ignores it (the student
copies would be linted and tested as the project's own files; ``student/`` is ignored in this
repository), and refuses to replace a copy whose cells differ from a fresh export (a student's
answers) unless ``force=True``.

An *exercise* is a code cell that calls a ``check_*`` function of :mod:`fest.teaching.exercises`; it
shows a :class:`~fest.teaching.exercises.Verdict`, whose repr starts with ``[correct]`` or ``[not
yet]``.
:func:`check_notebook` scores a notebook by running, in one kernel and in order, its code cells
up to and including the last exercise, except cells tagged ``slow`` (the tag is for cells no
exercise depends on: long experiments). Everything an exercise uses is defined above it, so
this rule needs no dependency analysis; a cell that raises does not stop the run, so every
exercise gets a score. :func:`grade` scores a folder of submissions, one folder per student,
into a gradebook (:func:`write_gradebook`, :func:`format_summary`).

Cells are numbered from 1 in every message, counting markdown cells too, as JupyterLab's
status bar does ("Cell 3 of 40").
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import nbformat
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

from fest.errors import InvalidNotebookError, UsageError

__all__ = [
    "KERNELSPEC",
    "SKIP_TAG",
    "STUB",
    "ExerciseResult",
    "GradeRow",
    "InvalidNotebookError",
    "check_notebook",
    "check_outside_repository",
    "clean_metadata",
    "exercise_cells",
    "export",
    "format_report",
    "format_summary",
    "grade",
    "notebook_paths",
    "outcome",
    "read_notebook",
    "student_notebook",
    "student_source",
    "write_gradebook",
]

#: The kernelspec written into every notebook this project writes.
KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}
#: Cells with this tag are not run by :func:`check_notebook`.
SKIP_TAG = "slow"
#: What a solution region becomes in the student copy (after a ``# YOUR CODE HERE`` line).
STUB = 'raise NotImplementedError("exercise: replace this line with your answer")'

_MARKER = re.compile(r"^(?P<indent>[ \t]*)### (?P<edge>BEGIN|END) (?P<kind>SOLUTION|HIDDEN TESTS)"
                     r"[ \t]*$")
# Any mention of a marker: a line that mentions one but is not exactly one is refused, so a
# misspelt marker (``## BEGIN SOLUTION``) never leaks an answer into a student copy.
_MENTION = re.compile(r"\b(BEGIN|END)\s+(SOLUTION|HIDDEN\s+TESTS)\b")
_CHECK_CALL = re.compile(r"^(?![ \t]*def\s)[^#\n]*\bcheck_\w+\s*\(", re.MULTILINE)
_VERDICT = re.compile(r"^\[(correct|not yet)\] ", re.MULTILINE)
_TITLE = re.compile(r"\*\*(Exercise[^*]*?)\.?\*\*")


def student_source(source: str, where: str = "cell") -> str:
    """The student version of one code cell's source.

    Parameters
    ----------
    source : str
        The teacher's source.
    where : str
        Names the cell in error messages, e.g. ``"01_mdp_basics.ipynb, cell 16"``.

    Returns
    -------
    str
        Each solution region replaced by ``# YOUR CODE HERE`` and :data:`STUB`, indented as
        its ``BEGIN`` line; each hidden-test region removed.

    Raises
    ------
    InvalidNotebookError
        If a region is not closed, is closed by the wrong marker or without being opened,
        contains another region, or a line mentions a marker without being exactly one.

    Examples
    --------
    >>> teacher = "def f(x):\\n    ### BEGIN SOLUTION\\n    return 2 * x\\n    ### END SOLUTION\\n"
    >>> print(student_source(teacher))
    def f(x):
        # YOUR CODE HERE
        raise NotImplementedError("exercise: replace this line with your answer")
    <BLANKLINE>
    >>> student_source("### BEGIN SOLUTION\\nx = 1", where="nb.ipynb, cell 3")
    Traceback (most recent call last):
    ...
    fest.errors.InvalidNotebookError: nb.ipynb, cell 3, line 1: BEGIN SOLUTION is not closed...
    """
    out: list[str] = []
    opened: tuple[str, int] | None = None  # (kind, line number) of the open region
    for number, line in enumerate(source.split("\n"), start=1):
        marker = _MARKER.match(line)
        if marker is None:
            if _MENTION.search(line):
                raise InvalidNotebookError(
                    f"{where}, line {number}: {line.strip()!r} mentions a marker but is not "
                    "one; a marker line is exactly '### BEGIN SOLUTION' (or END, HIDDEN TESTS)")
            if opened is None:
                out.append(line)
            continue
        kind, indent = marker["kind"], marker["indent"]
        if marker["edge"] == "BEGIN":
            if opened is not None:
                raise InvalidNotebookError(
                    f"{where}, line {number}: BEGIN {kind} inside the BEGIN {opened[0]} of "
                    f"line {opened[1]}; regions cannot be nested")
            opened = (kind, number)
            if kind == "SOLUTION":
                out += [f"{indent}# YOUR CODE HERE", f"{indent}{STUB}"]
        elif opened is None or opened[0] != kind:
            expected = "no region is open" if opened is None else f"END {opened[0]} expected"
            raise InvalidNotebookError(f"{where}, line {number}: END {kind} but {expected}")
        else:
            opened = None
    if opened is not None:
        raise InvalidNotebookError(
            f"{where}, line {opened[1]}: BEGIN {opened[0]} is not closed by END {opened[0]}")
    return "\n".join(out)


def clean_metadata(nb: nbformat.NotebookNode) -> None:
    """Drop the metadata that changes on every run and set the standard kernelspec.

    Examples
    --------
    >>> nb = nbformat.v4.new_notebook(metadata={"widgets": {"state": {}}})
    >>> stamp = {"execution": {"iopub.status.idle": "2024-01-01T00:00:00Z"}}
    >>> nb.cells.append(nbformat.v4.new_code_cell("1", metadata=stamp))
    >>> clean_metadata(nb)
    >>> sorted(nb.metadata), dict(nb.cells[0].metadata)
    (['kernelspec'], {})
    """
    nb.metadata.pop("widgets", None)
    nb.metadata["kernelspec"] = dict(KERNELSPEC)
    for cell in nb.cells:
        cell.metadata.pop("execution", None)


def student_notebook(nb: nbformat.NotebookNode, name: str = "notebook"
                     ) -> nbformat.NotebookNode:
    """The student copy of notebook ``nb`` (a new object; ``nb`` is not changed).

    Code cells get :func:`student_source`, no outputs and no execution count; markdown and
    raw cells are kept as they are, and must not contain marker lines.

    Raises
    ------
    InvalidNotebookError
        As :func:`student_source`, naming ``name`` and the cell number (from 1).

    Examples
    --------
    >>> nb = nbformat.v4.new_notebook()
    >>> nb.cells.append(nbformat.v4.new_code_cell("### BEGIN SOLUTION\\nx = 1\\n### END SOLUTION",
    ...                 execution_count=1, outputs=[nbformat.v4.new_output("stream", text="1")]))
    >>> cell = student_notebook(nb).cells[0]
    >>> cell.source.splitlines()[-1], cell.outputs, cell.execution_count
    ('raise NotImplementedError("exercise: replace this line with your answer")', [], None)
    """
    student = nbformat.from_dict(nb)
    for index, cell in enumerate(student.cells):
        where = f"{name}, cell {index + 1}"
        if cell.cell_type == "code":
            cell.source = student_source(cell.source, where)
            cell.outputs = []
            cell.execution_count = None
        else:
            for number, line in enumerate(cell.source.split("\n"), start=1):
                if _MARKER.match(line):
                    raise InvalidNotebookError(f"{where}, line {number}: a marker in a "
                                               f"{cell.cell_type} cell; only code cells have them")
    clean_metadata(student)
    return student


def read_notebook(path: Path) -> nbformat.NotebookNode:
    """The notebook in the file ``path`` (nbformat 4).

    Raises
    ------
    InvalidNotebookError
        If the file cannot be read or is not a valid notebook; the message names the file.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder, "broken.ipynb")
    ...     _ = path.write_text("{not json")
    ...     read_notebook(path)
    Traceback (most recent call last):
    ...
    fest.errors.InvalidNotebookError: '...broken.ipynb' is not a valid notebook: ...
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InvalidNotebookError(f"cannot read notebook {str(path)!r}: {error}") from error
    try:
        return nbformat.reads(text, as_version=4)
    except Exception as error:  # nbformat raises JSON, schema, conversion and type errors
        raise InvalidNotebookError(f"{str(path)!r} is not a valid notebook: {error}") from error


def notebook_paths(source: Path) -> list[Path]:
    """The notebooks at ``source``: the file itself, or the ``*.ipynb`` files of the folder.

    Raises
    ------
    InvalidNotebookError
        If ``source`` is neither a notebook nor a folder with one.
    """
    if source.is_file() and source.suffix == ".ipynb":
        return [source]
    paths = sorted(source.glob("*.ipynb")) if source.is_dir() else []
    if not paths:
        raise InvalidNotebookError(f"{str(source)!r} is not a notebook (.ipynb) nor a folder "
                                   "holding one")
    return paths


def check_outside_repository(out: Path) -> None:
    """Refuse a folder inside a git work tree that git does not ignore.

    Student copies in the project's tree would be linted, tested and committed as the
    project's own files. A folder outside any repository, or one that ``git check-ignore``
    reports as ignored, is accepted; so is any folder when git is not installed.

    Raises
    ------
    UsageError
        If ``out`` is inside a git work tree and not ignored.
    """
    existing = out.resolve()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if shutil.which("git") is None or not existing.is_dir():
        return
    top = subprocess.run(["git", "-C", str(existing), "rev-parse", "--show-toplevel"],
                         capture_output=True, text=True, check=False)
    if top.returncode != 0:
        return
    probe = out.resolve() / "notebook.ipynb"   # ignore rules apply to the files it will hold
    ignored = subprocess.run(["git", "-C", top.stdout.strip(), "check-ignore", "-q", "--no-index",
                              str(probe)], capture_output=True, check=False).returncode == 0
    if not ignored:
        raise UsageError(
            f"output folder {str(out)!r} is inside the git repository {top.stdout.strip()!r} "
            "and git does not ignore it: the student copies would be linted and tested as the "
            "project's files. Choose a folder outside the repository or a git-ignored one "
            "(student/ is ignored in fest's), or add it to .gitignore")


def _cells(nb: nbformat.NotebookNode) -> list[tuple[str, str]]:
    return [(cell.cell_type, cell.source) for cell in nb.cells]


def export(source: Path, out: Path, force: bool = False) -> list[Path]:
    """Write the student copy of each notebook at ``source`` into the folder ``out``.

    Every notebook is converted, and every refusal checked, before any file is written, so
    a bad marker or a refused copy anywhere leaves ``out`` untouched.

    Parameters
    ----------
    source : Path
        A notebook or a folder of notebooks (``*.ipynb``, not recursive).
    out : Path
        Folder of the student copies (created), not the folder of ``source``, and outside
        any git work tree unless git ignores it (:func:`check_outside_repository`).
    force : bool
        Replace copies in ``out`` whose cells differ from a fresh export (a student's work).
        Copies equal to a fresh export (outputs aside) are always replaced.

    Returns
    -------
    list of Path
        The files written, one per notebook, with the same names.

    Raises
    ------
    InvalidNotebookError
        On a bad marker (see :func:`student_source`), a file that is not a notebook
        (:func:`read_notebook`), or if ``out`` is the source folder (that would overwrite the
        teacher's copies).
    UsageError
        If ``out`` is in a git work tree and not ignored, or (without ``force``) a copy in
        ``out`` differs from a fresh export; the message names the files.
    """
    paths = notebook_paths(source)
    if out.resolve() == paths[0].parent.resolve():
        raise InvalidNotebookError(f"output folder {str(out)!r} is the folder of the teacher's "
                                   "notebooks; choose another one")
    check_outside_repository(out)
    students = [student_notebook(read_notebook(p), p.name) for p in paths]
    if not force:
        changed = [p.name for p, nb in zip(paths, students, strict=True)
                   if (out / p.name).exists() and _differs(out / p.name, nb)]
        if changed:
            raise UsageError(
                f"{', '.join(changed)} in {str(out)!r} differ from a fresh export (a "
                "student's answers?) and would be replaced; copy them elsewhere, or pass "
                "--force (force=True) to replace them")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for path, nb in zip(paths, students, strict=True):
        nbformat.write(nb, out / path.name)
        written.append(out / path.name)
    return written


def _differs(path: Path, fresh: nbformat.NotebookNode) -> bool:
    try:
        return _cells(read_notebook(path)) != _cells(fresh)
    except InvalidNotebookError:
        return True


def exercise_cells(nb: nbformat.NotebookNode) -> list[int]:
    """Indices of the cells that are exercises: code cells calling a ``check_*`` function.

    A call in a comment, or the definition of a ``check_*`` function, does not count.

    Examples
    --------
    >>> nb = nbformat.v4.new_notebook(cells=[
    ...     nbformat.v4.new_code_cell("x = 1  # check_this(x) later"),
    ...     nbformat.v4.new_code_cell("def check_it(x):\\n    return x"),
    ...     nbformat.v4.new_markdown_cell("call `check_it(x)`"),
    ...     nbformat.v4.new_code_cell("x = 2\\nexercises.check_it(x)")])
    >>> exercise_cells(nb)
    [3]
    """
    return [i for i, cell in enumerate(nb.cells)
            if cell.cell_type == "code" and _CHECK_CALL.search(cell.source)]


@dataclass(frozen=True)
class ExerciseResult:
    """The score of one exercise of one notebook.

    Attributes
    ----------
    notebook : str
        The notebook's path, as given to :func:`check_notebook`.
    number : int
        1 for the notebook's first exercise cell, and so on.
    cell : int
        Number of the cell in the notebook (from 1, markdown cells counted).
    status : str
        ``"correct"``, ``"not yet"`` (a verdict says wrong), ``"not done"`` (the cell raised
        ``NotImplementedError``: the stub is still there), ``"error"`` (it raised anything
        else) or ``"no verdict"`` (it ran but showed none: the check is not its last line).
    detail : str
        The verdicts shown, or the exception.
    title : str
        The exercise's bold title in the markdown above it (``"Exercise 2 (greedy
        policy)"``), or ``"Exercise N"``.
    points : float
        Points of the exercise: its cell's nbgrader ``points``, else 1.
    """

    notebook: str
    number: int
    cell: int
    status: str
    detail: str
    title: str = ""
    points: float = 1.0

    @property
    def passed(self) -> bool:
        return self.status == "correct"


def outcome(outputs: Iterable[dict]) -> tuple[str, str]:
    """``(status, detail)`` of an exercise cell from its outputs (see :class:`ExerciseResult`).

    Examples
    --------
    >>> outcome([{"output_type": "stream", "name": "stdout", "text": "[correct] x: ok\\n"}])
    ('correct', '[correct] x: ok')
    >>> outcome([{"output_type": "error", "ename": "NotImplementedError", "evalue": ""}])[0]
    'not done'
    """
    texts = []
    for output in outputs:
        if output["output_type"] == "error":
            if output["ename"] == "NotImplementedError":
                return "not done", "NotImplementedError: the exercise is not answered yet"
            return "error", f"{output['ename']}: {output['evalue']}"
        if output["output_type"] == "stream":
            texts.append(output["text"])
        else:
            texts.append(output.get("data", {}).get("text/plain", ""))
    text = "\n".join(texts)
    verdicts = _VERDICT.findall(text)
    if not verdicts:
        return "no verdict", "no [correct] / [not yet] verdict was shown"
    shown = "\n".join(line for line in text.splitlines()
                      if _VERDICT.match(line) or line.startswith("  hint:"))
    return ("correct" if set(verdicts) == {"correct"} else "not yet"), shown


def check_notebook(path: Path, timeout: int = 120) -> list[ExerciseResult]:
    """Run the notebook at ``path`` as :func:`check` does and score each exercise.

    The code cells up to and including the last exercise run in order in one ``python3``
    kernel, with the notebook's folder as working directory, except non-exercise cells tagged
    :data:`SKIP_TAG`; an error does not stop the run. The file is not changed.

    Parameters
    ----------
    path : Path
    timeout : int
        Seconds a cell may run; then the kernel is interrupted and the cell counts as an error.

    Returns
    -------
    list of ExerciseResult
        One per exercise cell, in order (empty if the notebook has none: nothing runs).

    Raises
    ------
    InvalidNotebookError
        If ``path`` cannot be read or is not a notebook (:func:`read_notebook`).
    """
    nb = read_notebook(path)
    exercises = exercise_cells(nb)
    if not exercises:
        return []
    run = [i for i, cell in enumerate(nb.cells[:exercises[-1] + 1]) if cell.cell_type == "code"
           and (i in exercises or SKIP_TAG not in cell.metadata.get("tags", ()))]
    copy = nbformat.v4.new_notebook(metadata=nb.metadata,
                                    cells=[nbformat.from_dict(nb.cells[i]) for i in run])
    # IPC sockets in a private folder: no TCP warning from the kernel, nothing left behind
    with tempfile.TemporaryDirectory(prefix="fest-kernel-") as sockets:
        km = KernelManager(kernel_name="python3", transport="ipc",
                           ip=os.path.join(sockets, "kernel"))
        NotebookClient(copy, km=km, timeout=timeout, allow_errors=True,
                       interrupt_on_timeout=True, record_timing=False,
                       resources={"metadata": {"path": str(path.resolve().parent)}}).execute()
    outputs = dict(zip(run, (cell.outputs for cell in copy.cells), strict=True))
    return [ExerciseResult(str(path), number, cell + 1, *outcome(outputs.get(cell, [])),
                           title=_title(nb, cell, number), points=_points(nb.cells[cell]))
            for number, cell in enumerate(exercises, start=1)]


def _title(nb: nbformat.NotebookNode, index: int, number: int) -> str:
    """The bold ``**Exercise ...**`` of the nearest markdown cell above cell ``index``."""
    for cell in reversed(nb.cells[:index]):
        if cell.cell_type == "markdown":
            found = _TITLE.findall(cell.source)
            if found:
                return " ".join(found[-1].split())
    return f"Exercise {number}"


def _points(cell: nbformat.NotebookNode) -> float:
    points = cell.metadata.get("nbgrader", {}).get("points", 1)
    return float(points)


def format_report(results: Sequence[ExerciseResult]) -> str:
    """The per-exercise scores as text: one block per notebook and a total line.

    Examples
    --------
    >>> print(format_report([
    ...     ExerciseResult("a.ipynb", 1, 4, "correct", "[correct] x: ok", "Exercise 1 (x)"),
    ...     ExerciseResult("a.ipynb", 2, 6, "not done", "NotImplementedError")]))
    a.ipynb
      Exercise 1 (x), cell 4: correct
        [correct] x: ok
      exercise 2, cell 6: not done
        NotImplementedError
      score: 1/2
    total: 1/2 exercises correct
    """
    lines: list[str] = []
    notebooks = dict.fromkeys(r.notebook for r in results)
    for notebook in notebooks:
        mine = [r for r in results if r.notebook == notebook]
        lines.append(notebook)
        for r in mine:
            lines.append(f"  {r.title or f'exercise {r.number}'}, cell {r.cell}: {r.status}")
            lines += [f"    {line}" for line in r.detail.splitlines()]
        lines.append(f"  score: {sum(r.passed for r in mine)}/{len(mine)}")
    lines.append(f"total: {sum(r.passed for r in results)}/{len(results)} exercises correct")
    return "\n".join(lines)


@dataclass(frozen=True)
class GradeRow:
    """One line of a gradebook: one exercise of one student's notebook.

    Attributes
    ----------
    student : str
        The name of the student's folder.
    notebook : str
        The notebook's file name.
    exercise : int
        Its number in the notebook (1 for the first).
    title : str
        As :attr:`ExerciseResult.title`.
    verdict : str
        As :attr:`ExerciseResult.status`; a notebook missing from a student's folder gives
        ``"missing"`` for each exercise the other students' copies have.
    points : float
        Points earned: the exercise's points when the verdict is ``"correct"``, else 0.
    possible : float
        The exercise's points.
    """

    student: str
    notebook: str
    exercise: int
    title: str
    verdict: str
    points: float
    possible: float


def grade(submissions: Path, timeout: int = 120) -> list[GradeRow]:
    """Score every student's notebooks: one sub-folder of ``submissions`` per student.

    Each ``*.ipynb`` of each sub-folder is run by :func:`check_notebook`. A notebook that
    some students handed in and others did not counts as ``"missing"`` for the others, one
    row per exercise, so every student has the same rows.

    Raises
    ------
    InvalidNotebookError
        If ``submissions`` holds no sub-folder with a notebook.
    """
    students = sorted(p for p in Path(submissions).iterdir()
                      if p.is_dir() and not p.name.startswith(".") and any(p.glob("*.ipynb")))
    if not students:
        raise InvalidNotebookError(f"{str(submissions)!r} holds no student folder with a "
                                   "notebook; expected SUBMISSIONS/STUDENT/NOTEBOOK.ipynb")
    scored = {student.name: {path.name: check_notebook(path, timeout)
                             for path in sorted(student.glob("*.ipynb"))}
              for student in students}
    exercises: dict[str, list[ExerciseResult]] = {}
    for notebooks in scored.values():
        for name, results in notebooks.items():
            if len(results) > len(exercises.get(name, [])):
                exercises[name] = results
    rows = []
    for student, notebooks in scored.items():
        for name in sorted(exercises):
            for r in notebooks.get(name) or [
                    ExerciseResult(name, e.number, e.cell, "missing", "", e.title, e.points)
                    for e in exercises[name]]:
                rows.append(GradeRow(student, name, r.number, r.title, r.status,
                                     r.points if r.passed else 0.0, r.points))
    return rows


def write_gradebook(rows: Sequence[GradeRow], path: Path) -> None:
    """Write the rows as CSV: student, notebook, exercise, title, verdict, points, possible."""
    fields = ["student", "notebook", "exercise", "title", "verdict", "points", "possible"]
    with open(path, "w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(fields)
        for row in rows:
            writer.writerow([getattr(row, f) for f in fields])


def format_summary(rows: Sequence[GradeRow]) -> str:
    """One line per student: exercises correct and points, as a text table.

    Examples
    --------
    >>> print(format_summary([GradeRow("ana", "a.ipynb", 1, "Exercise 1", "correct", 2, 2),
    ...                       GradeRow("ana", "a.ipynb", 2, "Exercise 2", "not yet", 0, 1),
    ...                       GradeRow("bo", "a.ipynb", 1, "Exercise 1", "missing", 0, 2),
    ...                       GradeRow("bo", "a.ipynb", 2, "Exercise 2", "correct", 1, 1)]))
    student  correct  points
    ana      1/2      2/3
    bo       1/2      1/3
    """
    table = [("student", "correct", "points")]
    for student in dict.fromkeys(r.student for r in rows):
        mine = [r for r in rows if r.student == student]
        correct = sum(r.verdict == "correct" for r in mine)
        table.append((student, f"{correct}/{len(mine)}",
                      f"{_number(sum(r.points for r in mine))}/"
                      f"{_number(sum(r.possible for r in mine))}"))
    widths = [max(len(line[k]) for line in table) for k in range(3)]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)).rstrip()
                     for line in table)


def _number(x: float) -> str:
    return f"{x:g}"
