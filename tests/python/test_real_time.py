"""fes-ilc run --real-time with an FMU we did not write (pythonfmu) that sleeps past its
deadline: --on-overrun stop ends the run at that point with the stimulation set to 0
and every FMU terminated (exit 1), --on-overrun continue counts the overrun and finishes."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

import python_fmus

ROOT = pathlib.Path(__file__).resolve().parents[2]

SLEEPER = '''
import time
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Sleeper(Fmi2Slave):
    """Sleeps `duration` seconds in the first fmi2DoStep at or after `sleep_at`."""

    author = "fes-ilc tests"
    description = "An FMU that sleeps past its real-time deadline once"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.sleep_at = 1.0
        self.duration = 0.2
        self.slept = 0.0
        self.register_variable(Real("sleep_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("duration", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("slept", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if self.slept == 0.0 and current_time >= self.sleep_at - 1e-9:
            time.sleep(self.duration)
            self.slept = self.duration
        return True
'''


@pytest.fixture(scope="module")
def sleeper(tmp_path_factory):
    python_fmus.skip_without_shared_libpython()
    return python_fmus.build(tmp_path_factory.mktemp("sleeper"), "Sleeper", SLEEPER)


def system(folder, sleeper, plant_fmu, controller_fmu):
    text = (ROOT / "orchestrator" / "systems" / "paper.toml").read_text()
    text = text.replace("trials = 16", "trials = 1")
    text = text.replace("../../target/fmu/FesPlant.fmu", plant_fmu)
    text = text.replace("../../target/fmu/FesController.fmu", controller_fmu)
    # the sleeper beside the paper's pair, asleep for 0.2 s at t = 1 s
    at = text.index("[metrics]")
    text = (text[:at] + f'[[fmu]]\nname = "sleeper"\npath = {json.dumps(str(sleeper))}\n'
            'parameters = { sleep_at = 1.0, duration = 0.2 }\n\n' + text[at:])
    path = folder / "system.toml"
    path.write_text(text)
    return path


def run(fes_ilc, *args):
    return subprocess.run([fes_ilc, *map(str, args)], capture_output=True, text=True,
                          env=python_fmus.host_environment())


def test_an_fmu_that_sleeps_past_its_deadline_stops_the_run_with_the_stimulation_at_0(
        fes_ilc, sleeper, plant_fmu, controller_fmu, tmp_path):
    path = system(tmp_path, sleeper, plant_fmu, controller_fmu)
    out = tmp_path / "stopped"
    done = run(fes_ilc, "run", path, "--real-time", "--real-time-factor", "4", "--on-overrun", "stop",
               "--out", out)
    assert done.returncode == 1, done.stderr
    # t = 1 s is point 20 at h = 0.05 s
    assert "real-time overrun at point 20 (t = 1 s)" in done.stderr, done.stderr
    assert "set plant.stimulation = 0 (read back 0) and terminated every FMU" in done.stderr, done.stderr
    failed = tmp_path / "stopped.failed"
    assert not out.exists()
    summary = json.loads((failed / "timing.json").read_text())
    assert summary["overruns"] == 1 and summary["first_overrun"] == 20, summary
    # the sleep is in point 20's compute time, and the record ends there
    rows = (failed / "timing.csv").read_text().splitlines()[1:]
    point, deadline, lateness, compute = map(float, rows[-1].split(","))
    assert point == 20 and compute >= 0.2, rows[-1]
    signals = (failed / "signals.csv").read_text().splitlines()
    assert len(signals) == 1 + 21


def test_an_overrun_is_counted_and_the_run_goes_on_under_continue(
        fes_ilc, sleeper, plant_fmu, controller_fmu, tmp_path):
    path = system(tmp_path, sleeper, plant_fmu, controller_fmu)
    out = tmp_path / "continued"
    done = run(fes_ilc, "run", path, "--real-time", "--real-time-factor", "4", "--out", out)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "timing.json").read_text())
    # point 20 overruns, and the points that catch up after it begin late: at factor 4
    # a point is due every 12.5 ms, so the 0.2 s sleep makes about 16 of them late
    assert summary["first_overrun"] == 20, summary
    assert 1 <= summary["overruns"] <= 17, summary
    assert summary["lateness"]["max"] >= 0.15, summary
    # and then back on the absolute schedule: the run lasted its simulated time
    assert abs(summary["achieved_factor"] - 4.0) <= 0.05, summary
    assert len((out / "timing.csv").read_text().splitlines()) == 1 + 202
