"""The therapist's view in a real browser: headless Chromium (Debian's chromium and
chromium-driver, driven through WebDriver by selenium) opens the live page of a
real-time run of the rig system against the RehaStim 2 emulator; the points arrive and
are drawn (the page's own data and the pixels of a screenshot), the RMSE bars appear at
the trials' ends and equal trials.json, a click on stop ends the run with the
emulator's Stop within one communication step + 20 ms, and requests without the token
are refused. The stop key in a terminal (a pseudo-terminal here), the server under
random bytes and half-open connections during a run, and the session's report opened
and printed to PDF in Chromium.

The screenshots and the PDF are kept in target/test-artifacts/monitor/."""

import io
import json
import os
import pathlib
import pty
import random
import re
import select
import shutil
import socket
import subprocess
import termios
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from PIL import Image

from rehastim2_emulator import Emulator
from test_rig import FACTOR, H, ROOT, STEPS_PER_TRIAL, read_signals, rig_system

FES_ILC = ROOT / "target" / "release" / "fes-ilc"
ARTIFACTS = ROOT / "target" / "test-artifacts" / "monitor"
CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
needs_chromium = pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                                    reason="Chromium and its driver (scripts/install-system-deps --test)")


@pytest.fixture
def emulator():
    e = Emulator()
    yield e
    e.close()


@pytest.fixture
def browser(tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'chromium'}", "--window-size=1280,1000"]:
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def start_run(system, out, *extra):
    """fes-ilc run SYSTEM --real-time --monitor 127.0.0.1:0, and the page's address."""
    process = subprocess.Popen([str(FES_ILC), "run", str(system), "--real-time", "--real-time-factor", str(FACTOR),
                                "--monitor", "127.0.0.1:0", "--out", str(out), *extra],
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if not line:
            break
        lines.append(line)
        found = re.search(r"(http://127\.0\.0\.1:\d+/)\?token=([0-9a-f]{32})", line)
        if found:
            rest = []
            threading.Thread(target=lambda: rest.extend(process.stderr), daemon=True).start()
            return process, found.group(1), found.group(2), lines, rest
    process.kill()
    raise AssertionError("no page address printed: " + "".join(lines))


def status_of(url, method="GET", headers=None):
    request = urllib.request.Request(url, method=method, headers=headers or {})
    try:
        with urllib.request.urlopen(request, timeout=5) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def wait_for(driver, script, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = driver.execute_script(script)
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"not within {timeout} s: {script}")


def colour_pixels(png, rgb, tolerance=40):
    """Pixels of a screenshot within `tolerance` of a colour."""
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return int((np.abs(image - np.array(rgb)).sum(axis=2) < tolerance).sum())


@needs_chromium
def test_the_page_draws_the_run_shows_each_trial_and_its_stop_button_stops_the_rig(emulator, browser, tmp_path):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    system = rig_system(tmp_path, emulator.path, trials=4)
    out = tmp_path / "rig"
    process, base, token, said, rest = start_run(system, out)
    try:
        # without the token, or with a wrong one: refused (the page, the stream, the stop)
        wrong = "0" * 32
        for path, method in [("", "GET"), ("events", "GET"), ("stop", "POST"), (f"?token={wrong}", "GET"),
                             (f"stop?token={wrong}", "POST")]:
            assert status_of(base + path, method) == 403, path
        browser.get(f"{base}?token={token}")
        # points arrive and are drawn
        wait_for(browser, "return window.monitor.received > 60 && window.monitor.draws > 3")
        layout = browser.execute_script("return window.monitor.layout")
        assert layout["position"] == "plant.position"
        assert layout["pulseWidth"] == "stimulator.pulseWidth"
        assert [1, "stimulating"] in layout["deviceStates"], layout["deviceStates"]
        # the RMSE bars appear at the trials' ends
        wait_for(browser, "return window.monitor.bars.length >= 2", timeout=30)
        # the page's text: the trial, the time left, the device's state in words, the timing
        trial_text = browser.find_element("id", "trial").text
        assert re.match(r"trial [34] of 4", trial_text), trial_text
        assert "left" in browser.find_element("id", "left").text
        assert "stimulator:" in browser.find_element("id", "device").text
        assert "lateness p99" in browser.find_element("id", "timing").text
        png = browser.get_screenshot_as_png()
        (ARTIFACTS / "page-during-a-run.png").write_bytes(png)
        # the measured position's line (#1565c0) and the stimulation's (#c62828) are drawn
        assert colour_pixels(png, (0x15, 0x65, 0xc0)) > 500, "the position is drawn"
        assert colour_pixels(png, (0xc6, 0x28, 0x28)) > 300, "the stimulation is drawn"
        # a tablet held upright beside the rig: the charts in one column, the stop button
        # still in view
        browser.set_window_size(820, 1180)
        time.sleep(0.5)
        tablet = browser.get_screenshot_as_png()
        (ARTIFACTS / "page-on-a-tablet.png").write_bytes(tablet)
        stop_box = browser.execute_script("const r = document.getElementById('stop').getBoundingClientRect(); return [r.left, r.right, r.top, r.bottom, window.innerWidth]")
        assert stop_box[1] <= stop_box[4] and stop_box[3] - stop_box[2] >= 60, stop_box
        assert colour_pixels(tablet, (0x15, 0x65, 0xc0)) > 300, "the position is drawn on the tablet too"
        browser.set_window_size(1280, 1000)
        # the page's points are the run's: the reference of the current trial as recorded
        page_points = browser.execute_script("return window.monitor.current.points.length")
        assert page_points > 0
        # the click: a real click event; its time on the page's clock, against the
        # emulator's recorded Stop on this process's monotonic clock
        before_epoch, before_monotonic = time.time(), time.monotonic()
        browser.find_element("id", "stop").click()
        clicked_epoch = wait_for(browser, "return window.monitor.stopRequested") / 1000.0
        clicked = before_monotonic + (clicked_epoch - before_epoch)
        code = process.wait(timeout=30)
        wait_for(browser, "return window.monitor.end !== null", timeout=5)
        ended_text = browser.find_element("id", "state").text
        png = browser.get_screenshot_as_png()
        (ARTIFACTS / "page-after-the-stop.png").write_bytes(png)
    finally:
        if process.poll() is None:
            process.kill()
    stderr = "".join(said + rest)
    assert code == 1, stderr
    assert re.search(r"stopped by the operator \(page\) at point \d+", stderr), stderr
    assert "stopped by the operator (page)" in ended_text, ended_text
    stops = [e for e in emulator.events("stop") if e["t"] >= clicked - 0.002]
    assert stops, emulator.log[-5:]
    took = stops[0]["t"] - clicked
    starts_after = [e for e in emulator.events("start") if e["t"] > stops[0]["t"]]
    step = H / FACTOR
    print(f"click to the emulator's Stop: {took * 1e3:.1f} ms (a step is {step * 1e3:.0f} ms)")
    (ARTIFACTS / "click-to-stop.json").write_text(json.dumps({"click_to_stop_s": took, "step_s": step}))
    assert took <= step + 0.020, took
    assert not starts_after, "no Start after the Stop"
    # the record kept, with its report; the bars equal trials.json's RMSE
    failed = out.with_name(out.name + ".failed")
    assert (failed / "report.html").is_file()
    trials = json.loads((failed / "trials.json").read_text())
    bars = browser.execute_script("return window.monitor.bars")
    by_trial = {t["trial"]: t["rmse"] for t in trials}
    assert len(bars) >= 2
    for bar in bars:
        assert abs(bar["rmse"] - by_trial[bar["trial"]]) <= 1e-12, (bar, by_trial)


@needs_chromium
def test_the_report_opens_and_prints_a_page_a_section_with_nothing_cut_off(emulator, browser, tmp_path):
    import base64
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    system = rig_system(tmp_path, emulator.path, trials=2)
    out = tmp_path / "rig"
    done = subprocess.run([str(FES_ILC), "run", str(system), "--real-time", "--real-time-factor", str(FACTOR),
                           "--out", str(out)], capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stderr
    report = out / "report.html"
    text = report.read_text()
    assert "<script" not in text, "no script in the report"
    assert "FesStimulator" in text and "GUID" in text
    browser.set_window_size(794, 1123)  # A4 at 96 dpi
    browser.get(report.as_uri())
    sections = browser.execute_script("return Array.from(document.querySelectorAll('section')).map(s => s.id)")
    assert sections[:3] == ["run", "trials", "movement"], sections
    assert {"events", "identified", "timing", "parameters"} <= set(sections), sections
    # the trials' table: its RMSE as trials.json has it, to the shown digits
    trials = json.loads((out / "trials.json").read_text())
    cells = browser.execute_script(
        "return Array.from(document.querySelectorAll('#trials tr')).slice(1).map(r => r.cells[1].textContent)")
    assert [float(c) for c in cells] == [round(t["rmse"] * 1e3, 3) for t in trials], (cells, trials)
    # nothing wider than the page
    overflow = browser.execute_script(
        "return Array.from(document.querySelectorAll('body *')).filter(e => e.getBoundingClientRect().right > document.documentElement.clientWidth + 1).map(e => e.tagName + '#' + (e.closest('section') || {}).id + ': ' + e.textContent.slice(0, 40)).slice(0, 5)")
    assert not overflow, overflow
    (ARTIFACTS / "report.png").write_bytes(browser.get_screenshot_as_png())
    from selenium.webdriver.common.print_page_options import PrintOptions
    options = PrintOptions()
    options.page_width, options.page_height = 21.0, 29.7
    pdf = base64.b64decode(browser.print_page(options))
    (ARTIFACTS / "report.pdf").write_bytes(pdf)
    pages = len(re.findall(rb"/Type\s*/Page[^s]", pdf))
    # a page a section (one may take two)
    assert len(sections) <= pages <= 2 * len(sections), (pages, sections)


@needs_chromium
def test_the_stop_key_in_a_terminal_stops_the_run_and_gives_the_terminal_back(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path, trials=3)
    out = tmp_path / "rig"
    master, slave = pty.openpty()
    before = termios.tcgetattr(slave)
    process = subprocess.Popen([str(FES_ILC), "run", str(system), "--real-time", "--real-time-factor", str(FACTOR),
                                "--out", str(out)], stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:
        # the run says its key, then runs a second
        deadline = time.monotonic() + 15
        during = None
        while time.monotonic() < deadline:
            if len(emulator.events("start")) > 100:
                during = termios.tcgetattr(slave)
                break
            time.sleep(0.01)
        assert during is not None, "the run began"
        # (no echo, no line buffering while it runs)
        assert not during[3] & (termios.ICANON | termios.ECHO)
        os.write(master, b"s")
        pressed = time.monotonic()
        _, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, stderr
    assert "press s or the space bar to stop the run" in stderr
    assert re.search(r"stopped by the operator \(key\) at point \d+", stderr), stderr
    stop = [e for e in emulator.events("stop") if e["t"] >= pressed][0]
    print(f"key to the emulator's Stop: {(stop['t'] - pressed) * 1e3:.1f} ms")
    assert stop["t"] - pressed <= H / FACTOR + 0.020 + 0.100, "(the key thread polls every 100 ms at most)"
    after = termios.tcgetattr(slave)
    assert after[3] == before[3], "the terminal's local modes are given back"
    os.close(master)
    os.close(slave)


@needs_chromium
def test_random_bytes_and_half_open_connections_never_touch_the_run_or_its_record(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path, trials=2)
    out = tmp_path / "rig"
    process, base, token, said, rest = start_run(system, out)
    port = int(base.rsplit(":", 1)[1].strip("/"))
    sent = {"connections": 0, "half_open": 0}
    stop = threading.Event()
    rng = random.Random(7)
    held = []

    def hammer():
        while not stop.is_set():
            try:
                s = socket.create_connection(("127.0.0.1", port), timeout=1)
                choice = rng.random()
                if choice < 0.3:
                    held.append(s)  # half-open: connected, nothing sent
                    sent["half_open"] += 1
                    if len(held) > 60:
                        held.pop(0).close()
                    continue
                if choice < 0.6:
                    s.sendall(bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 20000))))
                elif choice < 0.8:
                    s.sendall(b"GET /events?token=" + token.encode() + b" HTTP/1.1\r\n" + b"X: " * rng.randint(1, 5000))
                else:
                    # a valid stream, read a little, then vanished
                    s.sendall(f"GET /events?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
                    s.recv(100)
                sent["connections"] += 1
                s.close()
            except OSError:
                pass

    threads = [threading.Thread(target=hammer, daemon=True) for _ in range(3)]
    for t in threads:
        t.start()
    try:
        code = process.wait(timeout=60)
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=5)
        for s in held:
            s.close()
        if process.poll() is None:
            process.kill()
    stderr = "".join(said + rest)
    print(f"{sent['connections']} connections with random or oversized bytes, {sent['half_open']} half-open")
    assert sent["connections"] > 50 and sent["half_open"] > 10, sent
    assert code == 0, stderr
    header, rows = read_signals(out / "signals.csv")
    # two trials (their samples, reset steps and rests) and the point that opens a third:
    # every point recorded
    assert len(rows) == 2 * STEPS_PER_TRIAL + 1, len(rows)
    # (the hammering threads take both cores: the loop may overrun, which is counted
    # and went on, as --on-overrun continue says; the record is whole all the same)
    timing = json.loads((out / "timing.json").read_text())
    print(f"under the hammering: {timing['overruns']} overruns, lateness p99 {timing['lateness']['p99'] * 1e6:.0f} us")
    assert timing["points"] == len(rows), timing


def test_a_killed_rigs_record_gets_its_report_from_what_reached_the_disk(emulator, tmp_path):
    import signal
    system = rig_system(tmp_path, emulator.path, trials=3)
    out = tmp_path / "rig"
    process = subprocess.Popen([str(FES_ILC), "run", str(system), "--real-time", "--real-time-factor", str(FACTOR),
                                "--out", str(out)], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    # killed in its second trial (STEPS_PER_TRIAL points a trial, a point every 10 ms)
    deadline = time.monotonic() + 20
    while len(emulator.events("start")) < STEPS_PER_TRIAL + 100 and time.monotonic() < deadline:
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=10)
    unfinished = out.with_name(out.name + ".unfinished")
    assert (unfinished / "run.json").is_file() and not (unfinished / "end.json").exists()
    done = subprocess.run([str(FES_ILC), "report", str(unfinished)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    html = (unfinished / "report.html").read_text()
    points = len((unfinished / "signals.csv").read_text().splitlines()) - 1
    assert "the run's end was not recorded" in html
    found = re.search(r"made of the (\d+) points that reached the disk", html)
    # a last line cut short by the kill is left out, no more
    assert found and points - 1 <= int(found.group(1)) <= points, (found, points)
    # trial 1 was whole: its row is there, trial 2's is not
    rows = re.findall(r"<tr><td>(\d+)</td><td>([0-9.]+)</td>", html.split('id="trials"')[1].split("</table>")[0])
    assert [r[0] for r in rows] == ["1"], rows


def test_a_sessions_page_serves_its_run_and_stops_it(tmp_path):
    out = tmp_path / "session"
    process = subprocess.Popen([str(FES_ILC), "session", "--real-time", "--real-time-factor", "20",
                                "--monitor", "127.0.0.1:0", "--out", str(out)],
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stderr.readline()
        found = re.search(r"(http://127\.0\.0\.1:\d+/)\?token=([0-9a-f]{32})", line)
        assert found, line
        base, token = found.groups()
        time.sleep(2.5)
        with urllib.request.urlopen(f"{base}events?token={token}", timeout=5) as stream:
            data = b""
            # ("retry: 1000" may come alone, then the snapshot's data line)
            while b"data: " not in data or b"\n\n" not in data.split(b"data: ", 1)[1]:
                data += stream.read1(65536)
        snapshot = json.loads(data.split(b"data: ", 1)[1].split(b"\n\n", 1)[0])
        assert snapshot["type"] == "snapshot"
        assert snapshot["layout"]["system"].endswith("(session: pd)"), snapshot["layout"]["system"]
        assert snapshot["bars"], "the first trials' bars"
        assert status_of(f"{base}stop?token={token}", "POST") == 200
        _, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, stderr
    assert "(pd): the run was stopped" in stderr and "stopped by the operator (page)" in stderr, stderr
