"""Every figure a notebook displays meets the legibility rule (``fest.teaching.legibility``).

Each notebook is executed as ``make notebooks`` executes it, with a cell put in front that
wraps ``FigureCanvasBase.print_figure`` and one before each code cell that says which cell
runs. Whatever path a figure takes to the screen (a cell's last value, ``display``,
``plt.show``, a widget's output), Jupyter renders it through that method, so every figure is
checked at the resolution it is shown at, just before it is shown. The cell numbers in the
messages are the ones JupyterLab shows (from 1, markdown included).
"""

from __future__ import annotations

import json
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))

_PROBE = """\
from matplotlib.backend_bases import FigureCanvasBase as _FestCanvas
from fest.teaching.legibility import check_legibility as _fest_check

_fest_found, _fest_cell = [], [None]
_fest_print_figure = _FestCanvas.print_figure


def _fest_checked(self, *args, **kwargs):
    found = _fest_check(self.figure)
    _fest_found.append([_fest_cell[0], found.min_text_px, list(found.problems)])
    return _fest_print_figure(self, *args, **kwargs)


_FestCanvas.print_figure = _fest_checked
"""
_REPORT = "import json as _fest_json; print(_fest_json.dumps(_fest_found))"


def displayed_figures(path: Path) -> list[tuple[int, float, list[str]]]:
    """Execute the notebook at ``path``; (cell number, smallest text px, problems) per figure
    displayed, cells numbered from 1 as JupyterLab shows them."""
    nb = nbformat.read(path, as_version=4)
    cells = [nbformat.v4.new_code_cell(_PROBE)]
    for number, cell in enumerate(nb.cells, start=1):
        if cell.cell_type == "code":
            cells.append(nbformat.v4.new_code_cell(f"_fest_cell[0] = {number}"))
        cells.append(cell)
    nb.cells = [*cells, nbformat.v4.new_code_cell(_REPORT)]
    client = NotebookClient(nb, kernel_name="python3", timeout=120, record_timing=False,
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    return [tuple(f) for f in json.loads(nb.cells[-1].outputs[0]["text"])]


@pytest.fixture(autouse=True)
def _kernel_env(monkeypatch: pytest.MonkeyPatch) -> None:
    # The same environment as `make notebooks` and nbval (the kernel inherits it).
    monkeypatch.setenv("PYTHONHASHSEED", "0")
    monkeypatch.setenv("TQDM_DISABLE", "1")
    monkeypatch.delenv("MPLBACKEND", raising=False)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_every_displayed_figure_is_legible(path: Path) -> None:
    figures = displayed_figures(path)
    bad = [f"cell {cell}: min text {px:.1f} px; " + "; ".join(problems[:4])
           + (f" (+{len(problems) - 4} more)" if len(problems) > 4 else "")
           for cell, px, problems in figures if problems]
    assert not bad, f"{path.name}: figures breaking the rule:\n" + "\n".join(bad)


def test_the_probe_sees_the_figures_a_notebook_displays(tmp_path: Path) -> None:
    """The probe counts a cell's last value, ``display`` and ``plt.show``, and finds a small
    text (so a notebook that shows no figure, or a broken probe, cannot pass unseen)."""
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(src) for src in (
        "%matplotlib inline\nimport matplotlib.pyplot as plt\nfrom matplotlib.figure import Figure",
        "fig = Figure(figsize=(4, 3)); ax = fig.subplots(); ax.set_title('ok', fontsize=12); fig",
        "fig = Figure(figsize=(4, 3)); ax = fig.subplots(); ax.text(0.5, 0.5, 'tiny', fontsize=3)"
        "\ndisplay(fig)",
        "plt.plot([0, 1]); plt.show()",
    )]
    path = tmp_path / "probe.ipynb"
    nbformat.write(nb, path)
    figures = displayed_figures(path)
    assert [cell for cell, _, _ in figures] == [2, 3, 4]
    assert not figures[0][2] and not figures[2][2]
    assert any("'tiny'" in p for p in figures[1][2])

