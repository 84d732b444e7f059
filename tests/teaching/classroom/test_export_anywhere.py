"""A student copy works outside the repository: exported to a temporary folder and run there
from top to bottom, the notebooks that read committed data find it (:mod:`fest.data`), and
the only cells that fail are the exercises left to the student (their stubs raise
NotImplementedError; a check cell may fail on the missing answer)."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import nbformat
import pytest
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

from fest.teaching import classroom
from tests.helpers import ROOT

# the notebooks that read committed results or measurements
READERS = sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb")
                 if "fest.data.path(" in p.read_text(encoding="utf-8"))


#: The one reader run end to end from an exported copy (the quickest; every notebook already
#: runs once under nbval, and the others reach their data the same way, checked below).
RUN_OUTSIDE = "14_conclusion.ipynb"


def test_the_data_readers_are_found() -> None:
    assert {"08_hexq.ipynb", "09_experiments.ipynb", "10_scaling.ipynb",
            "13_learning_the_structure.ipynb", RUN_OUTSIDE} <= set(READERS)


@pytest.mark.parametrize("name", READERS)
def test_readers_reach_data_only_through_the_package(name: str) -> None:
    """No code cell opens a path relative to the notebook's folder (``../data``, ``data/``)."""
    nb = nbformat.read(ROOT / "notebooks" / name, as_version=4)
    relative = [i + 1 for i, cell in enumerate(nb.cells) if cell.cell_type == "code"
                and re.search(r"[\"'](\.\./)*data/", cell.source)]
    assert not relative, (name, relative)   # cells numbered from 1, as JupyterLab does


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("course")
    assert not out.resolve().is_relative_to(ROOT)
    classroom.export(ROOT / "notebooks", out)
    return out


def _execute(path: Path) -> nbformat.NotebookNode:
    nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory(prefix="fest-kernel-") as sockets:
        km = KernelManager(kernel_name="python3", transport="ipc",
                           ip=os.path.join(sockets, "kernel"))
        try:
            NotebookClient(nb, km=km, timeout=600, allow_errors=True, record_timing=False,
                           resources={"metadata": {"path": str(path.parent)}}).execute()
        finally:
            if km.has_kernel:
                km.shutdown_kernel(now=True)
    return nb


@pytest.mark.slow
def test_a_student_copy_runs_outside_the_repository(exported: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    name = RUN_OUTSIDE
    monkeypatch.delenv("FEST_DATA", raising=False)
    monkeypatch.chdir(exported)
    nb = _execute(exported / name)
    exercises = set(classroom.exercise_cells(nb))
    failed = {i: out for i, cell in enumerate(nb.cells) if cell.cell_type == "code"
              for out in cell.outputs if out.output_type == "error"}
    assert any(classroom.STUB in cell.source for cell in nb.cells), name
    # a stub raises where it runs: in its cell, or in a cell that calls the student's function
    outside = {i + 1: f"{out.ename}: {out.evalue}" for i, out in failed.items()
               if i not in exercises and out.ename != "NotImplementedError"}
    assert not outside, (name, outside)   # cells numbered from 1, as JupyterLab does
