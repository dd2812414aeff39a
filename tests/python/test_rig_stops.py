"""Every way out stops the stimulator (issue 29's safety findings), against the RehaStim 2
emulator: signals to fes-ilc during a rig run, a master faster than the wall clock, a
master that hangs between steps, a point that begins too late under --on-overrun stop,
an answer that matches no command, a second session on a device that is still on, and
deviceState after a restored FMU state.

Times are time.monotonic() (the clock this process, fes-ilc and the emulator's thread
share); the emulator records a packet within RECORDING_LATENCY of its arrival."""

import os
import signal
import subprocess
import time

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from rehastim2_emulator import Emulator
# the emulator fixture and the recording latency are test_rig's
from test_rig import (FACTOR, H, RECORDING_LATENCY, ROOT, STEPS_PER_TRIAL, STIMULATOR, emulator, fes_ilc,  # noqa: F401
                      instantiate, read_signals, rig_system)

FES_ILC = str(ROOT / "target" / "release" / "fes-ilc")


def start_rig(system, out, *extra):
    return subprocess.Popen([FES_ILC, "run", str(system), "--real-time", "--real-time-factor", str(FACTOR),
                             "--out", str(out), *extra], stderr=subprocess.PIPE, text=True)


def wait_for_starts(emulator, count, timeout=10.0):
    deadline = time.monotonic() + timeout
    while len(emulator.events("start")) < count:
        assert time.monotonic() < deadline, f"the rig did not start: {emulator.log[-5:]}"
        time.sleep(0.005)


@pytest.mark.parametrize("name,status", [("SIGINT", 130), ("SIGTERM", 143), ("SIGHUP", 129)])
def test_a_signal_stops_the_rig_as_a_fault_does(emulator, tmp_path, name, status):
    system = rig_system(tmp_path, emulator.path, trials=2)
    out = tmp_path / "rig"
    process = start_rig(system, out)
    wait_for_starts(emulator, 60)
    signalled = time.monotonic()
    process.send_signal(getattr(signal, name))
    _, stderr = process.communicate(timeout=15)
    assert process.returncode == status, stderr
    assert f"stopped by {name} at point" in stderr, stderr
    # the safe inputs set and read back, every FMU terminated
    assert ("set plant.stimulation = 0 (read back 0), stimulator.enable = false (read back false), "
            "stimulator.stimulation = 0 (read back 0)") in stderr, stderr
    stops = [e for e in emulator.log if e["event"] == "stop" and e["t"] >= signalled]
    assert stops, emulator.log[-5:]
    took = stops[0]["t"] - signalled
    late_starts = [e for e in emulator.events("start") if e["t"] > signalled + RECORDING_LATENCY]
    print(f"{name}: Stop {took * 1e3:.1f} ms after the signal; {len(late_starts)} Starts after it")
    assert took <= 0.1, took
    assert not late_starts, late_starts
    assert not emulator.stimulating
    # the record is kept whole beside OUT, up to the point the signal stopped
    failed = out.parent / "rig.failed"
    header, rows = read_signals(failed / "signals.csv")
    point = int(stderr.split(f"stopped by {name} at point ")[1].split()[0])
    assert len(rows) == point + 1, (len(rows), point)
    assert np.allclose(rows[:, 0], np.arange(len(rows)) * H), "every point, none lost"
    assert not out.exists()


def test_a_second_signal_while_stopping_does_not_skip_the_stop(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path, trials=2)
    process = start_rig(system, tmp_path / "rig")
    wait_for_starts(emulator, 40)
    signalled = time.monotonic()
    process.send_signal(signal.SIGINT)
    time.sleep(0.001)
    process.send_signal(signal.SIGINT)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=15)
    assert process.returncode == 130, stderr
    assert "already stopping" in stderr, stderr
    stops = [e for e in emulator.log if e["event"] == "stop" and e["t"] >= signalled]
    assert stops and stops[0]["t"] - signalled <= 0.1, emulator.log[-5:]


@pytest.mark.parametrize("command", ["run", "session", "sweep"])
def test_a_stimulator_system_is_refused_unpaced_before_any_port_is_opened(emulator, tmp_path, command):
    system = rig_system(tmp_path, emulator.path)
    if command == "run":
        done = fes_ilc("run", system, "--out", tmp_path / "out")
    elif command == "session":
        text = system.read_text().replace(
            "record = [", 'record = [\n    "controller.resting", "controller.torqueDemand", "plant.fitness",')
        system.write_text(text)
        done = fes_ilc("session", "--system", system, "--out", tmp_path / "out")
    else:
        spec = tmp_path / "sweep.toml"
        spec.write_text(f'system = "{system}"\ntrials = 1\n[[grid]]\nparameter = "controller.L"\n'
                        'range = { from = 0.1, to = 0.2, count = 2 }\n')
        done = fes_ilc("sweep", spec, "--out", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    assert "drives a stimulator at a patient" in done.stderr and "--real-time" in done.stderr, done.stderr
    time.sleep(0.1)
    assert not [e for e in emulator.log if e["event"] != "init_sent"], emulator.log[-3:]


def test_the_stimulator_refuses_a_master_faster_than_the_wall_clock(emulator):
    fmu, vr = instantiate(emulator)
    fmu.setReal([vr["stimulation"]], [0.5])
    fmu.doStep(0.0, H)
    sent = time.monotonic()
    with pytest.raises(Exception):
        fmu.doStep(H, H)  # 50 ms of simulated time, a millisecond of the wall clock's
    time.sleep(0.05)
    assert len(emulator.events("start")) == 1, "the early step sent nothing"
    stops = [e for e in emulator.log if e["event"] == "stop" and e["t"] >= sent]
    assert stops and not emulator.stimulating
    fmu.freeInstance()


def test_a_master_that_hangs_between_steps_cannot_restart_stimulation(emulator):
    fmu, vr = instantiate(emulator)
    fmu.setReal([vr["stimulation"]], [0.5])
    for k in range(3):
        fmu.doStep(k * H, H)
        time.sleep(H)
    time.sleep(1.5)  # the device's watchdog (1 s) stops it
    assert emulator.events("watchdog_stop")
    starts = len(emulator.events("start"))
    with pytest.raises(Exception):
        fmu.doStep(3 * H, H)
    assert len(emulator.events("start")) == starts, "no Start after the gap"
    fmu.freeInstance()


def test_a_point_that_begins_too_late_sends_nothing(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path, trials=2)
    process = start_rig(system, tmp_path / "rig", "--on-overrun", "stop")
    wait_for_starts(emulator, 40)
    process.send_signal(signal.SIGSTOP)
    time.sleep(1.6)
    resumed = time.monotonic()
    process.send_signal(signal.SIGCONT)
    _, stderr = process.communicate(timeout=15)
    assert process.returncode == 1, stderr
    # where the stop lands is the machine's business: in the wait before a point (that
    # point is refused before its exchange), or, on a loaded machine, inside a point's
    # compute (that point is stopped at its end, its exchange already sent before the
    # stop); either way the run stops at once and nothing is sent after it (the refusal
    # before the exchange is asserted exactly by cosim's pacer tests)
    assert ("nothing of it was exchanged or sent" in stderr
            or "ended" in stderr and "after point" in stderr and "--on-overrun stop" in stderr), stderr
    assert not [e for e in emulator.events("start") if e["t"] > resumed], "a Start after the late point"
    assert [e for e in emulator.log if e["event"] == "stop" and e["t"] >= resumed]


def test_an_answer_to_nothing_sent_is_refused_before_the_next_start(tmp_path):
    emulator = Emulator(faults={"extra_ack": 20})
    try:
        system = rig_system(tmp_path, emulator.path)
        done = fes_ilc("run", system, "--real-time", "--real-time-factor", FACTOR, "--out", tmp_path / "rig")
        assert done.returncode == 1, done.stderr
        assert "acknowledged packet" in done.stderr and "stimulation stopped" in done.stderr, done.stderr
        # the 21st Start read the 20th's second acknowledgement: no 22nd went out
        assert len(emulator.events("start")) == 21, len(emulator.events("start"))
        assert emulator.log[-1]["event"] == "stop" or not emulator.stimulating
    finally:
        emulator.close()


def test_a_second_session_on_a_device_that_is_still_on(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path)
    first = fes_ilc("run", system, "--real-time", "--real-time-factor", FACTOR, "--out", tmp_path / "first")
    assert first.returncode == 0, first.stderr
    # the device was acknowledged by the first session: it sends no more Init
    inits = len(emulator.events("init_sent"))
    second = fes_ilc("run", system, "--real-time", "--real-time-factor", FACTOR, "--out", tmp_path / "second")
    assert second.returncode == 0, second.stderr
    assert len(emulator.events("init_sent")) == inits
    assert len(emulator.events("init_ack")) == 1
    assert emulator.events("get_mode"), "the second session asked the device's mode"
    assert len(emulator.events("init_channel_list")) == 2
    assert len(emulator.events("start")) == 2 * STEPS_PER_TRIAL
    assert emulator.log[-1]["event"] == "stop"


def test_device_state_after_a_restored_state_says_what_the_device_does(emulator):
    fmu, vr = instantiate(emulator)
    fmu.setReal([vr["stimulation"]], [0.5])
    fmu.doStep(0.0, H)
    state = fmu.getFMUstate()
    assert fmu.getInteger([vr["deviceState"]]) == [1]
    time.sleep(H)
    fmu.setBoolean([vr["enable"]], [False])
    fmu.doStep(H, H)
    assert fmu.getInteger([vr["deviceState"]]) == [2]
    fmu.setFMUstate(state)
    # the saved state said stimulating; the device is stopped
    assert fmu.getInteger([vr["deviceState"]]) == [2]
    assert not emulator.stimulating
    fmu.freeFMUstate(state)
    fmu.freeInstance()


def test_the_rig_through_ssp_keeps_its_port_and_its_safe_inputs(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path, trials=2)
    archive = tmp_path / "rig.ssp"
    done = fes_ilc("ssp", "export", system, "--out", archive)
    assert done.returncode == 0, done.stderr
    process = subprocess.Popen([FES_ILC, "run", str(archive), "--real-time", "--real-time-factor", str(FACTOR),
                                "--out", str(tmp_path / "rig")], stderr=subprocess.PIPE, text=True)
    wait_for_starts(emulator, 30)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=15)
    assert process.returncode == 130, stderr
    assert ("set plant.stimulation = 0 (read back 0), stimulator.enable = false (read back false), "
            "stimulator.stimulation = 0 (read back 0)") in stderr, stderr
    assert emulator.log[-1]["event"] == "stop" or not emulator.stimulating


def test_a_port_name_with_a_newline_is_refused_by_name(tmp_path):
    system = tmp_path / "stimulator.toml"
    system.write_text('step = 0.05\nstop_time = 0.5\nconnections = []\nrecord = ["stimulator.deviceState"]\n'
                      f'[[fmu]]\nname = "stimulator"\npath = "{STIMULATOR}"\n'
                      'parameters = { port = "/dev/ttyUSB0\\n" }\n')
    done = fes_ilc("run", system, "--real-time", "--out", tmp_path / "out")
    assert done.returncode != 0
    assert 'parameter port = "/dev/ttyUSB0\\n": expected the device\'s path alone' in done.stderr, done.stderr


def session_system(tmp_path, port):
    system = rig_system(tmp_path, port)
    text = system.read_text().replace(
        "record = [", 'record = [\n    "controller.resting", "controller.torqueDemand", "plant.fitness",')
    system.write_text(text)
    return system


def test_a_session_whose_second_run_fails_keeps_the_first_runs_results(tmp_path):
    # each run of the session is one trial (its samples, the reset step and the rest);
    # an electrode error in the second run's 50th Start
    emulator = Emulator(faults={"electrode_error": STEPS_PER_TRIAL + 50})
    try:
        system = session_system(tmp_path, emulator.path)
        out = tmp_path / "session"
        done = fes_ilc("session", "--system", system, "--real-time", "--real-time-factor", FACTOR, "--out", out)
        assert done.returncode == 1, done.stderr
        assert "Electrode error" in done.stderr and "the finished run's results (pd) are in" in done.stderr, \
            done.stderr
        import json
        kept = json.loads((tmp_path / "session.failed" / "session.json").read_text())
        assert [r["name"] for r in kept["runs"]] == ["pd"]
        assert len(kept["runs"][0]["trials"]) == 1
        assert not out.exists()
    finally:
        emulator.close()


def test_a_stale_unfinished_record_is_refused_before_the_port_is_opened(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path)
    (tmp_path / "rig.unfinished").mkdir()
    done = fes_ilc("run", system, "--real-time", "--real-time-factor", FACTOR, "--out", tmp_path / "rig")
    assert done.returncode == 2, done.stderr
    assert "holds an earlier real-time run that did not finish" in done.stderr, done.stderr
    time.sleep(0.1)
    assert not [e for e in emulator.log if e["event"] != "init_sent"], "the port was opened"
