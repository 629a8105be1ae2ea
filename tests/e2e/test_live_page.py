"""The operator's console in a real headless browser (Debian's Chromium driven by Playwright),
over a live service fed by the emulator: the vehicle table, selection on the map and back,
a silent vehicle going down, control with and without the token, recording, the charts.

The service has a second, small emulated group (ids 101-104) that a test silences."""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import matplotlib.image  # here, not in a test: its import holds the GIL for a second
import numpy as np
import pytest

from bridges.emulator import EmulatorConfig, run_emulator
from bridges.mavlink import packer
from tests.e2e.browser import (
    DESKTOP,
    LAPTOP,
    chromium,
    keep_screenshot,
    painted_pixels,
    row,
)
from tests.e2e.conftest import TOKEN, LiveService, live_config

pytestmark = [pytest.mark.browser, pytest.mark.slow]

DOWN_AFTER_S = 2.0  # short, with room for a loaded machine (the emulator shares the GIL)
MAIN = 25
EXTRA = tuple(range(101, 105))
HIGHLIGHT = (0x1C, 0x7E, 0xD6)  # the selection ring's colour


class Group:
    """An emulator on its own loop in a thread, that a test can silence."""

    def __init__(self, cfg: EmulatorConfig, link: str) -> None:
        self.cfg, self.link = cfg, link
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self._thread.start()
        self._ready.wait(10)

    async def _run(self) -> None:
        self._loop, self._stop = asyncio.get_running_loop(), asyncio.Event()
        self._ready.set()
        await run_emulator(self.cfg, self.link, self._stop)

    def silence(self) -> None:
        if self._thread.is_alive() and self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)


@pytest.fixture(scope="module")
def console(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LiveService, Group]]:
    cfg = live_config(tmp_path_factory.mktemp("rec"), down_after_s=DOWN_AFTER_S)
    svc = LiveService(cfg, EmulatorConfig(robots=MAIN, radius_m=0.4, noise_std_m=0.01)).start()
    extra = EmulatorConfig(
        robots=len(EXTRA), radius_m=1.5, uavs=0, first_system_id=EXTRA[0], seed=3, truth=False
    )
    group = Group(extra, cfg.links[0].replace("udpin:", "udpout:"))
    yield svc, group
    group.silence()
    svc.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with chromium() as b:
        yield b


@pytest.fixture
def page(browser: Any, console: tuple[LiveService, Group]) -> Iterator[Any]:
    """A fresh tab (its own sessionStorage) on the console, once it streams."""
    ctx = browser.new_context(viewport=LAPTOP)
    p = ctx.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda e: errors.append(str(e)))
    p.goto(console[0].url + "/")
    p.wait_for_function("document.getElementById('conn').textContent === 'live'", timeout=10_000)
    yield p
    ctx.close()
    assert errors == [], errors


def api_get(svc: LiveService, path: str) -> Any:
    with urllib.request.urlopen(svc.url + path, timeout=5) as r:
        return json.loads(r.read())


def rows_shown(page: Any) -> int:
    return int(page.evaluate("document.querySelectorAll('#vehicles tbody tr').length"))


def test_table_lists_every_robot_with_its_link_figures(
    page: Any, console: tuple[LiveService, Group]
) -> None:
    svc = console[0]
    want = MAIN + len(EXTRA)
    page.wait_for_function(
        f"document.querySelectorAll('#vehicles tbody tr').length >= {want}", timeout=15_000
    )
    page.wait_for_function(  # the link figures arrive with the next poll
        "[...document.querySelectorAll('#vehicles tbody tr')].every((tr) => tr.cells[7].textContent !== '–')",
        timeout=10_000,
    )
    page.wait_for_function(  # and the degrees with a tick's edges
        """document.querySelector('#vehicles tbody tr[data-id="1"]').cells[6].textContent !== '0'"""
    )
    api = {r["id"]: r for r in api_get(svc, "/api/v1/robots")}
    assert rows_shown(page) == len(api) == want
    for rid, r in api.items():
        shown = row(page, rid)
        assert shown["id"] == str(rid)
        assert shown["type"] == r["kind"]
        assert 0 < int(shown["packets"]) <= r["link"]["packets"], (rid, shown)
        assert float(shown["rate"]) > 0 and float(shown["loss"]) >= 0
        assert shown["signed"] == "no"
    assert row(page, 1)["type"] == "UAV"
    assert int(row(page, 1)["deg"]) >= MAIN - 1  # the UAV ranges to every robot
    statuses = {row(page, rid)["status"] for rid in range(1, MAIN + 1)}
    assert statuses <= {"localized", "ambiguous", "unlocalizable", "split", "uncertain"}
    # the link panel: one row for the one link, with the vehicles heard on it; a frame with
    # a broken CRC, sent to that link, shows in its CRC column with the next poll
    links = page.evaluate(
        "[...document.querySelectorAll('#links tbody tr')].map((tr) => tr.cells[0].textContent)"
    )
    assert links == [svc.config.links[0]]
    mav = packer(77, 1, None, 0, 1000)
    frame = bytearray(mav.dcl_range_encode(0, 1.0, 0.01, 3, 1).pack(mav))
    frame[-1] ^= 0xFF
    host, port = svc.config.links[0].split(":")[1:]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.sendto(bytes(frame), (host, int(port)))
    page.wait_for_function(
        "Number(document.querySelector('#links tbody tr td.crc').textContent) >= 1",
        timeout=10_000,
    )
    (link,) = api_get(svc, "/api/v1/links")
    assert link["crc_errors"] >= 1 and link["vehicles"] == want
    assert int(page.text_content("#links tbody tr td:nth-child(4)")) <= link["reads"]
    # sortable: packets descending puts the UAV (it ranges to all) first
    page.click("#vehicles th[data-key=packets] button")
    page.click("#vehicles th[data-key=packets] button")
    first = page.evaluate("document.querySelector('#vehicles tbody tr').dataset.id")
    assert first == "1"
    assert page.get_attribute("#vehicles th[data-key=packets]", "aria-sort") == "descending"


def test_clicking_a_row_highlights_the_robot_on_the_map_and_back(page: Any) -> None:
    page.wait_for_selector('#vehicles tbody tr[data-id="7"]', timeout=10_000)
    assert painted_pixels(page, "map", HIGHLIGHT) < 20
    page.click('#vehicles tbody tr[data-id="7"]')
    page.wait_for_function("document.getElementById('map').dataset.selected === '7'")
    assert page.get_attribute('#vehicles tbody tr[data-id="7"]', "class") == "selected"
    # the frame that set data-selected drew the ring
    assert painted_pixels(page, "map", HIGHLIGHT) > 100
    # the ring is drawn where robot 7 is
    x, y = page.evaluate("window.dclConsole.screenOf(7)")
    near = page.evaluate(
        """([x, y]) => { const c = document.getElementById('map'), k = devicePixelRatio;
            const d = c.getContext('2d').getImageData((x - 16) * k, (y - 16) * k, 32 * k, 32 * k).data;
            let n = 0; for (let i = 0; i < d.length; i += 4)
              if (Math.abs(d[i] - 0x1c) < 24 && Math.abs(d[i+1] - 0x7e) < 24 && Math.abs(d[i+2] - 0xd6) < 24) n++;
            return n; }""",
        [x, y],
    )
    assert near > 50
    # and back: click robot 12 on the map, its row is selected
    x, y = page.evaluate("window.dclConsole.screenOf(12)")
    page.mouse.click(
        page.locator("#map").bounding_box()["x"] + x, page.locator("#map").bounding_box()["y"] + y
    )
    page.wait_for_function("document.getElementById('map').dataset.selected === '12'")
    assert page.get_attribute('#vehicles tbody tr[data-id="12"]', "class") == "selected"
    assert page.get_attribute('#vehicles tbody tr[data-id="7"]', "class") in (None, "")
    # keyboard: a focused row selects with Enter
    page.focus('#vehicles tbody tr[data-id="3"]')
    page.keyboard.press("Enter")
    page.wait_for_function("document.getElementById('map').dataset.selected === '3'")


def test_map_pans_zooms_and_keeps_a_scale_bar(page: Any) -> None:
    page.wait_for_function("Number(document.getElementById('map').dataset.robots) >= 25")
    bar_1 = float(page.get_attribute("#map", "data-scale-bar-m"))
    page.focus("#map")
    page.keyboard.press("+")
    scale_1 = page.evaluate("window.dclConsole.view.scale")
    for _ in range(3):  # pressed faster than frames are drawn: none of them is lost
        page.keyboard.press("+")
    assert page.evaluate("window.dclConsole.view.scale") == pytest.approx(scale_1 * 1.25**3)
    # zoomed in 2.4x: the view is the user's, and once drawn the bar is shorter (the page
    # draws on the next animation frame: wait for it, a loaded CI machine may be slow)
    assert page.evaluate("window.dclConsole.view !== null")
    page.wait_for_function(
        f"Number(document.getElementById('map').dataset.scaleBarM) < {bar_1}", timeout=10_000
    )
    page.keyboard.press("0")  # fit again: back to the fitted view and its bar
    assert page.evaluate("window.dclConsole.view === null")
    page.wait_for_function(
        f"Number(document.getElementById('map').dataset.scaleBarM) === {bar_1}", timeout=10_000
    )


def test_a_silent_robot_turns_down(page: Any, console: tuple[LiveService, Group]) -> None:
    rid = EXTRA[0]
    page.wait_for_selector(f'#vehicles tbody tr[data-id="{rid}"]', timeout=10_000)
    page.wait_for_function(
        f"""(() => {{ const tr = document.querySelector('#vehicles tbody tr[data-id="{rid}"]');
            return tr && tr.cells[2].textContent !== 'down'; }})()""",
        timeout=10_000,
    )
    console[1].silence()
    # down after DOWN_AFTER_S of silence; the page polls every second: a generous bound
    page.wait_for_function(
        f"""(() => {{ const tr = document.querySelector('#vehicles tbody tr[data-id="{rid}"]');
            return tr && tr.cells[2].textContent === 'down'; }})()""",
        timeout=(DOWN_AFTER_S + 8) * 1000,
    )
    shown = row(page, rid)
    assert float(shown["seen"]) >= DOWN_AFTER_S  # down because silent that long
    # and its age keeps counting in the row, between the polls too (the same row, updated)
    page.evaluate(
        f"""document.querySelector('#vehicles tbody tr[data-id="{rid}"]').dataset.mark = '1'"""
    )
    page.wait_for_function(
        f"""(() => {{ const tr = document.querySelector('#vehicles tbody tr[data-id="{rid}"]');
            return tr.dataset.mark === '1' && Number(tr.cells[10].textContent) >= {float(shown["seen"]) + 1}; }})()""",
        timeout=10_000,
    )
    page.wait_for_function(
        f"document.getElementById('events').textContent.includes('vehicle {rid} down')"
    )
    for other in EXTRA:
        page.wait_for_function(
            f"""document.querySelector('#vehicles tbody tr[data-id="{other}"]').cells[2].textContent === 'down'""",
            timeout=(DOWN_AFTER_S + 8) * 1000,
        )
    assert api_get(console[0], f"/api/v1/robots/{rid}")["up"] is False


HIDE = """() => { Object.defineProperty(document, "visibilityState", { configurable: true, get: () => "hidden" });
    document.dispatchEvent(new Event("visibilitychange")); }"""
SHOW = """() => { delete document.visibilityState; document.dispatchEvent(new Event("visibilitychange")); }"""
TICKS = "window.dclConsole.perf.tickMs.length"
FRAMES = "window.dclConsole.perf.renderMs.length"


def test_a_hidden_tab_draws_nothing_until_shown(page: Any) -> None:
    """A tab in the background keeps its stream (ticks arrive) but draws no frame; shown
    again, it draws the newest tick at once."""
    page.wait_for_function(f"{FRAMES} > 0 && document.getElementById('map').dataset.tick")
    page.evaluate(HIDE)
    ticks = page.evaluate(TICKS)  # a frame asked before it was hidden may still come
    page.wait_for_function(f"{TICKS} >= {ticks + 2}", timeout=10_000)
    page.evaluate("() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
    frames, ticks = page.evaluate(FRAMES), page.evaluate(TICKS)
    drawn = page.get_attribute("#map", "data-tick")
    page.wait_for_function(f"{TICKS} >= {ticks + 5}", timeout=10_000)
    assert page.evaluate(FRAMES) == frames
    newest = page.evaluate("window.dclConsole.tick.tick")
    assert int(drawn) < newest  # ticks came on
    assert page.get_attribute("#map", "data-tick") == drawn  # the map still shows an old tick
    page.evaluate(SHOW)
    page.wait_for_function(
        "document.getElementById('map').dataset.tick === String(window.dclConsole.tick.tick)"
        f" && {FRAMES} > {frames}",
        timeout=10_000,
    )
    assert int(page.get_attribute("#map", "data-tick")) > int(drawn)


def test_method_change_needs_the_token(page: Any) -> None:
    assert page.is_disabled("#config-form button[type=submit]")
    assert "token" in page.text_content("#control-reason")
    # the controls are disabled; a write sent without the token is refused
    status = page.evaluate(
        """fetch('/api/v1/engine/config', {method: 'PUT', headers: {'Content-Type': 'application/json'},
            body: JSON.stringify({method: 'dcl-mds'})}).then((r) => r.status)"""
    )
    assert status == 401
    # a wrong token: refused, said on the page, method unchanged
    page.fill("#token", "not-the-token")
    page.click("#token-form button[type=submit]")
    assert not page.is_disabled("#config-form button[type=submit]")
    page.wait_for_function("document.getElementById('cfg-method').options.length > 1")
    page.select_option("#cfg-method", "dcl-mds")
    page.click("#config-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('control-result').textContent.includes('refused')"
    )
    page.wait_for_timeout(500)
    assert page.text_content("#method") == "dcl-sparse"
    # the right token: the method shown (from the stream) changes
    page.click("#token-forget")
    assert page.is_disabled("#config-form button[type=submit]")
    page.fill("#token", TOKEN)
    page.click("#token-form button[type=submit]")
    page.select_option("#cfg-method", "dcl-mds")
    page.click("#config-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('method').textContent === 'dcl-mds'", timeout=10_000
    )
    page.wait_for_function(
        "document.getElementById('events').textContent.includes('method changed')"
    )
    assert page.evaluate("sessionStorage.getItem('dcl-gcs-token')") == TOKEN
    assert page.evaluate("localStorage.length") == 0  # for this tab's session only
    # back to the paper's method for the other tests
    page.select_option("#cfg-method", "dcl-sparse")
    page.click("#config-form button[type=submit]")
    page.wait_for_function(
        "document.getElementById('method').textContent === 'dcl-sparse'", timeout=10_000
    )


def test_start_and_stop_recording_shows_the_file(page: Any) -> None:
    page.fill("#token", TOKEN)
    page.click("#token-form button[type=submit]")
    page.click("#rec-start")
    page.wait_for_function("document.getElementById('rec-file').dataset.active === 'true'")
    path = page.text_content("#rec-file")
    assert path.endswith(".mcap"), path
    assert "recording" in page.text_content("#rec-badge")
    page.wait_for_function("document.getElementById('rec-size').textContent.includes('MB')")
    page.wait_for_timeout(1200)
    page.click("#rec-stop")
    page.wait_for_function("document.getElementById('rec-file').dataset.active === 'false'")
    assert page.text_content("#rec-file") == f"{path} (stopped)"
    assert Path(path).stat().st_size > 0
    page.wait_for_function(
        "document.getElementById('events').textContent.includes('recording stopped')"
    )


def test_charts_have_time_axes_and_move(page: Any) -> None:
    page.wait_for_function(
        "Number(document.getElementById('chart-residual').dataset.points) >= 5", timeout=10_000
    )
    page.wait_for_function("Number(document.getElementById('chart-ale').dataset.points) >= 5")
    page.wait_for_function("Number(document.getElementById('chart-tick').dataset.points) >= 2")
    before = page.evaluate("document.getElementById('chart-residual').toDataURL()")
    page.wait_for_function(  # the charts move with the stream
        "(before) => document.getElementById('chart-residual').toDataURL() !== before",
        arg=before,
        timeout=10_000,
    )
    for cid in ("chart-ale", "chart-rmse", "chart-residual", "chart-tick"):
        assert painted_pixels(page, cid) > 500, cid
    assert "m" in page.text_content(".charts figcaption")


@pytest.mark.parametrize("viewport", [LAPTOP, DESKTOP], ids=["1280x800", "1920x1080"])
def test_console_fits_the_screen(
    browser: Any, console: tuple[LiveService, Group], viewport: dict[str, int], tmp_path: Path
) -> None:
    ctx = browser.new_context(viewport=viewport)
    page = ctx.new_page()
    page.goto(console[0].url + "/")
    page.wait_for_function(
        "Number(document.getElementById('map').dataset.robots) >= 25", timeout=10_000
    )
    page.wait_for_function(
        "Number(document.getElementById('chart-ale').dataset.points) >= 10", timeout=10_000
    )
    page.click('#vehicles tbody tr[data-id="9"]')
    page.wait_for_timeout(1500)
    # nothing wider than the screen: no horizontal scrolling of the page
    assert page.evaluate("document.documentElement.scrollWidth") <= viewport["width"]
    # the map and the table share the first screen
    for sel in ("#map", "#vehicles"):
        box = page.locator(sel).bounding_box()
        assert box["y"] < viewport["height"] and box["width"] > 300, (sel, box)
    shot = tmp_path / "console.png"
    page.screenshot(path=str(shot))
    img = matplotlib.image.imread(shot)[..., :3]
    colours = np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    assert img.std() > 0.05 and len(colours) > 50, "the screenshot is blank"
    keep_screenshot(page, f"console-{viewport['width']}x{viewport['height']}.png")
    ctx.close()
