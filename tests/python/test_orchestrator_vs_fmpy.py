"""fes-ilc against masters and FMUs it did not write."""

import csv
import os
import pathlib
import subprocess
import sys
import sysconfig

import numpy as np
import pytest
from fmpy import simulate_fmu

import fmpy_master
import python_fmus

SIGNALS = ["reference", "position", "velocity", "pd_output", "stimulation", "learned_offset", "constraint",
           "torque_demand", "torque"]


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header = [h.strip('"') for h in rows[0]]
    return header, np.array([[float(x) for x in r] for r in rows[1:]])


@pytest.fixture(scope="module")
def paper_runs(fes_ilc, tmp_path_factory):
    out = {}
    for ordering in ("gauss-seidel", "jacobi"):
        folder = tmp_path_factory.mktemp(ordering)
        args = [fes_ilc, "-q", "paper", "--out", str(folder), "--system",
                str(pathlib.Path(__file__).resolve().parents[2] / "orchestrator" / "systems" / "paper.toml")]
        if ordering == "jacobi":
            args.append("--jacobi")
        subprocess.run(args, check=True)
        out[ordering] = folder
    return out


@pytest.mark.parametrize("ordering", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("scenario,parameters,plant_parameters", [
    ("scenario1_pd", {"mode": 0}, {}),
    ("scenario2_pilc_L0.1", {"mode": 1, "L": 0.1}, {}),
    ("scenario3_peak_L0.8", {"mode": 2, "L": 0.8, "constraintUpdate": 0}, {}),
    ("scenario3_paper_L0.1", {"mode": 2, "L": 0.1, "constraintUpdate": 1}, {}),
    # the whole muscle (eq 5) behind the controller's linearisation (eq 5.6)
    ("hill_scenario2_pilc_L0.1", {"mode": 1, "L": 0.1, "linearisation": True}, {"muscleModel": 1}),
    ("hill_scenario2_pilc_L0.9", {"mode": 1, "L": 0.9, "linearisation": True}, {"muscleModel": 1}),
])
def test_paper_run_equals_an_fmpy_master_sample_by_sample(plant_fmu, controller_fmu, paper_runs,
                                                           ordering, scenario, parameters, plant_parameters):
    header, ours = read_csv(paper_runs[ordering] / f"{scenario}.csv")
    rows, _ = fmpy_master.run(plant_fmu, controller_fmu, parameters, trials=16,
                              jacobi=(ordering == "jacobi"), plant_parameters=plant_parameters)
    theirs = np.array(rows, dtype=float)
    assert ours.shape == theirs.shape
    for name in ["time", "trial", "sample"] + SIGNALS:
        i = header.index(name)
        j = fmpy_master.COLUMNS.index(name)
        difference = np.max(np.abs(ours[:, i] - theirs[:, j]))
        assert difference <= 1e-12, f"{scenario} {ordering} {name}: max difference {difference}"



PYTHON_FMU = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, Integer, Boolean, String


class FirstOrder(Fmi2Slave):
    """A first-order lag y' = (k u - y) / tau, ten explicit Euler substeps per step,
    and a discrete counter of the steps taken while `enabled`."""

    author = "fes-ilc tests"
    description = "First-order lag built with pythonfmu"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.k = 2.0
        self.tau = 0.5
        self.enabled = True
        self.count = 0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Boolean("enabled", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Integer("count", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("tau", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        # a String output, as the Reference FMU Feedthrough has: left out of the default
        # recording by fmpy, and so by fes-ilc
        self.state = "idle"
        self.register_variable(String("state", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        dt = step_size / 10
        for _ in range(10):
            self.y += dt * (self.k * self.u - self.y) / self.tau
        if self.enabled:
            self.count += 1
        self.state = "counting" if self.enabled else "idle"
        return True
'''


def test_simulate_matches_fmpy_on_a_pythonfmu_fmu(fes_ilc, tmp_path):
    python_fmus.skip_without_shared_libpython()
    fmu = str(python_fmus.build(tmp_path, "FirstOrder", PYTHON_FMU))
    # a time event at 0.73 s (repeated time) and a discrete change at 1.25 s
    (tmp_path / "input.csv").write_text(
        "time,u,enabled\n0,0,1\n0.5,1,1\n0.73,1,1\n0.73,0.25,1\n1.25,1,0\n2,-0.5,0\n")
    signals = np.array([(0.0, 0.0, True), (0.5, 1.0, True), (0.73, 1.0, True), (0.73, 0.25, True),
                        (1.25, 1.0, False), (2.0, -0.5, False)],
                       dtype=[("time", np.float64), ("u", np.float64), ("enabled", np.bool_)])
    expected = simulate_fmu(fmu, start_time=0.0, stop_time=2.0, step_size=0.05, output_interval=0.05,
                            input=signals, start_values={"k": 1.5})
    environment = python_fmus.host_environment()
    out = tmp_path / "ours.csv"
    subprocess.run([fes_ilc, "-q", "simulate", fmu, "--start", "0", "--stop", "2", "--step", "0.05",
                    "--set", "k=1.5", "--input", str(tmp_path / "input.csv"), "--out", str(out)],
                   check=True, env=environment)
    header, ours = read_csv(out)
    assert header == ["time"] + [n for n in expected.dtype.names if n != "time"]
    assert ours.shape[0] == len(expected)
    for i, name in enumerate(header):
        theirs = expected[name].astype(float)
        difference = np.max(np.abs(ours[:, i] - theirs))
        assert difference <= 1e-12, f"{name}: max difference {difference}"
    # the input really drove the model: y moved and the counter stopped when disabled
    assert ours[:, header.index("y")].max() > 0.5
    # fmpy stepped to the time event at 0.73 s, and so did we
    assert np.any(np.isclose(ours[:, 0], 0.73))
    at_1_25 = int(np.argmin(np.abs(ours[:, 0] - 1.25)))  # where `enabled` drops to false
    assert ours[-1, header.index("count")] == ours[at_1_25, header.index("count")] > 0
    # the String output is not in fmpy's default recording, nor in ours
    assert "state" not in header and "state" not in expected.dtype.names
    # asked for explicitly, it is refused with a message that says why
    refused = subprocess.run([fes_ilc, "-q", "simulate", fmu, "--stop", "1", "--output", "y,state",
                              "--out", str(tmp_path / "refused.csv")], env=environment, capture_output=True, text=True)
    assert refused.returncode == 2, refused.stderr
    assert "--output state: String variables cannot be recorded" in refused.stderr, refused.stderr
    assert not (tmp_path / "refused.csv").exists()


def test_simulate_plant_like_fmpy(fes_ilc, plant_fmu, tmp_path):
    # ramps, and a discontinuity at 2.02 s (off the 0.05 s grid) that the plant,
    # which takes any step size, is stepped to
    (tmp_path / "input.csv").write_text("time,stimulation\n0,0\n1,0.5\n2.02,0.5\n2.02,1.0\n4,0.5\n6,-0.2\n10,0\n")
    signals = np.array([(0.0, 0.0), (1.0, 0.5), (2.02, 0.5), (2.02, 1.0), (4.0, 0.5), (6.0, -0.2), (10.0, 0.0)],
                       dtype=[("time", np.float64), ("stimulation", np.float64)])
    expected = simulate_fmu(plant_fmu, step_size=0.05, output_interval=0.05, input=signals,
                            start_values={"K_B2": 4.0})
    out = tmp_path / "ours.csv"
    subprocess.run([fes_ilc, "-q", "simulate", plant_fmu, "--set", "K_B2=4.0",
                    "--input", str(tmp_path / "input.csv"), "--out", str(out)], check=True)
    header, ours = read_csv(out)
    assert header == list(expected.dtype.names)
    assert ours.shape[0] == len(expected) == 202  # 201 regular points and the event
    for i, name in enumerate(header):
        difference = np.max(np.abs(ours[:, i] - expected[name].astype(float)))
        assert difference <= 1e-12, f"{name}: max difference {difference}"
