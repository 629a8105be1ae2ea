"""A real headless browser for the page tests (Debian's Chromium driven by Playwright), and
the checks they share."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
LAPTOP = {"width": 1280, "height": 800}
DESKTOP = {"width": 1920, "height": 1080}


@contextmanager
def chromium() -> Iterator[Any]:
    """A launched browser (skips without Chromium, fails in CI)."""
    if not CHROMIUM.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing (apt-get install -y chromium)")
        pytest.skip(f"{CHROMIUM} is missing")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            yield browser
        finally:
            browser.close()


def painted_pixels(page: Any, canvas_id: str, rgb: tuple[int, int, int] | None = None) -> int:
    """Pixels of a canvas that are not transparent (or, with rgb, of about that colour)."""
    return int(
        page.evaluate(
            """([id, rgb]) => { const c = document.getElementById(id);
                const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                let n = 0;
                for (let k = 0; k < d.length; k += 4) {
                  if (d[k + 3] === 0) continue;
                  if (!rgb || (Math.abs(d[k] - rgb[0]) < 24 && Math.abs(d[k + 1] - rgb[1]) < 24
                      && Math.abs(d[k + 2] - rgb[2]) < 24)) n++;
                }
                return n; }""",
            [canvas_id, list(rgb) if rgb else None],
        )
    )


def row_cells(page: Any, robot_id: int) -> list[str]:
    """The vehicle table's cells of one robot (empty if it has no row)."""
    cells: list[str] = page.evaluate(
        """(id) => { const tr = document.querySelector(`#vehicles tbody tr[data-id="${id}"]`);
            return tr ? [...tr.cells].map((c) => c.textContent) : []; }""",
        robot_id,
    )
    return cells


COLUMNS = [
    "id",
    "type",
    "status",
    "x",
    "y",
    "std",
    "deg",
    "packets",
    "loss",
    "rate",
    "seen",
    "signed",
]


def row(page: Any, robot_id: int) -> dict[str, str]:
    return dict(zip(COLUMNS, row_cells(page, robot_id), strict=False))


def keep_screenshot(page: Any, name: str) -> None:
    """With DCL_GCS_SCREENSHOT_DIR set (to docs/ for the README), keep a screenshot there."""
    folder = os.environ.get("DCL_GCS_SCREENSHOT_DIR")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(folder) / name))
