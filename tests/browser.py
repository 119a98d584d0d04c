"""Open a page in headless Chromium (the system's, driven by Playwright) as a person would."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from ci import in_ci, missing

CHROMIUM = Path("/usr/bin/chromium")
# No background traffic: the machine has no network, and Chromium would fill the log.
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@dataclass
class Opened:
    problems: list[str]
    requests: list[str]
    images: list[dict[str, Any]]
    tables: int
    title: str


def open_in_chromium(page_path: Path, screenshot: Path) -> Opened:
    """Load ``page_path``; console errors, requests, the images as drawn, a full-page screenshot."""
    if not CHROMIUM.exists():
        missing(f"{CHROMIUM} is not installed", "apt-get install chromium; .ci/run installs it on CI")
    if in_ci():
        from playwright.sync_api import sync_playwright
    else:
        sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    problems: list[str] = []
    requests: list[str] = []
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        browser = pw.chromium.launch_persistent_context(
            profile, executable_path=str(CHROMIUM), headless=True, args=ARGS, viewport={"width": 1280, "height": 900}
        )
        try:
            page = browser.new_page()
            page.on("console", lambda m: problems.append(f"{m.type}: {m.text}") if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.on("requestfailed", lambda r: problems.append(f"failed request: {r.url[:80]}"))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(page_path.as_uri(), wait_until="load")
            images = page.evaluate(
                """() => Array.from(document.images).map(img => {
                    const box = img.getBoundingClientRect();
                    return {complete: img.complete, natural: [img.naturalWidth, img.naturalHeight],
                            shown: [box.width, box.height], alt: img.alt};
                })"""
            )
            tables = page.evaluate("() => document.querySelectorAll('table').length")
            title = page.title()
            page.screenshot(path=str(screenshot), full_page=True)
        finally:
            browser.close()
    return Opened(problems, requests, images, tables, title)
