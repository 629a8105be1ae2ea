"""The console over `dcl-gcs replay --serve` (a real process, a real browser): pause stops
the tick counter, play resumes it, a seek jumps forward and back to the requested time."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from bridges.emulator import EmulatorConfig
from tests.e2e.browser import LAPTOP, chromium, keep_screenshot
from tests.e2e.conftest import LiveService, live_config

pytestmark = [pytest.mark.browser, pytest.mark.slow]

RECORD_S = 5.0
TICK_HZ = 10  # the service's default tick rate


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A few seconds of the 25-robot lattice, recorded by a live service."""
    folder = tmp_path_factory.mktemp("rec")
    svc = LiveService(
        live_config(folder, record=True),
        EmulatorConfig(robots=25, radius_m=0.4, noise_std_m=0.01),
    ).start()
    time.sleep(RECORD_S)
    svc.stop()
    (path,) = folder.glob("*.mcap")
    return path


@pytest.fixture(scope="module")
def served(recording: Path) -> Iterator[str]:
    exe = Path(sys.executable).with_name("dcl-gcs")
    proc = subprocess.Popen(
        [
            str(exe),
            "replay",
            str(recording),
            "--serve",
            "--speed",
            "0.5",
            "--port",
            "0",
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m, line + (proc.stderr.read() if proc.stderr else "")
        yield f"http://127.0.0.1:{m.group(1)}"
    finally:
        proc.terminate()
        proc.wait(10)


@pytest.fixture
def page(served: str) -> Iterator[Any]:
    with chromium() as browser:
        p = browser.new_page(viewport=LAPTOP)
        errors: list[str] = []
        p.on("pageerror", lambda e: errors.append(str(e)))
        p.goto(served + "/")
        p.wait_for_function("!document.getElementById('replay').hidden", timeout=10_000)
        yield p
        assert errors == [], errors


def tick(page: Any) -> int:
    return int(page.text_content("#tick"))


def seek(page: Any, position_s: float) -> None:
    """Move the seek bar as a user does (the change event fires on release)."""
    page.evaluate(
        """(s) => { const el = document.getElementById('replay-seek'); el.value = String(s);
            el.dispatchEvent(new Event('input')); el.dispatchEvent(new Event('change')); }""",
        position_s,
    )


def test_pause_stops_the_tick_counter_and_seek_jumps(page: Any) -> None:
    page.wait_for_function(
        "Number(document.getElementById('tick').textContent) >= 2", timeout=10_000
    )
    assert float(page.text_content("#replay-length")) >= RECORD_S - 1.5
    assert page.text_content("#replay-run").startswith("dcl-sparse")
    # pause: the counter stops
    page.click("#replay-play")
    page.wait_for_function("document.getElementById('replay-state').textContent === 'paused'")
    page.wait_for_timeout(300)  # a tick already in flight may still arrive
    held = tick(page)
    page.wait_for_timeout(1500)
    assert tick(page) == held
    assert page.text_content("#replay-play") == "Play"
    # seek forward while paused: the estimate jumps to 4.0 s and stays there
    seek(page, 4.0)
    page.wait_for_function(
        "Math.abs(Number(document.getElementById('replay-time').textContent) - 4.0) <= 0.15",
        timeout=10_000,
    )
    page.wait_for_function("document.getElementById('replay-state').textContent === 'paused'")
    page.wait_for_function(f"Number(document.getElementById('tick').textContent) >= {3 * TICK_HZ}")
    page.wait_for_timeout(700)  # the stream's last ticks of the run
    at_4 = tick(page)
    assert 3 * TICK_HZ <= at_4 <= 4 * TICK_HZ + 2, at_4  # live ticks may have been skipped
    page.wait_for_timeout(1000)
    assert tick(page) == at_4  # still paused
    assert page.get_attribute("#map", "data-robots") == "25"
    keep_screenshot(page, "console-replay.png")
    # seek back: the replay restarts from its start and runs to 1.0 s
    seek(page, 1.0)
    page.wait_for_function(
        "Math.abs(Number(document.getElementById('replay-time').textContent) - 1.0) <= 0.15",
        timeout=10_000,
    )
    page.wait_for_function(  # the stream shows the restarted run's ticks up to 1 s
        f"""(() => {{ const t = Number(document.getElementById('tick').textContent);
            return t >= {TICK_HZ // 2} && t <= {TICK_HZ + 2}; }})()""",
        timeout=10_000,
    )
    page.wait_for_function("Number(document.getElementById('map').dataset.robots) === 25")
    page.wait_for_function("document.getElementById('replay-state').textContent === 'paused'")
    # play again (keyboard): the counter moves on
    back = tick(page)
    page.focus("#replay-play")
    page.keyboard.press("Enter")
    page.wait_for_function(
        f"Number(document.getElementById('tick').textContent) > {back + 3}", timeout=10_000
    )
    page.wait_for_function("document.getElementById('replay-state').textContent === 'playing'")
