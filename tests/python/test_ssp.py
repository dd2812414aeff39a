"""SSP 1.0 archives between fes-ilc and other tools.

- The paper.ssp that `fes-ilc paper` writes validates against the SSP 1.0 schema that
  fmpy ships, and runs in fmpy's SSP simulator (simulate_ssp) and in libcosim
  (CosimExecution.from_ssp_file, step from the archive), each giving the series of
  `fes-ilc run paper.ssp` in the tool's (Jacobi) ordering within 1e-9, all 16 trials;
  with the ordering-independent feedthrough (1) they also match Table 3 within 0.0005 m.
- An archive written by hand after the standard's examples, for two pythonfmu FMUs, with
  a nested system, a linear and a Boolean-mapping transformation, an inline parameter
  set and an .ssv bound with a prefix, runs in fes-ilc as fmpy's simulate_ssp runs it
  (fmpy applies neither transformation: the test applies them to fmpy's series by hand).
"""

import csv
import math
import os
import pathlib
import subprocess
import sys
import zipfile

import pytest
from lxml import etree

from test_external_masters import SAMPLE_TOLERANCE, TABLE_TOLERANCE, TRIALS, SAMPLES_PER_TRIAL, rmse_per_trial, max_difference
import python_fmus

HERE = pathlib.Path(__file__).parent
SCHEMA = pathlib.Path(__import__("fmpy.ssp.ssd", fromlist=["ssd"]).__file__).parent / "schema"


def validate(xml_bytes, schema_file):
    schema = etree.XMLSchema(file=str(SCHEMA / schema_file))
    ok = schema.validate(etree.fromstring(xml_bytes))
    return ok, "\n".join(f"line {e.line}: {e.message}" for e in schema.error_log)


def test_paper_ssp_validates_against_the_ssp_1_0_schema(fes_ilc_paper):
    ssp = fes_ilc_paper(0, False) / "paper.ssp"
    with zipfile.ZipFile(ssp) as z:
        names = z.namelist()
        assert "SystemStructure.ssd" in names
        assert {"resources/FesPlant.fmu", "resources/FesController.fmu"} <= set(names)
        ssd = z.read("SystemStructure.ssd")
        ok, log = validate(ssd, "SystemStructureDescription.xsd")
        assert ok, log
        parameter_sets = [n for n in names if n.endswith(".ssv")]
        assert parameter_sets == ["resources/controller.ssv"]
        for name in parameter_sets:
            ok, log = validate(z.read(name), "SystemStructureParameterValues.xsd")
            assert ok, f"{name}: {log}"
    # the check can fail: a System without its required name does not validate
    broken = ssd.replace(b'<ssd:System name="paper">', b"<ssd:System>")
    assert broken != ssd
    ok, log = validate(broken, "SystemStructureDescription.xsd")
    assert not ok and "name" in log
    # fmpy's own reader (which validates too) sees the two components and the bindings
    from fmpy.ssp.ssd import find_components, read_ssd

    components = {c.name: c for c in find_components(read_ssd(str(ssp)).system)}
    assert set(components) == {"plant", "controller"}
    bound = {p.name: p.value for b in components["controller"].parameterBindings for s in b.parameterValues for p in s.parameters}
    assert bound["L"] == "0.1" and bound["mode"] == "1" and bound["feedthrough"] == "0"


def run_tool(tool, ssp, out):
    args = [sys.executable, str(HERE / "external_masters.py"), tool, str(ssp), str(out), str(TRIALS)]
    done = subprocess.run(args, capture_output=True, text=True, timeout=600)
    log = done.stdout + done.stderr
    assert done.returncode == 0, f"{tool} failed ({done.returncode}):\n{log[-3000:]}"
    problems = [line for line in log.splitlines() if any(s in line for s in ("fmi2Error", "fmi2Discard", "fmi2Fatal"))]
    assert not problems, f"{tool}: the FMUs reported problems:\n" + "\n".join(problems[:10])
    # libcosim warns, and carries on, when a parameter of a set cannot be applied
    assert "SSP parameter set" not in log, f"{tool}: a parameter was not applied:\n{log[-3000:]}"
    series = {}
    with open(out) as f:
        for row in csv.DictReader(f):
            series[int(row["k"])] = {key: float(row[key]) for key in ("position", "stimulation", "reference", "trial")}
    return series


def fes_ilc_run(fes_ilc, ssp, out, jacobi):
    args = [fes_ilc, "-q", "run", str(ssp), "--out", str(out)] + (["--jacobi"] if jacobi else [])
    subprocess.run(args, check=True, capture_output=True, text=True)
    series = {}
    with open(out / "signals.csv") as f:
        for row in csv.DictReader(f):
            k = round(float(row["time"]) / 0.05)
            series[k] = {"position": float(row["plant.position"]), "stimulation": float(row["controller.stimulation"]),
                         "reference": float(row["controller.reference"]), "trial": float(row["controller.trial"])}
    # the last point, after the last trial's reset step, is outside the 16 trials
    return {k: v for k, v in series.items() if k < TRIALS * SAMPLES_PER_TRIAL}


@pytest.mark.parametrize("tool", ["fmpy-ssp", "libcosim-ssp"])
@pytest.mark.parametrize("feedthrough", [0, 1])
def test_paper_ssp_runs_in_other_tools_as_in_fes_ilc(tool, feedthrough, fes_ilc, fes_ilc_paper, paper_tables, tmp_path):
    ssp = fes_ilc_paper(feedthrough, False) / "paper.ssp"
    theirs = run_tool(tool, ssp, tmp_path / "theirs.csv")
    assert len(theirs) == TRIALS * SAMPLES_PER_TRIAL
    assert all(theirs[k]["trial"] == k // SAMPLES_PER_TRIAL for k in theirs), f"{tool}: trials did not advance"
    orderings = [True, False] if feedthrough == 1 else [True]
    for jacobi in orderings:
        ours = fes_ilc_run(fes_ilc, ssp, tmp_path / f"ours_{jacobi}", jacobi)
        for key in ("position", "stimulation", "reference", "trial"):
            d = max_difference(ours, theirs, key)
            print(f"{tool}, feedthrough {feedthrough}, vs fes-ilc run paper.ssp {'--jacobi' if jacobi else ''}: {key} {d:.3g}")
            assert d <= SAMPLE_TOLERANCE, (tool, feedthrough, jacobi, key, d)
    rmse = rmse_per_trial(theirs)
    print(f"{tool}, feedthrough {feedthrough}: RMSE trial 1 {rmse[0]:.4f}, 2 {rmse[1]:.4f}, 8 {rmse[7]:.4f}, 16 {rmse[15]:.4f} m")
    paper = paper_tables["table3_p_ilc"]["rmse"]["0.1"]
    if feedthrough == 1:
        for k, p in enumerate(paper):
            assert abs(rmse[k] - p) <= TABLE_TOLERANCE, f"{tool} trial {k + 1}: {rmse[k]:.5f} vs the paper's {p}"
    else:
        # the direct feedthrough in a Jacobi master is not the paper's loop
        assert rmse[15] > 2 * paper[15]


WAVE = '''
import math
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, Boolean


class Wave(Fmi2Slave):
    """y = amplitude sin(2 t) at the end of each step, and whether it is positive."""

    author = "fes-ilc tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.amplitude = 1.0
        self.y = 0.0
        self.positive = False
        self.register_variable(Real("amplitude", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Boolean("positive", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        self.y = self.amplitude * math.sin(2.0 * (current_time + step_size))
        self.positive = self.y > 0.0
        return True
'''

ACCUMULATOR = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, Boolean


class Accumulator(Fmi2Slave):
    """x += h gain u over each step while `on`."""

    author = "fes-ilc tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.on = False
        self.gain = 1.0
        self.x = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Boolean("on", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if self.on:
            self.x += step_size * self.gain * self.u
        return True
'''

# After the standard's examples: a nested system, transformations on the connections
# into it, an inline parameter set on a component and an .ssv bound with a prefix.
HAND_WRITTEN_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"
    version="1.0" name="by-hand" generationTool="a text editor">
  <ssd:System name="top">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/sub.ssv" prefix="sub."/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="source" source="resources/Wave.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="positive" kind="output"><ssc:Boolean/></ssd:Connector>
          <ssd:Connector name="amplitude" kind="parameter"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="wave">
                <ssv:Parameters>
                  <ssv:Parameter name="amplitude"><ssv:Real value="1.5"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:System name="sub">
        <ssd:Connectors>
          <ssd:Connector name="in" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="enable" kind="input"><ssc:Boolean/></ssd:Connector>
        </ssd:Connectors>
        <ssd:Elements>
          <ssd:Component name="sink" source="resources/Accumulator.fmu">
            <ssd:Connectors>
              <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
              <ssd:Connector name="on" kind="input"><ssc:Boolean/></ssd:Connector>
              <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector>
            </ssd:Connectors>
          </ssd:Component>
        </ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startConnector="in" endElement="sink" endConnector="u"/>
          <ssd:Connection startConnector="enable" endElement="sink" endConnector="on"/>
        </ssd:Connections>
      </ssd:System>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="source" startConnector="y" endElement="sub" endConnector="in">
        <ssc:LinearTransformation factor="2.0" offset="0.5"/>
      </ssd:Connection>
      <ssd:Connection startElement="source" startConnector="positive" endElement="sub" endConnector="enable">
        <ssc:BooleanMappingTransformation>
          <ssc:MapEntry source="true" target="false"/>
          <ssc:MapEntry source="false" target="true"/>
        </ssc:BooleanMappingTransformation>
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="2.0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

SUB_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="sub">
  <ssv:Parameters>
    <ssv:Parameter name="sink.gain"><ssv:Real value="0.75"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""

STEP, STEPS = 0.1, 20


def build_fmus(folder):
    """Wave.fmu and Accumulator.fmu, built with pythonfmu in `folder`."""
    for name, text in [("Wave", WAVE), ("Accumulator", ACCUMULATOR)]:
        python_fmus.build(folder, name, text)
FACTOR, OFFSET, GAIN, AMPLITUDE = 2.0, 0.5, 0.75, 1.5


def test_a_hand_written_ssp_runs_as_fmpy_runs_it(fes_ilc, tmp_path):
    python_fmus.skip_without_shared_libpython()
    build_fmus(tmp_path)
    ssp = tmp_path / "by-hand.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", HAND_WRITTEN_SSD)
        z.writestr("resources/sub.ssv", SUB_SSV)
        z.write(tmp_path / "Wave.fmu", "resources/Wave.fmu")
        z.write(tmp_path / "Accumulator.fmu", "resources/Accumulator.fmu")
    ok, log = validate(HAND_WRITTEN_SSD.encode(), "SystemStructureDescription.xsd")
    assert ok, log

    # fmpy: it reads the nesting but applies neither the bindings (they are passed as
    # its parameter_set, with its names) nor the transformations
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, Parameter

    parameters = ParameterSet(name="all")
    parameters.parameters = [Parameter(name="source.amplitude", type="Real", value=str(AMPLITUDE)),
                             Parameter(name="sub.sink.gain", type="Real", value=str(GAIN))]
    theirs = simulate_ssp(str(ssp), stop_time=(STEPS - 0.5) * STEP, step_size=STEP, parameter_set=parameters)
    assert len(theirs) == STEPS

    environment = python_fmus.host_environment()
    out = tmp_path / "ours"
    done = subprocess.run([fes_ilc, "-q", "run", str(ssp), "--jacobi", "--out", str(out)], env=environment,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with open(out / "signals.csv") as f:
        rows = list(csv.DictReader(f))
    # every output connector is recorded, by its path through the systems
    assert list(rows[0]) == ["time", "source.y", "source.positive", "sub.sink.x"]
    assert len(rows) == STEPS + 1  # the step and stop time came from the archive
    # fmpy's row i holds the values at t_{i+1}: ours at k = i + 1
    for i, row in enumerate(theirs):
        ours = rows[i + 1]
        assert abs(float(ours["source.y"]) - row["source.y"]) <= 1e-12
        assert float(ours["source.positive"]) == float(row["source.positive"])
    # the sink, from fmpy's source series with the two transformations applied by hand:
    # x_k = sum over j < k of h gain (factor y_j + offset) while not positive_j
    # (Jacobi: step j uses the outputs at t_j; y_0 = 0 and positive_0 = false)
    y = [0.0] + [float(r["source.y"]) for r in theirs]
    positive = [False] + [bool(r["source.positive"]) for r in theirs]
    x = 0.0
    for k in range(STEPS + 1):
        assert abs(float(rows[k]["sub.sink.x"]) - x) <= 1e-12, (k, rows[k]["sub.sink.x"], x)
        if not positive[k]:
            x += STEP * GAIN * (FACTOR * y[k] + OFFSET)
    # the parameters were applied: the amplitude (inline) and the gain (prefixed .ssv)
    assert max(abs(float(r["source.y"])) for r in rows) == pytest.approx(AMPLITUDE, rel=0.01)
    # and fmpy, without the transformations, integrates something else
    assert abs(theirs["sub.sink.x"][-1] - float(rows[-1]["sub.sink.x"])) > 0.1


def test_a_flat_hand_written_ssp_with_a_linear_transformation_runs_in_libcosim_as_in_fes_ilc(fes_ilc, tmp_path):
    """libcosim applies ssc:LinearTransformation (through a function of its own), so the
    transformed connection is compared with another tool's run, not only by hand."""
    python_fmus.skip_without_shared_libpython()
    build_fmus(tmp_path)
    # the hand-written system without the nesting (libcosim reads flat systems only)
    # and without the Boolean mapping (libcosim does not read it)
    start = HAND_WRITTEN_SSD.index("      <ssd:System name=\"sub\">")
    end = HAND_WRITTEN_SSD.index("      </ssd:System>") + len("      </ssd:System>\n")
    flat = HAND_WRITTEN_SSD[:start] + """      <ssd:Component name="sink" source="resources/Accumulator.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="on" kind="input"><ssc:Boolean/></ssd:Connector>
          <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding source="resources/sink.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
""" + HAND_WRITTEN_SSD[end:]
    flat = flat.replace('endElement="sub" endConnector="in"', 'endElement="sink" endConnector="u"')
    mapping = flat[flat.index("<ssc:BooleanMappingTransformation>"):flat.index("</ssc:BooleanMappingTransformation>")
                   + len("</ssc:BooleanMappingTransformation>")]
    flat = flat.replace(mapping, "").replace('endElement="sub" endConnector="enable"', 'endElement="sink" endConnector="on"')
    flat = flat.replace('<ssd:ParameterBinding source="resources/sub.ssv" prefix="sub."/>', '')
    flat = flat.replace("    <ssd:ParameterBindings>\n      \n    </ssd:ParameterBindings>\n", "")
    ok, log = validate(flat.encode(), "SystemStructureDescription.xsd")
    assert ok, log + flat
    ssp = tmp_path / "flat.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", flat)
        z.writestr("resources/sink.ssv", SUB_SSV.replace("sink.gain", "gain"))
        z.write(tmp_path / "Wave.fmu", "resources/Wave.fmu")
        z.write(tmp_path / "Accumulator.fmu", "resources/Accumulator.fmu")
    from fmpy import read_model_description

    signals = []
    for component, fmu, variables in [("source", "Wave", ["y", "positive"]), ("sink", "Accumulator", ["u", "x"])]:
        described = {v.name: v for v in read_model_description(str(tmp_path / f"{fmu}.fmu")).modelVariables}
        signals += [f"{component}.{v}:{described[v].type}:{described[v].valueReference}" for v in variables]
    done = subprocess.run([sys.executable, str(HERE / "external_masters.py"), "libcosim-ssp-signals", str(ssp),
                           str(tmp_path / "libcosim.csv"), str(STEPS)] + signals,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert "SSP parameter set" not in done.stdout + done.stderr, "libcosim did not apply a parameter"
    with open(tmp_path / "libcosim.csv") as f:
        theirs = {int(r["k"]): r for r in csv.DictReader(f)}
    environment = python_fmus.host_environment()
    out = tmp_path / "ours"
    done = subprocess.run([fes_ilc, "-q", "run", str(ssp), "--jacobi", "--out", str(out)], env=environment,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with open(out / "signals.csv") as f:
        ours = list(csv.DictReader(f))
    assert len(ours) == STEPS + 1 and len(theirs) == STEPS
    # libcosim observes after each step, before its exchange: the outputs at t_k and the
    # input the sink received over the step that ended there, [t_{k-1}, t_k]
    for k in range(1, STEPS + 1):
        for name in ("source.y", "source.positive", "sink.x"):
            assert abs(float(ours[k][name]) - float(theirs[k][name])) <= 1e-12, (k, name, ours[k][name], theirs[k][name])
        received = FACTOR * float(ours[k - 1]["source.y"]) + OFFSET
        assert abs(float(theirs[k]["sink.u"]) - received) <= 1e-12, (k, theirs[k]["sink.u"], received)
    assert float(ours[-1]["sink.x"]) != 0.0
