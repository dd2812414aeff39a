"""At the rig without hardware: FesStimulator against a RehaStim 2 emulator on a
pseudo-terminal (rehastim2_emulator.py), the emulator itself validated by pysciencemode's
own Rehastim2 client; fmpy running the FMU; fes-ilc running the rig system in real time;
and every fault that must stop stimulation, with the time from the fault to the
emulator's recorded stop.

Times are time.monotonic() of this process and the emulator's thread (the clock every
process of the machine shares)."""

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from rehastim2_emulator import WATCHDOG, Emulator
import python_fmus

ROOT = pathlib.Path(__file__).resolve().parents[2]
STIMULATOR = ROOT / "target" / "fmu" / "FesStimulator.fmu"
FACTOR = 5.0  # the rig runs 5 times faster than the wall clock: a step every 10 ms


def steps_per_trial():
    """rig.toml's communication points per trial: its samples, the reset step and the rest."""
    import tomllib
    system = tomllib.loads((pathlib.Path(__file__).resolve().parents[2] / "orchestrator" / "systems" / "rig.toml")
                           .read_text())
    controller = next(f for f in system["fmu"] if f["name"] == "controller")["parameters"]
    h = controller["communicationStep"]
    return round(controller["trialDuration"] / h) + 1 + round(controller.get("restDuration", 0.0) / h)


STEPS_PER_TRIAL = steps_per_trial()
H = 0.05


def mapping(stimulation, max_pulse_width=300.0):
    """The pulse width FesStimulator sends for a stimulation (its documentation)."""
    if stimulation <= 0:
        return 0
    width = math.floor(stimulation * max_pulse_width + 0.5)
    return 0 if width < 20 else width


def paced():
    """An fmpy step_finished callback that holds each step until the wall clock has
    reached its time: FesStimulator refuses a step that comes early."""
    origin = []

    def step_finished(t, recorder):
        if not origin:
            # the first call follows the first step, from t - H: that step began now
            origin.append(time.monotonic() - (t - H))
        delay = origin[0] + t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        return True
    return step_finished


@pytest.fixture
def emulator():
    e = Emulator()
    yield e
    e.close()


def test_the_emulator_is_what_pysciencemodes_client_expects(emulator):
    from pysciencemode import Channel, Device, Rehastim2
    device = Rehastim2(emulator.path)
    channels = [Channel(mode="single", no_channel=1, amplitude=20, pulse_width=200, device_type=Device.Rehastim2),
                Channel(mode="doublet", no_channel=3, amplitude=15, pulse_width=100, device_type=Device.Rehastim2)]
    device.init_channel(stimulation_interval=25, list_channels=channels)
    device.start_stimulation(upd_list_channels=channels)
    time.sleep(0.2)
    channels[0].set_pulse_width(350)
    device.start_stimulation(upd_list_channels=channels)
    time.sleep(0.2)
    device.end_stimulation()
    device.disconnect()
    events = [e["event"] for e in emulator.log if e["event"] not in ("init_sent", "watchdog_packet")]
    assert "bad_packet" not in events and "unknown_command" not in events, emulator.log
    assert events[0] == "init_ack"
    init = emulator.events("init_channel_list")[-1]
    assert init["channels"] == [1, 3] and init["interval"] == 25.0, init
    starts = emulator.events("start")
    assert [[(p["channel"], p["mode"], p["pulse_width"], p["current"]) for p in s["pulses"]] for s in starts] == [
        [(1, 0, 200, 20), (3, 1, 100, 15)], [(1, 0, 350, 20), (3, 1, 100, 15)]]
    assert events[-1] == "stop"


def test_fmpy_validates_the_stimulator_and_runs_it_against_the_emulator(emulator):
    assert validate_fmu(str(STIMULATOR)) == []
    t = np.arange(0, 1.0001, H)
    stimulation = 0.5 + 0.5 * np.sin(2 * np.pi * t)
    stimulation[5] = 0.03  # 9 us: below the device's 20 us, so no pulse
    signals = np.array(list(zip(t, stimulation, [True] * len(t))),
                       dtype=[("time", np.float64), ("stimulation", np.float64), ("enable", np.bool_)])
    result = simulate_fmu(str(STIMULATOR), start_time=0, stop_time=1.0, step_size=H, output_interval=H,
                          input=signals, start_values={"port": emulator.path, "current": 25},
                          step_finished=paced())
    starts = emulator.events("start")
    assert len(starts) == 20
    for k, start in enumerate(starts):
        assert start["pulses"] == [dict(channel=1, mode=0, pulse_width=mapping(stimulation[k]),
                                        current=25 if mapping(stimulation[k]) else 0)], (k, start)
    # what the FMU says it sent is what the device got
    assert list(result["pulseWidth"][1:]) == [s["pulses"][0]["pulse_width"] for s in starts]
    # fmi2Terminate stopped it
    assert emulator.log[-1]["event"] == "stop"


def test_the_inits_queued_before_the_port_was_opened_are_all_answered(emulator):
    """The device repeats Init every 0.1 s until it reads an InitAck: a host that opens
    the port late finds several on the line (and one may cross its InitAck). The
    stimulator answers the last one and takes none of them for a restart."""
    time.sleep(0.65)  # six or seven Inits wait on the line
    queued = len(emulator.events("init_sent"))
    assert queued >= 5
    t = np.arange(0, 0.5001, H)
    signals = np.array(list(zip(t, [0.5] * len(t), [True] * len(t))),
                       dtype=[("time", np.float64), ("stimulation", np.float64), ("enable", np.bool_)])
    simulate_fmu(str(STIMULATOR), start_time=0, stop_time=0.5, step_size=H, output_interval=H,
                 input=signals, start_values={"port": emulator.path, "current": 25}, step_finished=paced())
    assert len(emulator.events("start")) == 10
    assert len(emulator.events("init_channel_list")) == 1


def instantiate(emulator, **parameters):
    description = read_model_description(str(STIMULATOR))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    import fmpy
    unzipped = fmpy.extract(str(STIMULATOR))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="stimulator")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0)
    fmu.enterInitializationMode()
    fmu.setString([vr["port"]], [emulator.path])
    for name, value in parameters.items():
        fmu.setInteger([vr[name]], [value])
    fmu.exitInitializationMode()
    return fmu, vr


# the emulator reads the line every 5 ms: a packet written during a call is recorded
# within this long after the call returns
RECORDING_LATENCY = 0.02


def stop_within(emulator, before, after):
    time.sleep(0.1)
    stops = [e for e in emulator.log if e["event"] == "stop" and e["t"] >= before]
    assert stops, f"no StopChannelListMode after the fault: {emulator.log[-3:]}"
    assert stops[0]["t"] <= after + RECORDING_LATENCY, \
        f"the Stop came {stops[0]['t'] - after:.4f} s after the call returned"
    return stops[0]["t"] - before


@pytest.mark.parametrize("fault", ["enable", "nan", "infinite", "beyond", "beyond_negative", "terminate",
                                   "reset", "free"])
def test_each_fault_stops_stimulation_in_that_same_call(emulator, fault):
    fmu, vr = instantiate(emulator)
    fmu.setReal([vr["stimulation"]], [0.5])
    for k in range(3):
        fmu.doStep(k * H, H)
        time.sleep(H)
    assert emulator.stimulating
    before = time.monotonic()
    error = None
    try:
        if fault == "enable":
            fmu.setBoolean([vr["enable"]], [False])
            fmu.doStep(3 * H, H)
        elif fault in ("nan", "infinite"):
            fmu.setReal([vr["stimulation"]], [float("nan") if fault == "nan" else float("inf")])
        elif fault in ("beyond", "beyond_negative"):
            # -1.5 without an antagonist channel stops as 1.5 does: it is no pulse width
            fmu.setReal([vr["stimulation"]], [1.5 if fault == "beyond" else -1.5])
            fmu.doStep(3 * H, H)
        elif fault == "terminate":
            fmu.terminate()
        elif fault == "reset":
            fmu.reset()
        elif fault == "free":
            fmu.freeInstance()
    except Exception as e:  # fmpy raises on fmi2Error
        error = e
    after = time.monotonic()
    took = stop_within(emulator, before, after)
    assert not emulator.stimulating
    if fault in ("nan", "infinite", "beyond", "beyond_negative"):
        assert error is not None, "the fault is an error"
    print(f"{fault}: Stop {took * 1e3:.2f} ms into the call")
    if fault != "free":
        try:
            fmu.freeInstance()
        except Exception:
            pass


def rig_system(folder, port, trials=1, extra=""):
    text = (ROOT / "orchestrator" / "systems" / "rig.toml").read_text()
    text = text.replace("trials = 16", f"trials = {trials}")
    text = text.replace("../../target/fmu/", str(ROOT / "target" / "fmu") + "/")
    text = text.replace("/dev/ttyUSB0", port)
    # the tests run the rig FACTOR times faster than the wall clock, against the emulator
    text = text.replace("stimulationInterval = 25.0 }", f"stimulationInterval = 25.0, realTimeFactor = {FACTOR} }}")
    path = folder / "rig.toml"
    path.write_text(text + extra)
    return path


def fes_ilc(*args, env=None):
    return subprocess.run([str(ROOT / "target" / "release" / "fes-ilc"), *map(str, args)],
                          capture_output=True, text=True, env=env)


def read_signals(path):
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    return header, np.array([[float(x) for x in line.split(",")] for line in lines[1:]])


def test_the_rig_in_real_time_stimulates_what_the_controller_asks(emulator, tmp_path):
    system = rig_system(tmp_path, emulator.path)
    out = tmp_path / "rig"
    done = fes_ilc("run", system, "--real-time", "--real-time-factor", FACTOR, "--on-overrun", "stop",
                   "--out", out)
    assert done.returncode == 0, done.stderr
    header, rows = read_signals(out / "signals.csv")
    stimulation = rows[:, header.index("controller.stimulation")]
    starts = emulator.events("start")
    # one StartChannelListMode for each step (201 samples, the reset step and the rest's
    # points, in which the stimulation is 0)
    assert len(starts) == len(rows) - 1 == STEPS_PER_TRIAL
    sent = [s["pulses"][0]["pulse_width"] for s in starts]
    assert sent == [mapping(s) for s in stimulation[:-1]]
    # (trial 1 carries the identification's multisine, which the linearisation turns
    # into pulses on its positive half: about a third of the steps)
    assert max(sent) >= 50 and sum(1 for w in sent if w > 0) > 50, "the rig stimulated"
    assert list(rows[1:, header.index("stimulator.pulseWidth")]) == sent
    # paced: the steps reached the device h / F apart on average
    span = starts[-1]["t"] - starts[0]["t"]
    assert abs(span - (STEPS_PER_TRIAL - 1) * H / FACTOR) < 0.1, span
    # fmi2Terminate at the end stopped it
    assert emulator.log[-1]["event"] == "stop"


OPERATOR = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Boolean, Integer, Real


class Operator(Fmi2Slave):
    """Between the controller and the stimulator: passes the stimulation on, and at
    `at` s turns `enable` off (fault 1), the stimulation to NaN (2) or to 1.5 (3)."""

    author = "fes-ilc tests"
    description = "The operator's switch and a faulty signal line"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.stimulation = 0.0
        self.enable = True
        self.fault = 0
        self.at = 1.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("stimulation", causality=Fmi2Causality.output))
        self.register_variable(Boolean("enable", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Integer("fault", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        self.stimulation = self.u
        if current_time + step_size >= self.at - 1e-9:
            if self.fault == 1:
                self.enable = False
            elif self.fault == 2:
                self.stimulation = float("nan")
            elif self.fault == 3:
                self.stimulation = 1.5
        return True
'''


@pytest.fixture(scope="module")
def operator_fmu(tmp_path_factory):
    python_fmus.skip_without_shared_libpython()
    return python_fmus.build(tmp_path_factory.mktemp("operator"), "Operator", OPERATOR)


@pytest.mark.parametrize("fault,name", [(1, "enable"), (2, "nan"), (3, "beyond")])
def test_an_operator_or_a_signal_fault_stops_the_rig_within_its_step(emulator, operator_fmu, tmp_path, fault, name):
    system = rig_system(tmp_path, emulator.path)
    text = system.read_text()
    text = text.replace('"controller.stimulation -> stimulator.stimulation",',
                        '"controller.stimulation -> operator.u",\n    "operator.stimulation -> stimulator.stimulation",\n'
                        '    "operator.enable -> stimulator.enable",')
    at = 2.0
    text += (f'\n[[fmu]]\nname = "operator"\npath = {json.dumps(str(operator_fmu))}\n'
             f'parameters = {{ fault = {fault}, at = {at} }}\n')
    system.write_text(text)
    out = tmp_path / "rig"
    done = fes_ilc("run", system, "--real-time", "--real-time-factor", FACTOR, "--out", out, env=python_fmus.host_environment())
    starts = emulator.events("start")
    stops = emulator.events("stop")
    assert stops, emulator.log[-5:]
    # the fault reaches the stimulator at the point t = at (the operator's output of
    # the step that ends there): no Start after it, the Stop within that step
    fault_point = round(at / H)
    last = starts[-1]
    assert len(starts) == fault_point, (len(starts), fault_point)
    took = stops[0]["t"] - last["t"]
    print(f"{name}: Stop {took * 1e3:.1f} ms after the last Start (a step is {H / FACTOR * 1e3:.0f} ms)")
    assert took <= H / FACTOR + 0.05, took
    if name == "enable":
        assert done.returncode == 0, done.stderr
        header, rows = read_signals(out / "signals.csv")
        assert rows[-1, header.index("stimulator.deviceState")] == 2
    else:
        assert done.returncode == 1, done.stderr
        assert ("operator.stimulation is NaN" if name == "nan" else "stimulation = 1.5") in done.stderr, done.stderr


@pytest.mark.parametrize("fault,words", [
    ("electrode_error", "Electrode error"),
    ("silent", "did not acknowledge StartChannelListMode within 0.1 s"),
    ("garbage", "bytes that are no packet"),
    ("close", "the line was closed"),
])
def test_a_device_fault_ends_the_run_with_exit_1_and_the_devices_words(tmp_path, fault, words):
    emulator = Emulator(faults={fault: 40})
    try:
        system = rig_system(tmp_path, emulator.path)
        done = fes_ilc("run", system, "--real-time", "--real-time-factor", FACTOR, "--out", tmp_path / "rig")
        assert done.returncode == 1, done.stderr
        assert words in done.stderr, done.stderr
        assert "stimulation stopped" in done.stderr, done.stderr
        event = {"electrode_error": "electrode_error", "silent": "silent", "garbage": "garbage",
                 "close": "closed"}[fault]
        fault_at = emulator.events(event)[0]["t"]
        if fault == "close":
            # unplugged: nothing reaches the device, whose own watchdog is all there is
            assert not emulator.stimulating
            return
        stop = next(e["t"] for e in emulator.log if e["event"] == "stop" and e["t"] >= fault_at)
        took = stop - fault_at
        print(f"{fault}: Stop {took * 1e3:.1f} ms after the fault")
        # within one step plus the answer timeout (0.1 s)
        assert took <= H / FACTOR + 0.1 + 0.05, took
        # the 40th StartChannelListMode is the one the fault answers (an electrode error
        # answers instead of an acknowledgement, and that Start is not delivered)
        assert len(emulator.events("start")) == (39 if fault == "electrode_error" else 40)
    finally:
        emulator.close()


@pytest.mark.parametrize("how", ["SIGKILL", "SIGSTOP"])
def test_a_killed_or_hung_master_lets_the_devices_watchdog_stop_it(emulator, tmp_path, how):
    system = rig_system(tmp_path, emulator.path, trials=2)
    process = subprocess.Popen([str(ROOT / "target" / "release" / "fes-ilc"), "-q", "run", str(system),
                                "--real-time", "--out", str(tmp_path / "rig")])
    try:
        time.sleep(2.0)
        assert emulator.stimulating or emulator.events("start"), "the rig had started"
        signalled = time.monotonic()
        os.kill(process.pid, getattr(signal, how))
        time.sleep(WATCHDOG + 0.5)
        stops = [e for e in emulator.log if e["event"] in ("watchdog_stop", "stop") and e["t"] >= signalled - H]
        assert stops, emulator.log[-3:]
        took = stops[0]["t"] - signalled
        print(f"{how}: the device stopped {took:.3f} s after the signal (its watchdog {WATCHDOG} s)")
        # nothing kept it alive: its watchdog's time after the last step, at most
        assert stops[0]["event"] == "watchdog_stop"
        assert took <= WATCHDOG + H + 0.05, took
        assert not [e for e in emulator.events("start") if e["t"] > signalled + 0.01]
    finally:
        process.kill()
        process.wait()


def test_a_port_without_a_device_is_refused_naming_the_port_and_what_did_not_answer(tmp_path):
    import tty
    master, slave = os.openpty()  # a line on which nobody answers
    tty.setraw(slave)
    silent_port = os.ttyname(slave)
    missing = str(tmp_path / "no-such-port")
    try:
        for port, words in [(silent_port, f"{silent_port}: the RehaStim 2 sent no Init within 0.3 s"),
                            (missing, f"could not open the serial port {missing}")]:
            system = tmp_path / "stimulator.toml"
            system.write_text(f'step = 0.05\nstop_time = 0.5\nconnections = []\nrecord = ["stimulator.deviceState"]\n'
                              f'[[fmu]]\nname = "stimulator"\npath = {json.dumps(str(STIMULATOR))}\n'
                              f'parameters = {{ port = {json.dumps(port)}, initTimeout = 0.3 }}\n')
            started = time.monotonic()
            done = fes_ilc("run", system, "--real-time", "--out", tmp_path / "out")
            assert time.monotonic() - started < 5.0
            assert done.returncode != 0 and words in done.stderr, done.stderr
    finally:
        os.close(master)
        os.close(slave)
