"""Headless Chromium (Debian's ``/usr/bin/chromium``) driven by Playwright: the map's screenshot and first paint.

Used by ``sar-gcs demo`` (``map.png``) and the browser tests. Playwright downloads no browser here: it drives the
system's Chromium. :func:`browser_missing` says why none can be used (no Chromium, or no Playwright).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)  # fmt: skip
READY = "document.body.dataset.ready === 'true'"
INSTALL_HINT = "apt-get install -y chromium"


def browser_missing() -> str | None:
    """Why the map cannot be opened in a browser here, ``None`` when it can."""
    if not Path(CHROMIUM).is_file() and shutil.which("chromium") is None:
        return f"no Chromium at {CHROMIUM} ({INSTALL_HINT})"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed (pip install -e '.[test]')"
    return None


@contextmanager
def chromium_page(width: int = 1400, height: int = 900) -> Iterator[Any]:
    """A page in a fresh headless Chromium (closed on exit)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_ARGS), headless=True)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            yield page
        finally:
            browser.close()


def open_map(page: Any, url: str, timeout_s: float = 30.0) -> float:
    """Navigate to the map and wait until every layer is drawn; the page's first paint in ms (navigation
    start to all layers and overlays drawn, as the page measures it)."""
    page.goto(url, wait_until="domcontentloaded", timeout=timeout_s * 1000)
    page.wait_for_function(READY, timeout=timeout_s * 1000)
    first_paint_ms: float = page.evaluate("window.sarMap.firstPaintMs")
    return first_paint_ms


def screenshot(url: str, out: Path, timeout_s: float = 30.0) -> float:
    """Open the map at ``url``, wait for it to draw, write a PNG screenshot to ``out``; the first paint in ms."""
    with chromium_page() as page:
        first_paint_ms = open_map(page, url, timeout_s)
        page.wait_for_timeout(300)  # let the image overlays decode before the picture
        out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(out))
    return first_paint_ms
