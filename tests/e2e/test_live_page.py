"""The live page in a real headless browser (Debian's Chromium driven by Playwright)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.e2e.conftest import LiveService

pytestmark = [pytest.mark.browser, pytest.mark.slow]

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


@pytest.fixture(scope="module")
def page() -> Iterator[Any]:
    if not CHROMIUM.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing (apt-get install -y chromium)")
        pytest.skip(f"{CHROMIUM} is missing")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        yield page
        browser.close()


def painted_pixels(page: Any, canvas_id: str) -> int:
    """Pixels of a canvas that are not transparent."""
    return int(
        page.evaluate(
            """(id) => { const c = document.getElementById(id);
                const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                let n = 0; for (let k = 3; k < d.length; k += 4) if (d[k] > 0) n++; return n; }""",
            canvas_id,
        )
    )


def test_page_shows_every_robot_and_a_moving_chart(
    live: LiveService, page: Any, tmp_path: Path
) -> None:
    import matplotlib.image

    page.goto(live.url + "/")
    page.wait_for_function("document.getElementById('conn').textContent === 'live'", timeout=10_000)
    page.wait_for_function("document.getElementById('map').dataset.robots === '25'", timeout=10_000)
    assert page.text_content("#robot-count") == "25"
    assert page.text_content("#method") == "dcl-sparse"
    page.wait_for_function("Number(document.getElementById('chart').dataset.points) >= 3")
    points_1 = int(page.get_attribute("#chart", "data-points"))
    chart_1 = page.evaluate("document.getElementById('chart').toDataURL()")
    page.wait_for_timeout(1000)
    points_2 = int(page.get_attribute("#chart", "data-points"))
    chart_2 = page.evaluate("document.getElementById('chart').toDataURL()")
    assert points_2 >= points_1 + 5, (points_1, points_2)
    assert chart_2 != chart_1, "the chart did not move"
    assert painted_pixels(page, "map") > 2000
    assert painted_pixels(page, "chart") > 500
    assert page.text_content("#ale") not in ("–", "")

    shot = tmp_path / "live_page.png"
    page.screenshot(path=str(shot), full_page=True)
    img = matplotlib.image.imread(shot)[..., :3]
    colours = np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    assert img.std() > 0.05 and len(colours) > 50, "the screenshot is blank"
    keep = os.environ.get("DCL_GCS_SCREENSHOT")
    if keep:
        Path(keep).write_bytes(shot.read_bytes())
