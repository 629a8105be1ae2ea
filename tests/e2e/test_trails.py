"""The map's trails in a real headless browser: a robot gets one when it moves relative to
the swarm (the emulator's random walk), not when the swarm moves as one rigid body (the
emulator's rotation, shown aligned to truth) or only the anchor-free frame drifts."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from bridges.emulator import EmulatorConfig
from tests.e2e.browser import LAPTOP, chromium
from tests.e2e.conftest import LiveService, live_config

pytestmark = [pytest.mark.browser, pytest.mark.slow]

ROBOTS = 25
TRAILS = "Number(document.getElementById('map').dataset.trails || 0)"


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with chromium() as b:
        yield b


def open_console(browser: Any, svc: LiveService) -> Any:
    page = browser.new_page(viewport=LAPTOP)
    page.goto(svc.url + "/")
    page.wait_for_function("document.getElementById('conn').textContent === 'live'", timeout=10_000)
    return page


def trails_over(page: Any, seconds: float) -> list[int]:
    """The map's trail count, sampled every 0.25 s for `seconds`."""
    counts: list[int] = []
    for _ in range(int(seconds / 0.25)):
        page.wait_for_timeout(250)
        counts.append(int(page.evaluate(TRAILS)))
    return counts


def test_walking_robots_draw_trails(browser: Any, tmp_path: Any) -> None:
    emu = EmulatorConfig(robots=ROBOTS, radius_m=0.4, noise_std_m=0.005, motion="walk",
                         speed_m_s=0.05, seed=4)  # fmt: skip
    svc = LiveService(live_config(tmp_path), emu).start()
    try:
        page = open_console(browser, svc)
        page.wait_for_function(f"{TRAILS} >= {ROBOTS // 2}", timeout=30_000)
        # a random walk sometimes doubles back within a second: most robots keep a trail,
        # none of the samples loses most of them
        counts = trails_over(page, 2.0)
        assert sorted(counts)[len(counts) // 2] >= ROBOTS // 2, counts
        assert min(counts) >= ROBOTS // 3, counts
    finally:
        svc.stop()


TURNED = "Math.abs(Math.atan2(window.dclConsole.toRef.s, window.dclConsole.toRef.c))"


def test_a_swarm_turning_as_one_draws_no_trail(browser: Any, tmp_path: Any) -> None:
    emu = EmulatorConfig(robots=ROBOTS, radius_m=0.4, noise_std_m=0.005, motion="rotate",
                         speed_m_s=0.1, seed=4)  # fmt: skip
    svc = LiveService(live_config(tmp_path), emu).start()
    try:
        page = open_console(browser, svc)
        assert page.is_checked("#show-truth")  # the map shows the estimate aligned to truth
        page.wait_for_function("window.dclConsole.trails.size > 0", timeout=10_000)
        first = int(page.evaluate("window.dclConsole.tick.tick"))
        # the estimate's first seconds move every robot: once those have aged out of the 10 s
        # trail window, none, while the swarm keeps turning
        page.wait_for_function(
            f"window.dclConsole.tick.tick >= {first + 120} && {TRAILS} === 0", timeout=60_000
        )
        turned = float(page.evaluate(TURNED))
        assert max(trails_over(page, 4.0)) == 0
        assert int(page.get_attribute("#map", "data-robots")) == ROBOTS
        assert float(page.evaluate(TURNED)) > turned + 0.1  # rad: it did turn meanwhile
    finally:
        svc.stop()
