"""End to end: a notebook in JupyterLab, in headless chromium, redraws when its slider moves.

Collected only with ``pytest --browser`` (``make test-browser``, which installs chromium and
playwright). The test starts its own JupyterLab on a free port of 127.0.0.1 with a random token,
a private HOME and a temporary root folder holding a copy of the notebook (so autosave can never
touch the committed file), opens the notebook, runs all cells, steps the first slider labelled
:data:`SLIDER_LABEL` by one with an arrow key, and checks that the ``<img>`` of the figure in
that cell's widget output gets a new ``src``. Then it checks that the structure drawing is
displayed at a width where its labels meet the legibility rule: the same figure, made in this
process from the notebook's own cells (:func:`_explorer_figure`), has its smallest text scaled
by the displayed width of the ``<img>`` over its natural width, and that must be at least
:data:`fest.teaching.legibility.MIN_TEXT_PX`. It always stops the server it started
(SIGTERM, then kill).

``FEST_BROWSER_NOTEBOOK`` names another notebook to drive (development); the default is
:data:`NOTEBOOK`, in which that slider must redraw a matplotlib figure shown in a widget
output of its cell.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import pytest
from playwright.sync_api import Page, expect

from fest.teaching.legibility import MIN_TEXT_PX, check_legibility

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "notebooks" / "06_decision_trees_and_difference_graphs.ipynb"
#: The description of the slider to move (``fest.teaching.widgets.InsertionExplorer``'s).
SLIDER_LABEL = "insertions"
#: Seconds for the server to answer, and for each wait in the page.
SERVER_TIMEOUT = 60
PAGE_TIMEOUT = 60
# the news toast of JupyterLab would cover part of the page
SETTINGS = {"@jupyterlab/apputils-extension/notification.jupyterlab-settings":
            {"fetchNews": "false"}}


@dataclass(frozen=True)
class Server:
    url: str
    token: str
    log: Path


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _notebook() -> Path:
    path = Path(os.environ.get("FEST_BROWSER_NOTEBOOK", NOTEBOOK))
    if not path.exists():  # a missing notebook must not pass silently
        pytest.fail(f"{path} does not exist (set FEST_BROWSER_NOTEBOOK to test another)")
    return path


def _wait_until_up(proc: subprocess.Popen, url: str, log: Path) -> None:
    deadline = time.monotonic() + SERVER_TIMEOUT
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"jupyter lab exited with {proc.returncode}:\n{log.read_text()}")
        try:
            with urllib.request.urlopen(url, timeout=2) as response:
                if response.status == 200:
                    return
        except (urllib.error.URLError, ConnectionError):
            pass
        time.sleep(0.25)
    pytest.fail(f"jupyter lab did not answer {url} in {SERVER_TIMEOUT} s:\n{log.read_text()}")


@pytest.fixture
def server(tmp_path: Path) -> Iterator[Server]:
    """JupyterLab serving a copy of the notebook; stopped after the test, whatever happened."""
    notebook = _notebook()
    home, root = tmp_path / "home", tmp_path / "root"
    settings_dir = home / ".jupyter" / "lab" / "user-settings"
    for name, values in SETTINGS.items():
        (settings_dir / name).parent.mkdir(parents=True, exist_ok=True)
        (settings_dir / name).write_text(json.dumps(values))
    root.mkdir()
    shutil.copy(notebook, root / notebook.name)
    port, token = _free_port(), secrets.token_hex(16)
    env = {**os.environ, "HOME": str(home)}
    env.pop("MPLBACKEND", None)  # the kernel inherits it; Agg would make figures vanish
    log = tmp_path / "jupyter.log"
    with log.open("w") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ip=127.0.0.1",
             f"--port={port}", f"--IdentityProvider.token={token}",
             f"--ServerApp.root_dir={root}", "--allow-root"],
            cwd=root, env=env, stdout=out, stderr=subprocess.STDOUT)
    try:
        url = f"http://127.0.0.1:{port}"
        _wait_until_up(proc, f"{url}/api/status?token={token}", log)
        yield Server(f"{url}/lab/tree/{notebook.name}", token, log)
    finally:
        proc.terminate()  # SIGTERM: shuts the kernels down and removes runtime files
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _explorer_figure(notebook: Path, value: int) -> object:
    """The figure the notebook's explorer shows at slider ``value``, made in this process:
    the code cells before the explorer's are run, then its expression (without ``.widget``)."""
    matplotlib.use("Agg")
    cells = [c for c in json.loads(notebook.read_text())["cells"] if c["cell_type"] == "code"]
    namespace: dict = {"display": lambda *args, **kwargs: None}
    for cell in cells:
        code = "".join(line for line in cell["source"] if not line.lstrip().startswith("%"))
        if "Explorer(" in code:
            explorer = eval(code.strip().removesuffix(".widget"), namespace)
            explorer.slider.value = value
            return explorer.figure
        exec(compile(code, "cell", "exec"), namespace)
    pytest.fail(f"{notebook} has no explorer cell")


def _run_all_cells(page: Page) -> None:
    page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(r"^Run$")).click()
    page.locator(".lm-Menu-itemLabel", has_text=re.compile(r"^Run All Cells$")).click()


def test_slider_redraws_the_figure(server: Server, page: Page) -> None:
    expect.set_options(timeout=PAGE_TIMEOUT * 1000)
    page.set_default_timeout(PAGE_TIMEOUT * 1000)
    page.goto(f"{server.url}?token={server.token}")
    # the toolbar's indicator is idle before a kernel exists: wait on the status bar
    expect(page.locator(".jp-StatusBar-TextItem",
                        has_text=re.compile(r"ipykernel.*\| Idle"))).to_be_visible()
    _run_all_cells(page)

    slider = page.locator(".widget-slider", has=page.locator(
        ".widget-label", has_text=re.compile(f"^{SLIDER_LABEL}$"))).first
    cell = page.locator(".jp-CodeCell", has=slider)
    handle = slider.locator(".noUi-handle")
    readout = slider.locator(".widget-readout")
    image = cell.locator(".widget-output img").first
    expect(image).to_have_attribute("src", re.compile(r"^data:image/png;base64,"))
    before_src, before_value = image.get_attribute("src"), readout.text_content()

    handle.click()
    at_max = handle.get_attribute("aria-valuenow") == handle.get_attribute("aria-valuemax")
    page.keyboard.press("ArrowLeft" if at_max else "ArrowRight")
    expect(readout).not_to_have_text(before_value or "")
    expect(image).to_have_attribute("src", re.compile(r"^data:image/png;base64,"))
    expect(image).not_to_have_attribute("src", before_src or "")

    # the drawing is shown at a width where its labels meet the legibility rule
    natural, shown = image.evaluate(
        "img => [img.naturalWidth, img.getBoundingClientRect().width]")
    report = check_legibility(_explorer_figure(_notebook(), int(readout.text_content())),
                              dpi=100, cell_width_px=float("inf"))
    assert natural > 0 and shown > 0
    displayed = report.min_text_px * min(1.0, shown / natural)
    assert displayed >= MIN_TEXT_PX, (
        f"labels {displayed:.1f} px high: the {natural} px wide drawing is shown "
        f"{shown:.0f} px wide ({report})")
