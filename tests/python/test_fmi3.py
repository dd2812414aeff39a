"""The FMI 3.0 FMUs (target/fmu/fmi3/) in tools that know nothing of ILC: fmpy's
validation and its FMU3Slave, and ecos (ecospy, which reads FMI 3.0; libcosim does
not). The reference for every series is the same run of the FMI 2.0 FMUs, in the same
master: the two archives hold one model behind two APIs, so the series must be equal
sample by sample (tolerance 0: the same floating-point operations in the same order).
"""

import ctypes
import os
import pathlib
import shutil
import subprocess
import sys
import zipfile

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import fmpy_master

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMI3 = ROOT / "target" / "fmu" / "fmi3"
SAMPLES = 201


def fmu3(name):
    path = FMI3 / f"{name}.fmu"
    assert path.exists(), f"{path} missing: run scripts/build-fmus"
    return str(path)


@pytest.mark.parametrize("name", ["FesPlant", "FesController", "FesStimulator"])
def test_fmi3_archives_pass_fmpy_validation(name):
    path = fmu3(name)
    assert validate_fmu(path) == []
    description = read_model_description(path)
    assert description.fmiVersion == "3.0"
    assert description.coSimulation is not None and description.modelExchange is None
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    # FMI 3.0 platform tuples, as many as the FMI 2.0 archive has platforms
    with zipfile.ZipFile(ROOT / "target" / "fmu" / f"{name}.fmu") as z:
        fmi2_binaries = [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")]
    fmi3_binaries = [n for n in names if n.startswith("binaries/") and not n.endswith("/")]
    assert len(fmi3_binaries) == len(fmi2_binaries) >= 1
    tuples = {"binaries/linux64/": "binaries/x86_64-linux/", "binaries/win64/": "binaries/x86_64-windows/",
              "binaries/aarch64-linux/": "binaries/aarch64-linux/"}
    for entry in fmi2_binaries:
        folder = entry[:entry.index("/", len("binaries/")) + 1]
        assert entry.replace(folder, tuples[folder]) in names
    assert {"documentation/index.html", "documentation/diagram.svg",
            "documentation/licenses/license.txt"} <= names


CASES = {
    "PD only": dict(mode=0),
    "P-ILC": dict(mode=1, L=0.1),
    "P-ILC + constraint": dict(mode=2, L=0.1),
    "constraint, paper rule": dict(mode=2, L=0.1, constraintUpdate=1),
    "predicted feedthrough": dict(mode=2, L=0.1, feedthrough=1),
    "constrained law": dict(mode=1, learningLaw=3),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fmu3slave_loop_equals_the_fmi2_series(plant_fmu, controller_fmu, case):
    """fmpy's FMU3Slave in dependency order over 16 trials: every signal of every
    sample equal to the FMI 2.0 FMUs' in fmpy's FMU2Slave (the same loop)."""
    parameters = CASES[case]
    reference, _ = fmpy_master.run(plant_fmu, controller_fmu, parameters, 16)
    rows, _ = fmpy_master.run(fmu3("FesPlant"), fmu3("FesController"), parameters, 16)
    assert len(rows) == len(reference) == 16 * SAMPLES
    differing = [(a, b) for a, b in zip(rows, reference) if a != b]
    assert not differing, f"{len(differing)} samples differ, first {differing[0]}"


def test_fmu3slave_jacobi_and_hill_muscle_equal_the_fmi2_series(plant_fmu, controller_fmu):
    parameters = dict(mode=2, L=0.1, feedthrough=1, linearisation=1)
    plant = dict(muscleModel=1)
    reference, _ = fmpy_master.run(plant_fmu, controller_fmu, parameters, 16, jacobi=True, plant_parameters=plant)
    rows, _ = fmpy_master.run(fmu3("FesPlant"), fmu3("FesController"), parameters, 16, jacobi=True,
                              plant_parameters=plant)
    assert rows == reference


def test_learning_carried_from_one_session_to_the_next():
    """16 trials in one session, and the same 16 as two sessions of 8 joined by the
    array variables alone (trialLearnedOffset -> initialLearnedOffset, trialConstraint ->
    initialConstraintProfile, with identifiedVelocityLimit -> velocityLimit): the
    second session's trials equal trials 8-15 of the single one, sample by sample."""
    plant, controller = fmu3("FesPlant"), fmu3("FesController")
    parameters = dict(mode=2, L=0.1)
    whole, _ = fmpy_master.run(plant, controller, parameters, 16)
    first, _, learned = fmpy_master.run(plant, controller, parameters, 8,
                                        read_arrays=("trialLearnedOffset", "trialConstraint"))
    assert first == whole[:8 * SAMPLES]
    assert len(learned["trialLearnedOffset"]) == SAMPLES
    assert max(abs(u) for u in learned["trialLearnedOffset"]) > 1e-3, "nothing was learned"
    assert min(learned["trialConstraint"]) > 0, "no constraint was learned"
    limit = identified_velocity_limit(plant, controller, parameters)
    second, _ = fmpy_master.run(
        plant, controller, dict(parameters, velocityLimit=limit), 8,
        controller_arrays={"initialLearnedOffset": learned["trialLearnedOffset"],
                           "initialConstraintProfile": learned["trialConstraint"]})
    # every column but time and trial (the second session counts from 0 again)
    tail = whole[8 * SAMPLES:]
    assert len(second) == len(tail)
    for a, b in zip(second, tail):
        assert a[2:] == b[2:], (a, b)
    # and without the carried arrays the second session starts over (the check can fail)
    fresh, _ = fmpy_master.run(plant, controller, parameters, 1)
    assert fresh[:SAMPLES] != [r for r in second[:SAMPLES]]


def identified_velocity_limit(plant_path, controller_path, parameters):
    """identifiedVelocityLimit after one trial (trial 0 identifies it)."""
    plant = fmpy_master.Component(plant_path, "plant")
    controller = fmpy_master.Component(controller_path, "controller")
    plant.start({})
    controller.start(dict(parameters))
    c, p = controller.vr, plant.vr
    for n in range(SAMPLES):
        t = n * 0.05
        y = plant.slave.getReal([p["position"], p["velocity"]])
        controller.slave.setReal([c["position"], c["velocity"]], y)
        u = controller.slave.getReal([c["stimulation"]])
        plant.slave.setReal([p["stimulation"]], u)
        plant.slave.setBoolean([p["reset"]], controller.slave.getBoolean([c["resetPlant"]]))
        controller.slave.doStep(t, 0.05)
        plant.slave.doStep(t, 0.05)
    limit = controller.slave.getReal([c["identifiedVelocityLimit"]])[0]
    plant.close()
    controller.close()
    assert limit > 0
    return limit


def instantiate(path, name, messages):
    description = read_model_description(path)
    directory = extract(path)
    slave = FMU3Slave(guid=description.guid, unzipDirectory=directory,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)

    def log(environment, status, category, message):
        messages.append(message.decode())

    slave.instantiate(logMessage=log)
    vr = {v.name: v.valueReference for v in description.modelVariables}
    return slave, vr, directory


def test_fmu_state_serialized_and_restored_continues_identically():
    messages = []
    controller, c, directory = instantiate(fmu3("FesController"), "controller", messages)
    controller.enterInitializationMode(startTime=0.0)
    controller.exitInitializationMode()
    inputs = [(0.001 * k, 0.01) for k in range(3 * SAMPLES)]

    def steps(slave, start, stop):
        out = []
        for n in range(start, stop):
            slave.setFloat64([c["position"], c["velocity"]], list(inputs[n]))
            out.append(tuple(slave.getFloat64([c["stimulation"], c["learnedOffset"]])))
            slave.doStep(n * 0.05, 0.05)
        return out

    steps(controller, 0, SAMPLES + 7)
    state = controller.getFMUState()
    serialized = controller.serializeFMUState(state)
    expected = steps(controller, SAMPLES + 7, 3 * SAMPLES)
    offset_before = controller.getFloat64([c["trialLearnedOffset"]], SAMPLES)
    # the same instance, restored
    controller.setFMUState(state)
    assert steps(controller, SAMPLES + 7, 3 * SAMPLES) == expected
    controller.freeFMUState(state)
    # a new instance, from the bytes
    other, _, other_directory = instantiate(fmu3("FesController"), "other", messages)
    restored = other.deserializeFMUState(serialized)
    other.setFMUState(restored)
    assert steps(other, SAMPLES + 7, 3 * SAMPLES) == expected
    assert other.getFloat64([c["trialLearnedOffset"]], SAMPLES) == offset_before
    for slave, d in [(controller, directory), (other, other_directory)]:
        slave.terminate()
        slave.freeInstance()
        shutil.rmtree(d, ignore_errors=True)


def test_do_step_reports_its_outcome_truthfully():
    messages = []
    controller, c, directory = instantiate(fmu3("FesController"), "controller", messages)
    controller.enterInitializationMode(startTime=0.0)
    controller.exitInitializationMode()
    # (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
    assert controller.doStep(0.0, 0.05) == (False, False, False, 0.05)
    assert controller.doStep(0.05, 0.05) == (False, False, False, 0.1)
    # a step from the wrong point is an error, named
    with pytest.raises(Exception):
        controller.doStep(0.3, 0.05)
    assert any("expected currentCommunicationPoint = 0.1" in m for m in messages), messages
    controller.freeInstance()
    shutil.rmtree(directory, ignore_errors=True)


def test_array_counts_structural_parameter_and_configuration_mode():
    messages = []
    controller, c, directory = instantiate(fmu3("FesController"), "controller", messages)
    # a structural parameter outside Configuration Mode is refused by name
    with pytest.raises(Exception):
        controller.setUInt64([c["samplesPerTrial"]], [101])
    assert any("samplesPerTrial is a structural parameter" in m for m in messages), messages
    controller.reset()
    controller.enterConfigurationMode()
    controller.setUInt64([c["samplesPerTrial"]], [101])
    controller.exitConfigurationMode()
    controller.enterInitializationMode(startTime=0.0)
    controller.setFloat64([c["trialDuration"]], [5.0])
    # an array of the wrong length is refused, and the message gives both counts
    messages.clear()
    with pytest.raises(Exception):
        controller.setFloat64([c["initialLearnedOffset"]], [0.0] * 201)
    assert any("take 101 values but nValues is 201" in m for m in messages), messages
    controller.reset()
    controller.enterConfigurationMode()
    controller.setUInt64([c["samplesPerTrial"]], [101])
    controller.exitConfigurationMode()
    controller.enterInitializationMode(startTime=0.0)
    controller.setFloat64([c["trialDuration"]], [5.0])
    controller.setFloat64([c["initialLearnedOffset"]], [0.001] * 101)
    controller.exitInitializationMode()
    assert controller.getFloat64([c["trialLearnedOffset"]], 101) == [0.001] * 101
    # mode 2 learns: U_0 applies from the first sample
    assert controller.getFloat64([c["learnedOffset"]]) == [0.001]
    # samplesPerTrial that disagrees with trialDuration / communicationStep is named
    controller.reset()
    messages.clear()
    controller.enterConfigurationMode()
    controller.setUInt64([c["samplesPerTrial"]], [101])
    controller.exitConfigurationMode()
    controller.enterInitializationMode(startTime=0.0)
    with pytest.raises(Exception):
        controller.exitInitializationMode()
    assert any("samplesPerTrial = 101" in m and "give 201 samples" in m for m in messages), messages
    controller.freeInstance()
    shutil.rmtree(directory, ignore_errors=True)


def test_stimulation_stays_bounded_whatever_the_fmi3_inputs():
    messages = []
    controller, c, directory = instantiate(fmu3("FesController"), "controller", messages)
    controller.enterInitializationMode(startTime=0.0)
    controller.exitInitializationMode()
    for n, y in enumerate([1e300, -1e300, 5.0, -5.0, 1e-300]):
        controller.setFloat64([c["position"]], [y])
        s = controller.getFloat64([c["stimulation"]])[0]
        assert abs(s) <= 5.0
        controller.doStep(n * 0.05, 0.05)
    with pytest.raises(Exception):
        controller.setFloat64([c["position"]], [float("nan")])
    controller.freeInstance()
    shutil.rmtree(directory, ignore_errors=True)


def test_ecos_runs_the_fmi3_fmus_as_it_runs_the_fmi2_ones(plant_fmu, controller_fmu, tmp_path):
    """ecos (fmi4c inside) reads FMI 3.0: the same series as with the FMI 2.0 FMUs."""
    script = ROOT / "tests" / "python" / "external_masters.py"
    outputs = {}
    for version, (plant, controller) in {"2": (plant_fmu, controller_fmu),
                                         "3": (fmu3("FesPlant"), fmu3("FesController"))}.items():
        out = tmp_path / f"ecos{version}.csv"
        subprocess.run([sys.executable, str(script), "ecos", plant, controller, str(out), "16",
                        "mode=2", "feedthrough=1"], check=True, capture_output=True, text=True, timeout=600)
        outputs[version] = out.read_text()
    assert outputs["2"].count("\n") == 16 * SAMPLES + 1
    assert outputs["3"] == outputs["2"]


def test_fes_ilc_runs_the_fmi3_controller_beside_the_fmi2_plant(fes_ilc, plant_fmu, tmp_path):
    """The paper's system with the controller's FMI 3.0 archive and the plant's FMI 2.0
    one, in TOML and exported to SSP: the series of the all-FMI-2.0 system, to the bit;
    and an element of the learned-offset array recorded beside the scalar it holds."""
    paper = (ROOT / "orchestrator" / "systems" / "paper.toml").read_text()
    fmi2 = paper.replace("../../target/fmu/FesPlant.fmu", plant_fmu).replace(
        "../../target/fmu/FesController.fmu", str(ROOT / "target" / "fmu" / "FesController.fmu"))
    mixed = fmi2.replace(str(ROOT / "target" / "fmu" / "FesController.fmu"), fmu3("FesController"))
    assert mixed != fmi2
    recorded = '"controller.trial",'
    mixed_with_array = mixed.replace(recorded, recorded + ' "controller.trialLearnedOffset[101]",', 1)
    (tmp_path / "fmi2.toml").write_text(fmi2)
    (tmp_path / "mixed.toml").write_text(mixed)
    (tmp_path / "array.toml").write_text(mixed_with_array)
    run = lambda system, out: subprocess.run([fes_ilc, "-q", "run", str(tmp_path / system), "--out", str(tmp_path / out)],
                                             check=True, capture_output=True, text=True)
    run("fmi2.toml", "fmi2")
    run("mixed.toml", "mixed")
    reference = (tmp_path / "fmi2" / "signals.csv").read_text()
    assert (tmp_path / "mixed" / "signals.csv").read_text() == reference
    subprocess.run([fes_ilc, "-q", "ssp", "export", str(tmp_path / "mixed.toml"), "--out", str(tmp_path / "mixed.ssp")],
                   check=True, capture_output=True, text=True)
    run("mixed.ssp", "ssp")
    assert (tmp_path / "ssp" / "signals.csv").read_text() == reference
    run("array.toml", "array")
    lines = (tmp_path / "array" / "signals.csv").read_text().splitlines()
    header = [h.strip('"') for h in lines[0].split(",")]
    rows = [[float(x) for x in line.split(",")] for line in lines[1:]]
    element, scalar, trial = (header.index("controller.trialLearnedOffset[101]"),
                              header.index("controller.learnedOffset"), header.index("controller.trial"))
    # sample 100 of each trial: the scalar U_k(100) is element 101 of the trial's array
    checked = 0
    for k in range(16):
        row = rows[k * SAMPLES + 100]
        assert row[trial] == k
        assert row[element] == row[scalar], (k, row[element], row[scalar])
        checked += abs(row[scalar]) > 0
    assert checked >= 14, "the learned offset stayed 0"
