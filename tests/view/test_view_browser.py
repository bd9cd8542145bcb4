"""The live view in a real browser during an emulated run: headless Debian Chromium driven by
Selenium through Debian's matching chromedriver (no browser download; the two packages are
built together, so the driver protocol always matches the browser).

QUADHIL_UPDATE_SCREENSHOT=1 writes the screenshot to docs/view.png; otherwise it goes to tmp."""

import csv
import json
import math
import os
import shutil
import tempfile
import threading
import time
from pathlib import Path

import pytest

from quadhil.loop import runlog
from quadhil import scenario
from quadhil.loop.live import LiveChannel
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import repo_root
from quadhil.view import start_view

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.support.ui import Select, WebDriverWait  # noqa: E402

pytestmark = pytest.mark.realtime  # paced by the wall clock: runs alone (tests/conftest.py)

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
# Headless and quiet: no GPU (software WebGL, opted in), and nothing that calls the network.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--window-size=1500,1400"]


class StopRun(Exception):
    pass


class LiveRun:
    """An emulated run on a thread with the view attached. LockstepRun has no stop of its own;
    its progress callback (every 125 steps) is the hook the loop calls, so stop() raises there."""

    def __init__(self, elf, log: Path, pace: float, rate_hz: float = 30.0) -> None:
        self.channel = LiveChannel()
        self.channel.meta = {"scenario": "hover", "pace": pace}
        self._stop = threading.Event()
        self.run = LockstepRun(elf, scenario.hover(600.0), log, live=self.channel, pace=pace,
                               progress=self._progress)
        self.view = start_view(self.channel, open_browser=False, rate_hz=rate_hz)
        self.thread = threading.Thread(target=self._main, daemon=True)
        self.thread.start()

    def _progress(self, k: int, n: int) -> None:
        if self._stop.is_set():
            raise StopRun

    def _main(self) -> None:
        try:
            self.run.run()
        except StopRun:
            pass

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(10.0)
        self.view.close()


@pytest.fixture(scope="module")
def browser():
    assert os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER), \
        "needs Debian's browser: apt-get install chromium chromium-driver (scripts/setup.sh)"
    profile = tempfile.mkdtemp(prefix="quadhil-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in FLAGS + [f"--user-data-dir={profile}"]:
        opts.add_argument(flag)
    driver = webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def live(elf, browser, tmp_path_factory):
    """One run at real time, the page open on it; the tests below act on it in order."""
    run = LiveRun(elf, tmp_path_factory.mktemp("view") / "live.csv", pace=1.0)
    browser.get(run.view.url)
    until(browser, "window.__view && window.__view.connected && window.__view.samples > 5", 15)
    yield run
    run.stop()


def js(driver, expr: str):
    return driver.execute_script(f"return {expr};")


def until(driver, expr: str, timeout: float):
    return WebDriverWait(driver, timeout, poll_frequency=0.05).until(
        lambda d: js(d, expr), message=f"page never had {expr}")


def test_page_shows_the_board_and_the_frame_sent(browser, live):
    until(browser, "document.getElementById('armed').textContent === 'armed'", 10)
    assert js(browser, "document.getElementById('tele').innerText").count("hil_frames")
    frame = js(browser, "document.getElementById('frame').innerText")
    assert "pitch" in frame and "–" not in frame
    # The server samples at 30 Hz; averaged over 3 s, so bunched arrivals on a loaded machine
    # do not count as a rate.
    n0, t0 = js(browser, "window.__view.samples"), time.monotonic()
    time.sleep(3.0)
    rate = (js(browser, "window.__view.samples") - n0) / (time.monotonic() - t0)
    assert 20 <= rate <= 40, rate


def test_plate_attitude_follows_a_pitch_step(browser, live):
    rendered = lambda: js(browser, "window.__view.rendered")  # noqa: E731
    assert abs(rendered()["pitch"]) < 2.0
    browser.find_element("id", "step-pitch").click()
    trace, t0 = [], time.monotonic()
    while time.monotonic() - t0 < 3.0:      # the paper's pitch step settles in ~0.5 s
        trace.append(rendered()["pitch"])
        time.sleep(0.05)
    assert max(trace) > 14.0, trace
    assert abs(trace[-1] - 15.0) < 1.0, trace
    # The attribute the page exposes is the 3D object's own attitude, not the sample's.
    shown = float(browser.find_element("id", "scene").get_attribute("data-pitch-deg"))
    assert math.isclose(shown, rendered()["pitch"], abs_tol=0.5)
    # Level in attitude mode (the form's zeros), then hold at the origin so x stays in range.
    Select(browser.find_element("css selector", "#setpoint select[name=mode]")) \
        .select_by_value("attitude")
    pitch = browser.find_element("css selector", "#setpoint input[name=pitch]")
    pitch.clear()
    pitch.send_keys("0")
    browser.find_element("css selector", "#setpoint button[type=submit]").click()
    until(browser, "Math.abs(window.__view.rendered.pitch) < 2", 5)
    browser.find_element("id", "step-hold").click()


def test_record_switch_writes_a_log(browser, live):
    switch = browser.find_element("id", "record")
    switch.click()
    path = Path(until(browser, "window.__view.recording", 5))
    assert browser.find_element("id", "record-path").text == str(path)
    time.sleep(1.0)
    switch.click()
    until(browser, "window.__view.recording === null", 5)
    assert not switch.is_selected()
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == runlog.COLUMNS
    assert len(rows) - 1 >= 100                 # >= 0.8 s at 125 Hz
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["kind"] == "recording" and meta["rows"] == len(rows) - 1


def test_gain_written_from_the_page_is_reported_by_the_board(browser, live):
    until(browser, "document.getElementById('gain-pitch-kp').textContent !== ''", 5)
    kp = float(browser.find_element("id", "gain-pitch-kp").text) + 11.5
    Select(browser.find_element("css selector", "#gain-edit select[name=loop]")) \
        .select_by_value("pitch")
    field = browser.find_element("css selector", "#gain-edit input[name=kp]")
    field.clear()
    field.send_keys(str(kp))
    browser.find_element("css selector", "#gain-edit button[type=submit]").click()
    # The table shows only what the board replies to get_gains, which the page sends after
    # the write is acknowledged.
    until(browser, f"document.getElementById('gain-pitch-kp').textContent === '{kp:g}'", 5)
    assert live.view.state["gains"]["pitch"]["kp"] == pytest.approx(kp)


def test_screenshot(browser, live):
    browser.find_element("id", "step-pitch").click()    # a fresh step in the plots
    time.sleep(2.0)
    target = repo_root() / "docs" / "view.png"
    if os.environ.get("QUADHIL_UPDATE_SCREENSHOT") != "1":
        target = Path(tempfile.gettempdir()) / "quadhil-view.png"
    target.parent.mkdir(parents=True, exist_ok=True)
    assert browser.save_screenshot(str(target))
    print(f"screenshot: {target}")


def test_page_keeps_up_with_a_20x_run(elf, browser, live, tmp_path, record_property):
    """The loop paced at 20x real time (or as fast as this machine goes): the page still gets
    its ~30 samples/s, keeps drawing, and answers a control at once."""
    live.stop()                             # the real-time run must not share the CPU
    run = LiveRun(elf, tmp_path / "fast.csv", pace=20.0)
    try:
        browser.get(run.view.url)
        # the page's rates are counted per second: from its first whole second on
        until(browser, "window.__view.connected && window.__view.samples > 5 && "
                       "window.__view.fps > 0", 15)
        s0, q0, t0 = js(browser, "window.__view.samples"), js(browser, "window.__view.seq"), \
            time.monotonic()
        fps = []
        while time.monotonic() - t0 < 4.0:
            time.sleep(0.5)
            fps.append(js(browser, "window.__view.fps"))
        s1, q1, t1 = js(browser, "window.__view.samples"), js(browser, "window.__view.seq"), \
            time.monotonic()
        n = js(browser, "window.__view.replies.length")
        browser.find_element("id", "arm").click()       # armed already: a no-op round trip
        c0 = time.monotonic()
        until(browser, f"window.__view.replies.length > {n}", 5)
        figures = {"samples_per_s": round((s1 - s0) / (t1 - t0), 1),
                   "realtime_factor": round((q1 - q0) * run.run.dt / (t1 - t0), 1),
                   "draw_fps_min": min(fps), "draw_fps_mean": round(sum(fps) / len(fps), 1),
                   "command_round_trip_s": round(time.monotonic() - c0, 3)}
    finally:
        run.stop()
    print("20x run:", figures)
    for k, v in figures.items():
        record_property(k, v)
    assert 24 <= figures["samples_per_s"] <= 36
    assert figures["realtime_factor"] > 3
    assert figures["draw_fps_min"] >= 10
    assert figures["command_round_trip_s"] < 1.0
