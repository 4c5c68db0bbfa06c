"""Open an HTML report in headless Chromium and check what a person would see.

Used by the browser tests of the campaign and monitoring reports.  Chromium is Debian's
``chromium`` package (``/usr/bin/chromium``, installed by ``.ci/run`` when missing), driven by
Playwright with no browser download and no network.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-dev-shm-usage"]


def chromium_path() -> str:
    path = os.environ.get("OMA_CHROMIUM") or shutil.which("chromium") or \
        shutil.which("chromium-browser")
    if not path:
        pytest.skip("no chromium on this machine (Debian package 'chromium')")
    return path


def screenshot_dir() -> Path:
    d = Path(os.environ.get("OMA_SCREENSHOTS", ROOT / "build" / "screenshots"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def inspect_report(html: Path, screenshot: str, *, zoom_figure: str | None = None) -> dict:
    """Load ``html``; return console errors, figure sizes, the zoom result and the screenshot.

    ``zoom_figure``: id of a plotly figure to zoom by dragging across the middle third of
    its plot area (the x range before and after are returned).
    """
    sync_api = pytest.importorskip("playwright.sync_api")
    out = {"errors": [], "figures": [], "images": [], "zoom": None}
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path(), headless=True, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("console", lambda m: out["errors"].append(m.text)
                    if m.type == "error" else None)
            page.on("pageerror", lambda e: out["errors"].append(str(e)))
            page.on("requestfailed", lambda r: out["errors"].append(f"request failed: {r.url}"))
            page.goto(html.resolve().as_uri())
            page.wait_for_load_state("load")
            n_plotly = page.evaluate("document.querySelectorAll('.plotly-graph-div').length")
            if n_plotly:
                page.wait_for_function(
                    "Array.from(document.querySelectorAll('.plotly-graph-div'))"
                    ".every(d => d.querySelector('.main-svg'))", timeout=60_000)
            out["figures"] = page.evaluate(
                "Array.from(document.querySelectorAll('.plotly-graph-div')).map(d => "
                "[d.id, d.getBoundingClientRect().width, d.getBoundingClientRect().height])")
            out["images"] = page.evaluate(
                "Array.from(document.images).map(i => [i.alt, i.naturalWidth, i.naturalHeight])")
            if zoom_figure:
                fig = page.locator(f"#{zoom_figure}")
                fig.scroll_into_view_if_needed()
                before = page.evaluate(
                    f"document.getElementById('{zoom_figure}')._fullLayout.xaxis.range.slice()")
                box = page.locator(f"#{zoom_figure} .nsewdrag").first.bounding_box()
                y = box["y"] + box["height"] / 2
                page.mouse.move(box["x"] + box["width"] / 3, y)
                page.mouse.down()
                page.mouse.move(box["x"] + 2 * box["width"] / 3, y, steps=8)
                page.mouse.up()
                page.wait_for_timeout(300)
                after = page.evaluate(
                    f"document.getElementById('{zoom_figure}')._fullLayout.xaxis.range.slice()")
                out["zoom"] = (before, after)
            shot = screenshot_dir() / screenshot
            page.screenshot(path=str(shot), full_page=True)
            out["screenshot"] = shot
        finally:
            browser.close()
    return out
