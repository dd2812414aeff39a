"""The two FMUs in other tools' masters, libcosim and ecos (both Jacobi: every input
from the outputs of the previous communication point), compared sample by sample with
fes-ilc in the matching ordering, and against the paper's Tables 2 and 3.

feedthrough = 1 (predicted) must give the paper's loop in any master: the same series in
fes-ilc (Gauss-Seidel and Jacobi), libcosim and ecos, within 1e-9, and every entry of
Tables 2 and 3 within 0.0005 m. feedthrough = 0 (direct) must give in libcosim and ecos
what fes-ilc --jacobi gives (which is not the paper's loop: see the README).
"""

import csv
import math
import pathlib
import subprocess
import sys

import pytest

HERE = pathlib.Path(__file__).parent
STEP = 0.05
SAMPLES_PER_TRIAL = 201
TRIALS = 16
SAMPLE_TOLERANCE = 1e-9  # m for position; the stimulation is dimensionless
TABLE_TOLERANCE = 0.0005  # m, the paper prints 4 decimals and rounds its Simulink run

SCENARIOS = {  # fes-ilc paper's CSV name -> controller settings
    "scenario1_pd": {"mode": 0},
    "scenario2_pilc_L0.1": {"mode": 1, "L": 0.1},
    "scenario2_pilc_L0.2": {"mode": 1, "L": 0.2},
    "scenario2_pilc_L0.8": {"mode": 1, "L": 0.8},
    "scenario2_pilc_L0.9": {"mode": 1, "L": 0.9},
}
FEEDTHROUGH = {0: "direct", 1: "predicted"}


def read_fes_ilc(path):
    """fes-ilc paper's CSV, keyed by communication point k = round(t / h)."""
    series = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            k = round(float(row["time"]) / STEP)
            series[k] = {key: float(row[key]) for key in ("position", "stimulation", "reference", "trial")}
    return series


def run_external(master, plant_fmu, controller_fmu, out, settings):
    args = [sys.executable, str(HERE / "external_masters.py"), master, plant_fmu, controller_fmu, str(out), str(TRIALS)]
    args += [f"{k}={v}" for k, v in settings.items()]
    done = subprocess.run(args, capture_output=True, text=True, timeout=600)
    log = done.stdout + done.stderr
    assert done.returncode == 0, f"{master} failed ({done.returncode}):\n{log[-3000:]}"
    # both masters run at debug level, where every FMU log message is printed: an FMU
    # that refused a call would say fmi2Error, fmi2Discard or fmi2Fatal here
    problems = [line for line in log.splitlines() if any(s in line for s in ("fmi2Error", "fmi2Discard", "fmi2Fatal"))]
    assert not problems, f"{master}: the FMUs reported problems:\n" + "\n".join(problems[:10])
    series = {}
    with open(out) as f:
        for row in csv.DictReader(f):
            series[int(row["k"])] = {key: float(row[key]) for key in ("position", "stimulation", "reference", "trial")}
    return series


def rmse_per_trial(series):
    out = []
    for trial in range(TRIALS):
        ks = range(trial * SAMPLES_PER_TRIAL, (trial + 1) * SAMPLES_PER_TRIAL)
        out.append(math.sqrt(sum((series[k]["reference"] - series[k]["position"]) ** 2 for k in ks) / len(ks)))
    return out


def max_difference(a, b, key):
    assert a.keys() == b.keys(), "the runs cover different communication points"
    return max(abs(a[k][key] - b[k][key]) for k in a)


def assert_same_as_fes_ilc(master, name, feedthrough, theirs, fes_ilc_paper):
    """Every trial of `theirs` ran to its end and matches fes-ilc's run of `name`
    sample by sample in the ordering(s) it should match."""
    assert len(theirs) == TRIALS * SAMPLES_PER_TRIAL
    # every trial ran to its end: a master that ignored a failed step would leave
    # the controller's trial counter behind
    assert all(theirs[k]["trial"] == k // SAMPLES_PER_TRIAL for k in theirs), f"{master} {name}: trials did not advance"
    orderings = [True, False] if feedthrough == 1 else [True]
    for jacobi in orderings:
        ours = read_fes_ilc(fes_ilc_paper(feedthrough, jacobi) / f"{name}.csv")
        dp = max_difference(ours, theirs, "position")
        ds = max_difference(ours, theirs, "stimulation")
        order = "Jacobi" if jacobi else "Gauss-Seidel"
        print(f"{master} vs fes-ilc ({order}), feedthrough {feedthrough}, {name}: position {dp:.3g} m, stimulation {ds:.3g}")
        assert dp <= SAMPLE_TOLERANCE and ds <= SAMPLE_TOLERANCE, (master, name, order, dp, ds)


@pytest.mark.parametrize("master", ["libcosim", "ecos"])
@pytest.mark.parametrize("feedthrough", [0, 1])
def test_external_master_matches_fes_ilc(master, feedthrough, plant_fmu, controller_fmu, fes_ilc_paper, paper_tables, tmp_path):
    # feedthrough 0 changes nothing in the paper's tables here (it cannot, in a Jacobi
    # master): two scenarios show it; feedthrough 1 is checked on all of Tables 2 and 3
    names = list(SCENARIOS) if feedthrough == 1 else ["scenario1_pd", "scenario2_pilc_L0.1"]
    for name in names:
        settings = dict(SCENARIOS[name], feedthrough=feedthrough)
        theirs = run_external(master, plant_fmu, controller_fmu, tmp_path / f"{name}.csv", settings)
        assert_same_as_fes_ilc(master, name, feedthrough, theirs, fes_ilc_paper)
        rmse = rmse_per_trial(theirs)
        print(f"{master}, feedthrough {feedthrough}, {name}: RMSE trial 1 {rmse[0]:.4f}, 2 {rmse[1]:.4f}, 8 {rmse[7]:.4f}, 16 {rmse[15]:.4f} m")
        if feedthrough == 1:
            if name == "scenario1_pd":
                paper = paper_tables["table2_pd_only"]["rmse"]
            else:
                paper = paper_tables["table3_p_ilc"]["rmse"][name.split("_L")[1]]
            for k, p in enumerate(paper):
                assert abs(rmse[k] - p) <= TABLE_TOLERANCE, f"{master} {name} trial {k + 1}: {rmse[k]:.5f} vs paper {p}"
        elif name == "scenario2_pilc_L0.1":
            # the direct feedthrough in a Jacobi master is not the paper's loop: the
            # learning diverges (the reason for feedthrough = 1)
            assert rmse[15] > 2 * paper_tables["table3_p_ilc"]["rmse"]["0.1"][15]


def test_a_failing_fmu_in_ecos_is_detected(plant_fmu, controller_fmu, tmp_path):
    # ecos carries on after fmi2Error: a controller told to expect h = 0.1 refuses every
    # step of 0.05 s, and the checks above must see it
    with pytest.raises(AssertionError, match="fmi2Error"):
        run_external("ecos", plant_fmu, controller_fmu, tmp_path / "bad.csv", {"mode": 1, "communicationStep": 0.1})


@pytest.mark.parametrize("master", ["libcosim", "ecos"])
@pytest.mark.parametrize("feedthrough", [0, 1])
def test_the_whole_muscle_runs_in_external_masters_as_in_fes_ilc(master, feedthrough, plant_fmu, controller_fmu,
                                                                  fes_ilc_paper, tmp_path):
    # the plant's Hill muscle (muscleModel = 1) behind the controller's linearisation:
    # fes-ilc paper's hill_scenario2_pilc_L0.1, in the matching ordering
    name = "hill_scenario2_pilc_L0.1"
    settings = {"mode": 1, "L": 0.1, "linearisation": 1, "feedthrough": feedthrough, "plant.muscleModel": 1}
    theirs = run_external(master, plant_fmu, controller_fmu, tmp_path / f"{name}.csv", settings)
    assert all(0.0 <= theirs[k]["stimulation"] <= 1.0 for k in theirs), "the stimulation is a pulse width"
    assert_same_as_fes_ilc(master, name, feedthrough, theirs, fes_ilc_paper)
