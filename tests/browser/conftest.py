"""What the browser tests share: a page of the system's headless chromium.

No ``playwright install`` (it downloads browsers): the system chromium is launched, with the
flags that let it run as root in a container.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator

import pytest


@pytest.fixture
def page() -> Iterator:
    """A 1400 x 1000 page of headless chromium, closed after the test."""
    # imported here: plain pytest never collects tests/browser, nor needs playwright
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=shutil.which("chromium"), headless=True,
            args=["--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"])
        try:
            yield browser.new_page(viewport={"width": 1400, "height": 1000})
        finally:
            browser.close()
