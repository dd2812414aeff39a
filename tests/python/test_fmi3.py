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


def test_fes_ilc_configures_the_structural_parameter_of_a_shorter_trial(fes_ilc, plant_fmu, tmp_path):
    """samplesPerTrial = 101 in the system's parameters of the FMI 3.0 controller (a 5 s
    trial): fes-ilc sets it in Configuration Mode, the arrays have 101 elements, and the
    series equals the all-FMI-2.0 system with the same 5 s trial, to the bit, in TOML
    and exported to SSP. Without it the controller refuses the 5 s trial by name."""
    paper = (ROOT / "orchestrator" / "systems" / "paper.toml").read_text()
    paper = paper.replace("trial_duration = 10.0", "trial_duration = 5.0").replace(
        "trialDuration = 10.0", "trialDuration = 5.0")
    assert paper.count("5.0") >= 2
    fmi2 = paper.replace("../../target/fmu/FesPlant.fmu", plant_fmu).replace(
        "../../target/fmu/FesController.fmu", str(ROOT / "target" / "fmu" / "FesController.fmu"))
    unconfigured = fmi2.replace(str(ROOT / "target" / "fmu" / "FesController.fmu"), fmu3("FesController"))
    configured = unconfigured.replace("trialDuration = 5.0", "trialDuration = 5.0, samplesPerTrial = 101")
    recorded = '"controller.trial",'
    with_array = configured.replace(recorded, recorded + ' "controller.trialLearnedOffset[101]",', 1)
    beyond = configured.replace(recorded, recorded + ' "controller.trialLearnedOffset[102]",', 1)
    for name, text in dict(fmi2=fmi2, unconfigured=unconfigured, configured=configured,
                           with_array=with_array, beyond=beyond).items():
        (tmp_path / f"{name}.toml").write_text(text)

    def run(system, out):
        return subprocess.run([fes_ilc, "-q", "run", str(tmp_path / system), "--out", str(tmp_path / out)],
                              capture_output=True, text=True)

    assert run("fmi2.toml", "fmi2").returncode == 0
    reference = (tmp_path / "fmi2" / "signals.csv").read_text()
    assert reference.count("\n") == 1 + 16 * 101 + 1  # header, 16 trials, the last point
    done = run("configured.toml", "configured")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "configured" / "signals.csv").read_text() == reference
    subprocess.run([fes_ilc, "-q", "ssp", "export", str(tmp_path / "configured.toml"), "--out",
                    str(tmp_path / "configured.ssp")], check=True, capture_output=True, text=True)
    done = run("configured.ssp", "ssp")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "ssp" / "signals.csv").read_text() == reference
    # the last element of the resized array is U_k at the trial's last sample
    assert run("with_array.toml", "with_array").returncode == 0
    lines = (tmp_path / "with_array" / "signals.csv").read_text().splitlines()
    header = [h.strip('"') for h in lines[0].split(",")]
    rows = [[float(x) for x in line.split(",")] for line in lines[1:]]
    element, scalar = header.index("controller.trialLearnedOffset[101]"), header.index("controller.learnedOffset")
    assert all(rows[k * 101 + 100][element] == rows[k * 101 + 100][scalar] for k in range(16))
    assert sum(abs(rows[k * 101 + 100][scalar]) > 0 for k in range(16)) >= 14
    # element 102 does not exist in the configured FMU: refused before running, by name
    refused = run("beyond.toml", "beyond")
    assert refused.returncode == 2 and "trialLearnedOffset[102]" in refused.stderr, refused.stderr
    # without the structural parameter the controller sizes its arrays by the 5 s trial
    # (101 samples), not by the description's 201: the scalars run as before, but an
    # array read with the description's size is refused, giving both counts
    assert run("unconfigured.toml", "unconfigured").returncode == 0
    assert (tmp_path / "unconfigured" / "signals.csv").read_text() == reference
    (tmp_path / "unconfigured_array.toml").write_text(
        unconfigured.replace(recorded, recorded + ' "controller.trialLearnedOffset[101]",', 1))
    refused = run("unconfigured_array.toml", "unconfigured_array")
    assert refused.returncode != 0 and "101 values but nValues is 201" in refused.stderr, refused.stderr
    # a structural parameter is not an override (it sizes what the system names)
    refused = subprocess.run([fes_ilc, "-q", "ssp", "export", str(tmp_path / "configured.toml"), "--out",
                              str(tmp_path / "set.ssp"), "--set", "controller.samplesPerTrial=201"],
                             capture_output=True, text=True)
    assert refused.returncode == 2 and "structural parameter" in refused.stderr, refused.stderr


def test_fes_ilc_simulate_configures_the_structural_parameter_as_a_configuration_mode_loop(fes_ilc, tmp_path):
    """`fes-ilc simulate --set samplesPerTrial=101 --set trialDuration=5` against the same
    run written with fmpy's FMU3Slave through Configuration Mode (fmpy's simulate_fmu
    sets structural parameters outside it, which FMI 3.0 does not allow): every output,
    the 101 elements of both arrays included, equal within 1e-9 (expected: identical)."""
    path = fmu3("FesController")
    out = tmp_path / "ours.csv"
    subprocess.run([fes_ilc, "-q", "simulate", path, "--start", "0", "--stop", "12", "--step", "0.05",
                    "--set", "samplesPerTrial=101", "--set", "trialDuration=5", "--set", "mode=2",
                    "--out", str(out)], check=True)
    lines = out.read_text().splitlines()
    header = [h.strip('"') for h in lines[0].split(",")]
    ours = [[float(x) for x in line.split(",")] for line in lines[1:]]
    assert "trialLearnedOffset[101]" in header and "trialLearnedOffset[102]" not in header
    assert len(ours) == 241
    # a value that is no UInt64 is refused naming the parameter and its type
    refused = subprocess.run([fes_ilc, "-q", "simulate", path, "--set", "samplesPerTrial=1.5",
                              "--out", str(tmp_path / "bad.csv")], capture_output=True, text=True)
    assert refused.returncode == 2 and "samplesPerTrial = 1.5: expected a UInt64 value" in refused.stderr, \
        refused.stderr
    assert not (tmp_path / "bad.csv").exists()

    messages = []
    controller, c, directory = instantiate(path, "controller", messages)
    description = read_model_description(path)
    outputs = [v for v in description.modelVariables if v.causality == "output" and v.type != "String"]
    controller.enterConfigurationMode()
    controller.setUInt64([c["samplesPerTrial"]], [101])
    controller.exitConfigurationMode()
    controller.enterInitializationMode(startTime=0.0, stopTime=12.0)
    controller.setFloat64([c["trialDuration"]], [5.0])
    controller.setInt32([c["mode"]], [2])
    controller.exitInitializationMode()

    def sample(t):
        row = {"time": t}
        for v in outputs:
            if v.dimensions:
                values = controller.getFloat64([v.valueReference], 101)
                row.update({f"{v.name}[{i + 1}]": x for i, x in enumerate(values)})
            elif v.type == "Float64":
                row[v.name] = controller.getFloat64([v.valueReference])[0]
            elif v.type == "Boolean":
                row[v.name] = float(controller.getBoolean([v.valueReference])[0])
            else:
                row[v.name] = float(getattr(controller, f"get{v.type}")([v.valueReference])[0])
        return row

    expected = [sample(0.0)]
    for n in range(240):
        controller.doStep(n * 0.05, 0.05)
        expected.append(sample((n + 1) * 0.05))
    controller.terminate()
    controller.freeInstance()
    shutil.rmtree(directory, ignore_errors=True)
    assert set(header) == set(expected[0])
    worst = max(abs(row[i] - e[name]) for row, e in zip(ours, expected) for i, name in enumerate(header))
    assert worst <= 1e-9, worst
    # the arrays acted: the learned offset of the second trial is not zero
    assert max(abs(e[f"trialLearnedOffset[{i}]"]) for e in expected[110:] for i in range(1, 102)) > 1e-4


VIRTUAL_PATIENT = dict(positionNoise=0.0005, velocityNoise=0.005, noiseSeed=11, effortTorque=0.03,
                       disturbanceTorque=0.005, K_B2=4.2)


def test_a_noisy_virtual_patient_is_the_same_series_in_both_fmi_versions(plant_fmu, controller_fmu):
    """The seeded noise, effort and disturbance of FesPlant: the FMI 3.0 archive gives
    the FMI 2.0 one's series sample by sample, and the series is not the quiet one."""
    parameters = dict(mode=1, L=0.1)
    reference, _ = fmpy_master.run(plant_fmu, controller_fmu, parameters, 3, plant_parameters=VIRTUAL_PATIENT)
    rows, _ = fmpy_master.run(fmu3("FesPlant"), fmu3("FesController"), parameters, 3,
                              plant_parameters=VIRTUAL_PATIENT)
    assert rows == reference
    quiet, _ = fmpy_master.run(plant_fmu, controller_fmu, parameters, 3, plant_parameters=dict(K_B2=4.2))
    # the measured position (column 4) differs from the quiet run's from the first point on
    assert rows[1][4] != quiet[1][4]
    other, _ = fmpy_master.run(plant_fmu, controller_fmu, parameters, 3,
                               plant_parameters=dict(VIRTUAL_PATIENT, noiseSeed=12))
    assert other[1][4] != rows[1][4]


def test_a_virtual_patients_state_restored_repeats_its_random_numbers():
    messages = []
    plant, p, directory = instantiate(fmu3("FesPlant"), "plant", messages)
    plant.enterInitializationMode(startTime=0.0)
    for name, value in VIRTUAL_PATIENT.items():
        if name == "noiseSeed":
            plant.setInt32([p[name]], [value])
        else:
            plant.setFloat64([p[name]], [value])
    plant.exitInitializationMode()

    def steps(start, stop):
        out = []
        for n in range(start, stop):
            plant.setFloat64([p["stimulation"]], [0.3 + 0.1 * (n % 7)])
            plant.doStep(n * 0.05, 0.05)
            out.append(tuple(plant.getFloat64([p["position"], p["velocity"], p["truePosition"], p["patientTorque"]])))
        return out

    steps(0, 150)
    state = plant.getFMUState()
    serialized = plant.serializeFMUState(state)
    expected = steps(150, 400)
    plant.setFMUState(state)
    assert steps(150, 400) == expected
    plant.setFMUState(plant.deserializeFMUState(serialized))
    assert steps(150, 400) == expected
    # the noise is there: measured and true positions differ
    assert any(abs(a[0] - a[2]) > 1e-5 for a in expected)
    plant.terminate()
    plant.freeInstance()
    shutil.rmtree(directory, ignore_errors=True)
