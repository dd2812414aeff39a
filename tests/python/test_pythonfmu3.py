"""FMI 3.0 FMUs we did not write, built with pythonfmu3 (another exporter, as pythonfmu is
for FMI 2.0), run by fes-ilc and compared with fmpy:
- `fes-ilc simulate` against fmpy's simulate_fmu (Float64, Int32, Boolean and String
  variables, a Float64 array parameter and a Float64 array output with direct
  feedthrough, an input table), within 1e-9;
- a system mixing it with our FMI 2.0 FesPlant (an array element connected to an FMI
  2.0 input, an FMI 2.0 output to an FMI 3.0 input, array elements recorded and set),
  against the same loop written with fmpy's FMU3Slave and FMU2Slave, within 1e-9;
- a structural parameter set in Configuration Mode (simulate --set, a system's
  parameters in TOML and SSP), the arrays it sizes resized, against fmpy's FMU3Slave
  through Configuration Mode, within 1e-9;
- refusals of what fes-ilc does not run (Model Exchange only, Clocks), by name.
"""

import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import python_fmus

MIXER = '''
import numpy as np
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32, Boolean, String, Dimension


class Mixer(Fmi3Slave):
    """u scaled by three gains (a Float64 array parameter), plus a bias, into an array output at the
    same point (direct feedthrough), an integrated state, a step counter moved by an
    Int32 input while a Boolean input allows it, and a String parameter that doubles
    the gains."""

    author = "fes-ilc tests"
    description = "FMI 3.0 test model built with pythonfmu3"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.u = 0.0
        self.offset = 0
        self.enabled = True
        self.mode = "single"
        self.gains = np.array([1.0, 2.0, 3.0])
        self.x = 0.0
        self.count = 0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
        self.register_variable(Float64("u", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Int32("offset", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete, start=0))
        self.register_variable(Boolean("enabled", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete, start=True))
        self.register_variable(String("mode", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable, start="single"))
        # a setter of its own: pythonfmu3 0.3.4's default reshapes with an argument that
        # numpy 2.4 no longer has
        self.register_variable(Float64("gains", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable,
                                       start=self.gains, dimensions=[Dimension(start="3")],
                                       setter=lambda v: setattr(self, "gains", np.asarray(v, dtype=float))))
        self.bias = 0.0
        self.register_variable(Float64("bias", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable,
                                       start=0.0))
        self.register_variable(Float64("y", causality=Fmi3Causality.output, dimensions=[Dimension(start="3")],
                                       getter=lambda: (self.scale() * (self.gains * self.u + self.bias)).tolist()))
        self.register_variable(Float64("x", causality=Fmi3Causality.output))
        self.register_variable(Int32("count", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(Boolean("high", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete,
                                       getter=lambda: bool(self.x > 0.5)))

    def scale(self):
        return 2.0 if self.mode == "double" else 1.0

    def do_step(self, current_time, step_size):
        self.x += step_size * self.u * self.gains[0] * self.scale()
        if self.enabled:
            self.count += 1 + self.offset
        self.time = current_time + step_size
        return True
'''

TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def mixer(tmp_path_factory):
    python_fmus.skip_without_shared_libpython()
    fmu = python_fmus.build3(tmp_path_factory.mktemp("mixer"), "Mixer", MIXER)
    assert validate_fmu(str(fmu)) == []
    assert read_model_description(str(fmu)).fmiVersion == "3.0"
    return str(fmu)


def read_csv(path):
    text = path.read_text().splitlines()
    header = [h.strip('"') for h in text[0].split(",")]
    return header, np.array([[float(x) for x in line.split(",")] for line in text[1:]])


def test_simulate_matches_fmpy_simulate_fmu(fes_ilc, mixer, tmp_path):
    (tmp_path / "input.csv").write_text(
        "time,u,offset,enabled\n0,0,0,1\n0.5,1,1,1\n1.0,1,1,0\n1.5,-0.5,2,1\n2,0.25,0,1\n")
    signals = np.array([(0, 0, 0, True), (0.5, 1, 1, True), (1.0, 1, 1, False), (1.5, -0.5, 2, True),
                        (2, 0.25, 0, True)],
                       dtype=[("time", float), ("u", float), ("offset", np.int32), ("enabled", np.bool_)])
    expected = simulate_fmu(mixer, start_time=0, stop_time=2, step_size=0.05, output_interval=0.05, input=signals,
                            start_values={"mode": "double", "gains": [1.0, 0.5, -2.0]})
    out = tmp_path / "ours.csv"
    subprocess.run([fes_ilc, "-q", "simulate", mixer, "--start", "0", "--stop", "2", "--step", "0.05",
                    "--set", "mode=double", "--set", "gains=1.0 0.5 -2.0", "--input", str(tmp_path / "input.csv"),
                    "--out", str(out)], check=True, env=python_fmus.host_environment())
    header, ours = read_csv(out)
    # fmpy records the array output as one field of three; fes-ilc as y[1], y[2], y[3]
    assert header == ["time", "y[1]", "y[2]", "y[3]", "x", "count", "high"]
    assert ours.shape[0] == len(expected) == 41
    columns = {"time": expected["time"], "x": expected["x"], "count": expected["count"].astype(float),
               "high": expected["high"].astype(float)}
    for k in range(3):
        columns[f"y[{k + 1}]"] = expected["y"][:, k]
    for i, name in enumerate(header):
        difference = np.max(np.abs(ours[:, i] - columns[name]))
        assert difference <= TOLERANCE, f"{name}: max difference {difference}"
    # the String, the array and both discrete inputs acted (the checks can fail)
    y1, y3 = ours[:, header.index("y[1]")], ours[:, header.index("y[3]")]
    assert np.any(np.abs(y1) > 0.1) and np.allclose(y3, -2.0 * y1)
    assert ours[-1, header.index("count")] > 40
    assert ours[:, header.index("high")].max() == 1.0


def test_info_lists_the_array_once_with_its_fmi3_type(fes_ilc, mixer):
    text = subprocess.run([fes_ilc, "info", mixer], check=True, capture_output=True, text=True,
                          env=python_fmus.host_environment()).stdout
    assert "FMI version     3.0" in text
    assert "instantiationToken" in text
    lines = [l for l in text.splitlines() if l.strip().startswith("gains")]
    assert len(lines) == 1 and "Float64[3]" in lines[0], lines


SYSTEM = """
step = 0.05
stop_time = 3.0
connections = [
    "plant.position -> mixer.u",
    "mixer.y[2] -> plant.stimulation",
]
record = ["plant.position", "plant.velocity", "mixer.y[1]", "mixer.y[2]", "mixer.x", "mixer.count", "mixer.high"]

[[fmu]]
name = "plant"
path = "{plant}"

[[fmu]]
name = "mixer"
path = "{mixer}"
[fmu.parameters]
mode = "double"
bias = 0.05
"gains[2]" = -2.0
"""


def fmpy_loop(plant_path, mixer_path, steps):
    """The same system in fmpy: Gauss-Seidel in dependency order (the plant's outputs
    do not depend on its inputs; the mixer's do)."""
    plant_d, mixer_d = read_model_description(plant_path), read_model_description(mixer_path)
    plant_dir, mixer_dir = extract(plant_path), extract(mixer_path)
    plant = FMU2Slave(guid=plant_d.guid, unzipDirectory=plant_dir,
                      modelIdentifier=plant_d.coSimulation.modelIdentifier, instanceName="plant")
    mixer = FMU3Slave(guid=mixer_d.guid, unzipDirectory=mixer_dir,
                      modelIdentifier=mixer_d.coSimulation.modelIdentifier, instanceName="mixer")
    p = {v.name: v.valueReference for v in plant_d.modelVariables}
    m = {v.name: v.valueReference for v in mixer_d.modelVariables}
    plant.instantiate()
    plant.setupExperiment(startTime=0.0, stopTime=3.0)
    plant.enterInitializationMode()
    mixer.instantiate()
    mixer.setString([m["mode"]], ["double"])
    mixer.setFloat64([m["gains"]], [1.0, -2.0, 3.0])
    mixer.setFloat64([m["bias"]], [0.05])
    mixer.enterInitializationMode(startTime=0.0, stopTime=3.0)
    plant.exitInitializationMode()
    mixer.exitInitializationMode()
    rows = []
    for n in range(steps + 1):
        t = n * 0.05
        position, velocity = plant.getReal([p["position"], p["velocity"]])
        mixer.setFloat64([m["u"]], [position])
        y = mixer.getFloat64([m["y"]], 3)
        plant.setReal([p["stimulation"]], [y[1]])
        x = mixer.getFloat64([m["x"]])[0]
        count = mixer.getInt32([m["count"]])[0]
        high = mixer.getBoolean([m["high"]])[0]
        rows.append([t, position, velocity, y[0], y[1], x, count, float(high)])
        if n < steps:
            plant.doStep(t, 0.05)
            mixer.doStep(t, 0.05)
    plant.terminate()
    plant.freeInstance()
    mixer.terminate()
    mixer.freeInstance()
    shutil.rmtree(plant_dir, ignore_errors=True)
    shutil.rmtree(mixer_dir, ignore_errors=True)
    return np.array(rows)


def test_a_system_of_fmi3_and_fmi2_fmus_equals_the_fmpy_loop(fes_ilc, plant_fmu, mixer, tmp_path):
    system = tmp_path / "mixed.toml"
    system.write_text(SYSTEM.format(plant=plant_fmu, mixer=mixer))
    out = tmp_path / "out"
    subprocess.run([fes_ilc, "-q", "run", str(system), "--out", str(out)], check=True,
                   env=python_fmus.host_environment())
    header, ours = read_csv(out / "signals.csv")
    assert header == ["time", "plant.position", "plant.velocity", "mixer.y[1]", "mixer.y[2]", "mixer.x",
                      "mixer.count", "mixer.high"]
    theirs = fmpy_loop(plant_fmu, mixer, 60)
    assert ours.shape == theirs.shape == (61, 8)
    difference = np.max(np.abs(ours - theirs), axis=0)
    print("largest difference to the fmpy loop per column:", dict(zip(header, difference)))
    assert np.all(difference <= TOLERANCE), dict(zip(header, difference))
    # the loop is closed: the plant moved under the mixer's feedthrough at the same
    # point (stimulation = 2 (gains[2] position + bias), with the element set to -2)
    assert np.max(np.abs(ours[:, 1])) > 1e-4
    assert np.allclose(ours[:, 4], 2 * (-2.0 * ours[:, 1] + 0.05), rtol=0, atol=1e-12)


def rewritten(mixer, tmp_path, name, change):
    """A copy of the Mixer archive with its modelDescription changed by `change`."""
    target = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(mixer) as source, zipfile.ZipFile(target, "w") as out:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = change(data.decode()).encode()
            out.writestr(item, data)
    return str(target)


def test_model_exchange_only_and_clocks_are_refused_by_name(fes_ilc, mixer, tmp_path):
    me = rewritten(mixer, tmp_path, "ModelExchangeOnly",
                   lambda t: t.replace("<CoSimulation ", "<ModelExchange ").replace(
                       ' canHandleVariableCommunicationStepSize="true"', ""))
    clocked = rewritten(mixer, tmp_path, "Clocked", lambda t: t.replace(
        "</ModelVariables>", '<Clock name="tick" valueReference="99" causality="input"/></ModelVariables>'))
    for fmu, words in [(me, "ModelExchange only"), (clocked, "tick is a Clock")]:
        for command in (["info", fmu], ["simulate", fmu, "--stop", "1", "--out", str(tmp_path / "x.csv")]):
            result = subprocess.run([fes_ilc, "-q", *command], capture_output=True, text=True,
                                    env=python_fmus.host_environment())
            assert result.returncode == 2, result.stderr
            assert words in result.stderr, result.stderr
    assert not (tmp_path / "x.csv").exists()


STACK = '''
import numpy as np
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, UInt64, Dimension


class Stack(Fmi3Slave):
    """n weights (a structural parameter sizing a Float64 array parameter and a Float64
    array output): y = weights * u, x integrates the sum of y. Setting n resets the
    weights to 1, 2, ..., n."""

    author = "fes-ilc tests"
    description = "FMI 3.0 test model with a structural parameter, built with pythonfmu3"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.n = 3
        self.u = 0.0
        self.weights = np.array([1.0, 2.0, 3.0])
        self.x = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
        self.register_variable(UInt64("n", causality=Fmi3Causality.structuralParameter, variability=Fmi3Variability.fixed,
                                      start=3, setter=self.resize))
        self.register_variable(Float64("u", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("weights", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable,
                                       start=self.weights, dimensions=[Dimension(valueReference="1")],
                                       setter=lambda v: setattr(self, "weights", np.asarray(v, dtype=float))))
        self.register_variable(Float64("y", causality=Fmi3Causality.output, dimensions=[Dimension(valueReference="1")],
                                       getter=lambda: (self.weights * self.u).tolist()))
        self.register_variable(Float64("x", causality=Fmi3Causality.output))

    def resize(self, n):
        self.n = int(n)
        self.weights = np.arange(1.0, self.n + 1.0)

    def do_step(self, current_time, step_size):
        self.x += step_size * float(np.sum(self.weights * self.u))
        self.time = current_time + step_size
        return True
'''


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    python_fmus.skip_without_shared_libpython()
    fmu = python_fmus.build3(tmp_path_factory.mktemp("stack"), "Stack", STACK)
    assert validate_fmu(str(fmu)) == []
    assert read_model_description(str(fmu)).fmiVersion == "3.0"
    return str(fmu)


def configured_stack_loop(path, n, u, weights, steps, h):
    """The FMU through Configuration Mode with fmpy's FMU3Slave: n, then u (and the
    weights when given), outputs at every point."""
    description = read_model_description(path)
    vr = {v.name: v.valueReference for v in description.modelVariables}
    directory = extract(path)
    slave = FMU3Slave(guid=description.guid, unzipDirectory=directory,
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="stack")
    slave.instantiate()
    slave.enterConfigurationMode()
    slave.setUInt64([vr["n"]], [n])
    slave.exitConfigurationMode()
    slave.enterInitializationMode(startTime=0.0, stopTime=steps * h)
    slave.setFloat64([vr["u"]], [u])
    if weights is not None:
        slave.setFloat64([vr["weights"]], weights)
    slave.exitInitializationMode()
    rows = []
    for k in range(steps + 1):
        rows.append([k * h] + slave.getFloat64([vr["y"]], n) + slave.getFloat64([vr["x"]]))
        if k < steps:
            slave.doStep(k * h, h)
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(directory, ignore_errors=True)
    return np.array(rows)


def test_a_structural_parameter_of_an_fmu_we_did_not_write(fes_ilc, stack, tmp_path):
    """pythonfmu3's Stack with n = 5 (start 3) set in Configuration Mode: `fes-ilc simulate`
    (one weight set by element through its whole array) and a system (TOML, and exported
    to SSP) give y[1..5] and x as the same loop written with fmpy's FMU3Slave, within 1e-9."""
    environment = python_fmus.host_environment()
    out = tmp_path / "simulate.csv"
    subprocess.run([fes_ilc, "-q", "simulate", stack, "--start", "0", "--stop", "1", "--step", "0.1",
                    "--set", "n=5", "--set", "u=0.5", "--set", "weights=1 2 3 4 -5", "--out", str(out)],
                   check=True, env=environment)
    header, ours = read_csv(out)
    assert header == ["time", "y[1]", "y[2]", "y[3]", "y[4]", "y[5]", "x"]
    expected = configured_stack_loop(stack, 5, 0.5, [1.0, 2.0, 3.0, 4.0, -5.0], 10, 0.1)
    assert ours.shape == expected.shape == (11, 7)
    assert np.max(np.abs(ours - expected)) <= TOLERANCE
    assert expected[0, 5] == -2.5 and abs(expected[-1, 6] - 2.5) < 1e-12  # sum(w) u t; the check can fail
    # a system: the weights the FMU gives a resized array stand (nothing set), one element set
    (tmp_path / "stack.toml").write_text(f'''
step = 0.1
stop_time = 1.0
record = ["stack.y[1]", "stack.y[4]", "stack.x"]

[[fmu]]
name = "stack"
path = "{stack}"
parameters = {{ n = 4, u = 0.5, "weights[4]" = 10.0 }}
''')
    for system in ("stack.toml", "stack.ssp"):
        if system.endswith(".ssp"):
            subprocess.run([fes_ilc, "-q", "ssp", "export", str(tmp_path / "stack.toml"), "--out",
                            str(tmp_path / system)], check=True, env=environment)
        folder = tmp_path / (system + ".out")
        subprocess.run([fes_ilc, "-q", "run", str(tmp_path / system), "--out", str(folder)], check=True,
                       env=environment)
        header, ours = read_csv(folder / "signals.csv")
        assert header == ["time", "stack.y[1]", "stack.y[4]", "stack.x"], header
        expected = configured_stack_loop(stack, 4, 0.5, [1.0, 2.0, 3.0, 10.0], 10, 0.1)[:, [0, 1, 4, 5]]
        assert ours.shape == expected.shape == (11, 4)
        assert np.max(np.abs(ours - expected)) <= TOLERANCE, system
    # the description's size (3) would not have element 4: without n the system is refused
    (tmp_path / "unconfigured.toml").write_text(
        (tmp_path / "stack.toml").read_text().replace("n = 4, ", ""))
    refused = subprocess.run([fes_ilc, "-q", "run", str(tmp_path / "unconfigured.toml"), "--out",
                              str(tmp_path / "unconfigured")], capture_output=True, text=True, env=environment)
    assert refused.returncode == 2 and "weights[4]" in refused.stderr, refused.stderr
