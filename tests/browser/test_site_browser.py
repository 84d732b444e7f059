"""End to end: the static site (``make site``) shows its figures and drawings in chromium.

Collected only with ``pytest --browser`` (``make test-browser``). The site is built into a
temporary folder by ``tools/build_site.py`` and opened from the file system, as a reader who
downloaded it would: the home page must show the overview figure, and the page of notebook 06
its structure drawings, each loaded (a natural size) and displayed at a readable width.
"""

from __future__ import annotations

import re
import sys
import urllib.parse
from pathlib import Path

import pytest
from playwright.sync_api import Page

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import build_site  # noqa: E402

#: A displayed image narrower than this is not a figure anyone reads.
MIN_WIDTH = 300


def _images(page: Page) -> list[dict]:
    """Every ``<img>`` of the page's content: its source, natural and displayed widths."""
    return page.eval_on_selector_all(
        "article img", "els => els.map(e => ({src: e.getAttribute('src'), "
        "natural: e.naturalWidth, shown: e.getBoundingClientRect().width}))")


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_site.build(tmp_path_factory.mktemp("site") / "site").parent


def test_home_page_shows_the_overview_figure_and_notebook_pages_their_drawings(
        site: Path, page: Page) -> None:
    page.goto((site / "index.html").as_uri())
    page.wait_for_load_state("load")
    home = _images(page)
    overview = [i for i in home if i["src"].endswith("overview.png")]
    assert overview, home
    assert overview[0]["natural"] > 0 and overview[0]["shown"] >= MIN_WIDTH, overview
    page.goto((site / "notebooks" / "06_decision_trees_and_difference_graphs.html")
              .as_uri())
    page.wait_for_load_state("load")
    drawings = _images(page)
    assert len(drawings) >= 3, drawings
    assert all(i["natural"] > 0 for i in drawings), drawings     # every image loaded
    assert max(i["shown"] for i in drawings) >= MIN_WIDTH, drawings
    assert page.get_by_text("difference graph").first.is_visible()


def test_every_relative_link_of_every_page_has_its_target(site: Path) -> None:
    """Links between pages (notebook markdown included) point to files the site has."""
    broken = []
    for html in sorted(p for p in site.rglob("*.html") if p.name != "404.html"):  # a server's
        for href in re.findall(r'href="([^"#]+)(?:#[^"]*)?"', html.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:|/", href):        # a URL or a server path: not a page link
                continue
            if not (html.parent / urllib.parse.unquote(href)).exists():
                broken.append(f"{html.relative_to(site)} -> {href}")
    assert not broken, broken[:20]


def test_formulas_are_drawn_as_mathml_without_a_network(site: Path, page: Page) -> None:
    """Notebook 02's formulas are MathML that chromium lays out (no MathJax is loaded)."""
    page.goto((site / "notebooks" / "02_value_and_policy_iteration.html").as_uri())
    page.wait_for_load_state("load")
    widths = page.eval_on_selector_all(
        "article math", "els => els.map(e => e.getBoundingClientRect().width)")
    assert len(widths) >= 10 and all(w > 0 for w in widths), widths
    text = page.inner_text("article")
    assert "$\\gamma$" not in text and "\\leftarrow" not in text
