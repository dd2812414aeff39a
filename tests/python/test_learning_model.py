"""Learning with the patient at hand (learningModel 1) in masters that know nothing of
ILC: fmpy's FMU2Slave loop and FMU3Slave give the same series as `fes-ilc run`."""

import csv
import pathlib
import subprocess

import numpy as np

import fmpy_master

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMI3 = ROOT / "target" / "fmu" / "fmi3"

CONTROLLER = {"mode": 1, "L": 0.1, "learningLaw": 1, "learningModel": 1, "changeWeight": 3e-6,
              "stimulationChangeWeight": 3e-5, "identificationExcitation": 1.0, "excitationLowestFrequency": 4.0}
# a patient far from the paper's, with noisy sensors, an effort and a random torque
PLANT = {"K_M2": 0.45, "K_B2": 4.2, "wn": 3.3, "zeta": 0.7, "positionNoise": 0.0005, "velocityNoise": 0.005,
         "disturbanceTorque": 0.005, "disturbanceBandwidth": 1.0, "effortTorque": 0.02, "noiseSeed": 11}
TRIALS = 4
# fes-ilc's column and fmpy_master's
PAIRS = [("controller.reference", "reference"), ("plant.position", "position"), ("plant.velocity", "velocity"),
         ("controller.pdOutput", "pd_output"), ("controller.stimulation", "stimulation"),
         ("controller.learnedOffset", "learned_offset")]


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return [h.strip('"') for h in rows[0]], np.array([[float(x) for x in r] for r in rows[1:]])


# patient.toml's controller for a linear muscle (the recommended scheme, offline: no rest,
# the fit of the trial just ended waited for at the reset step)
RECOMMENDED = dict(CONTROLLER, learningLaw=3, fitBeforeUpdate=True)


def test_fmpy_fmi2_and_fmi3_loops_give_fes_ilcs_series(fes_ilc, plant_fmu, controller_fmu, tmp_path):
    same_series(fes_ilc, plant_fmu, controller_fmu, tmp_path, CONTROLLER, exact_trials=2)


def test_the_recommended_scheme_in_fmpy_loops_gives_fes_ilcs_series(fes_ilc, plant_fmu, controller_fmu, tmp_path):
    # (its first update is on the identified patient already: trial 1 alone is exact)
    same_series(fes_ilc, plant_fmu, controller_fmu, tmp_path, RECOMMENDED, exact_trials=1)


def same_series(fes_ilc, plant_fmu, controller_fmu, tmp_path, controller_parameters, exact_trials):
    out = tmp_path / "run"
    text = (ROOT / "orchestrator" / "systems" / "paper.toml").read_text()
    assert "trials = 16" in text
    text = text.replace("trials = 16", f"trials = {TRIALS}").replace("../../target/fmu/", str(ROOT / "target" / "fmu") + "/")
    system = tmp_path / "paper.toml"
    system.write_text(text)
    sets = [f"controller.{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in controller_parameters.items()]
    sets += [f"plant.{k}={v}" for k, v in PLANT.items()]
    args = [fes_ilc, "-q", "run", str(system), "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True)
    header, ours = read_csv(out / "signals.csv")
    series = []
    for plant, controller in [(plant_fmu, controller_fmu),
                              (str(FMI3 / "FesPlant.fmu"), str(FMI3 / "FesController.fmu"))]:
        rows, _ = fmpy_master.run(plant, controller, controller_parameters, trials=TRIALS, plant_parameters=PLANT)
        theirs = np.array(rows, dtype=float)
        series.append(theirs)
        # fes-ilc records the point that opens the next trial as well
        assert ours.shape[0] in (theirs.shape[0], theirs.shape[0] + 1), (ours.shape, theirs.shape)
        n = theirs.shape[0]
        for name, column in PAIRS:
            a, b = ours[:n, header.index(name)], theirs[:, fmpy_master.COLUMNS.index(column)]
            difference = np.max(np.abs(a - b))
            # equal to the last bit up to the first update on the identified model; from
            # there on within 1e-8 of the signal's range (measured: 3e-9 of the
            # stimulation's, the fit's result differing at 1e-10 between the fes-ilc
            # process and the Python one, each repeating itself exactly)
            exact = exact_trials * (n // TRIALS)
            assert np.max(np.abs(a[:exact] - b[:exact])) <= 1e-12, f"{controller}: {name}"
            assert difference <= 1e-8 * max(np.ptp(a), 1e-3), f"{controller}: {name} differs by {difference}"
        # the scheme learned: the last trial's error is a fraction of the first's
        rmse = fmpy_master.rmse_per_trial(rows, n // TRIALS)
        assert rmse[-1] < 0.2 * rmse[0], rmse
    # FMI 2.0 and FMI 3.0 in the same master: the same series to the last bit
    assert np.array_equal(series[0], series[1])
