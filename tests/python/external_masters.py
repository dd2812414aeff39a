"""Run the two FMUs in other tools' co-simulation masters, libcosim (libcosimpy) and
ecos (ecospy), connected as the README says, and write one CSV of the series.

    python external_masters.py {libcosim|ecos} PLANT.fmu CONTROLLER.fmu OUT.csv trials name=value plant.name=value ...
    python external_masters.py {libcosim-ssp|fmpy-ssp} SYSTEM.ssp OUT.csv trials
    python external_masters.py libcosim-ssp-signals SYSTEM.ssp OUT.csv steps fmu.variable:Real|Boolean:vr ...

The -ssp forms open an SSP 1.0 archive written by `fes-ilc paper` / `fes-ilc ssp export`
with the tool's own SSP reader (libcosim: CosimExecution.from_ssp_file, which takes the
step from the archive's OSP annotation; fmpy: simulate_ssp, which reads neither the step,
the stop time nor the parameter bindings, so they are passed to it as its API asks).

Each master runs in its own process (this script), so that a native failure cannot take
the test process with it, and so that its log can be searched for FMU errors: both
masters are run at their debug log level, where they print every message the FMUs log
(ecos otherwise ignores a failed fmi2DoStep and carries on silently).

The CSV has one row per communication point t_k = k h, k = 0 .. trials x 201 - 1, with
the sample index `k` (computed by rounding t / h, never by counting rows), the plant's
position at t_k, the stimulation the plant received over [t_k, t_k + h], the
controller's reference and trial at t_k.
"""

import csv
import ctypes
import glob
import os
import sys

STEP = 0.05
SAMPLES_PER_TRIAL = 201  # t = 0, h, ..., 10 s: the last one is the reset step

# value references of the two FMUs (modelDescription/*.xml)
PLANT = {"stimulation": 0, "position": 1, "velocity": 2, "reset": 0}
CONTROLLER = {"position": 0, "velocity": 1, "stimulation": 10, "reference": 12, "trial": 16, "resetPlant": 17}
CONTROLLER_PARAMETERS = {
    "mode": ("integer", 100),
    "L": ("real", 105),
    "communicationStep": ("real", 115),
    "feedthrough": ("integer", 121),
    "linearisation": ("boolean", 127),
}
PLANT_PARAMETERS = {
    "muscleModel": ("integer", 60),
    "fatigue": ("boolean", 61),
}
PARAMETERS = {"controller": CONTROLLER_PARAMETERS, "plant": PLANT_PARAMETERS}


def parse_settings(pairs):
    """name=value (a controller parameter) or plant.name=value, into
    {(fmu, name): value} typed as the FMU declares it."""
    settings = {}
    for pair in pairs:
        name, value = pair.split("=", 1)
        fmu, name = name.split(".", 1) if "." in name else ("controller", name)
        kind, _ = PARAMETERS[fmu][name]
        if kind == "integer":
            settings[(fmu, name)] = int(value)
        elif kind == "boolean":
            settings[(fmu, name)] = value.lower() in ("1", "true")
        else:
            settings[(fmu, name)] = float(value)
    return settings


def run_libcosim(plant_fmu, controller_fmu, trials, settings):
    from libcosimpy.CosimEnums import CosimVariableType  # noqa: F401
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.DEBUG)
    step_ns = int(round(STEP * 1e9))
    execution = CosimExecution.from_step_size(step_size=step_ns)
    plant = execution.add_local_slave(CosimLocalSlave(fmu_path=plant_fmu, instance_name="plant"))
    controller = execution.add_local_slave(CosimLocalSlave(fmu_path=controller_fmu, instance_name="controller"))
    assert plant >= 0 and controller >= 0, "libcosim refused an FMU"
    connected = [
        execution.connect_real_variables(plant, PLANT["position"], controller, CONTROLLER["position"]),
        execution.connect_real_variables(plant, PLANT["velocity"], controller, CONTROLLER["velocity"]),
        execution.connect_real_variables(controller, CONTROLLER["stimulation"], plant, PLANT["stimulation"]),
        execution.connect_boolean_variables(controller, CONTROLLER["resetPlant"], plant, PLANT["reset"]),
    ]
    assert all(c == 0 for c in connected), f"libcosim refused a connection: {connected}"
    slaves = {"plant": plant, "controller": controller}
    for (fmu, name), value in settings.items():
        kind, vr = PARAMETERS[fmu][name]
        setter = {"integer": execution.integer_initial_value, "boolean": execution.boolean_initial_value,
                  "real": execution.real_initial_value}[kind]
        ok = setter(slaves[fmu], vr, value)
        assert ok, f"libcosim refused {fmu}.{name} = {value}"
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    # libcosim's last-value observer samples after each step, before the exchange: the
    # plant's input then still holds the stimulation it received over that step, and the
    # outputs are those at the step's end. Row k takes the outputs at t_k from step k and
    # the received stimulation from step k + 1. At t_0 nothing has been observed yet: the
    # plant is at rest (position 0) and the controller's start values are used.
    return observe_libcosim(execution, observer, plant, controller, trials * SAMPLES_PER_TRIAL, step_ns)


def ecos_simulation(plant_fmu, controller_fmu, settings, log_level):
    """The pair in ecos, connected as the README says, with `settings` as the
    parameter set "initialValues"."""
    # ecospy's native library needs the tbb wheel's libtbb.so.12 loaded globally first
    candidates = glob.glob(os.path.join(sys.prefix, "lib", "libtbb.so.12*"))
    assert candidates, f"libtbb.so.12 not found under {sys.prefix}/lib (pip package tbb)"
    ctypes.CDLL(sorted(candidates)[0], mode=ctypes.RTLD_GLOBAL)
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure
    from ecospy.lib import EcosLib

    EcosLib.set_log_level(log_level)
    structure = EcosSimulationStructure()
    structure.add_model("plant", plant_fmu)
    structure.add_model("controller", controller_fmu)
    structure.make_real_connection("plant::position", "controller::position")
    structure.make_real_connection("plant::velocity", "controller::velocity")
    structure.make_real_connection("controller::stimulation", "plant::stimulation")
    structure.make_bool_connection("controller::resetPlant", "plant::reset")
    structure.add_parameter_set("initialValues", {f"{fmu}::{k}": v for (fmu, k), v in settings.items()})
    return EcosSimulation(structure=structure, step_size=STEP)


def run_ecos(plant_fmu, controller_fmu, trials, settings):
    simulation = ecos_simulation(plant_fmu, controller_fmu, settings, "debug")
    from ecospy.EcosSimulation import SimulationListener

    observed = {}

    def sample():
        # ecos accumulates time (10.050000000000008): the sample index is rounded
        k = round(simulation.get_time() / STEP)
        observed[k] = dict(
            position=simulation.get_real("plant::position"),
            # listeners run after ecos's exchange: the plant's input is what it receives
            # over the coming step
            stimulation=simulation.get_real("plant::stimulation"),
            reference=simulation.get_real("controller::reference"),
            trial=simulation.get_integer("controller::trial"),
        )

    class Recorder(SimulationListener):
        def post(self, info):
            sample()

    simulation.add_listener("recorder", Recorder())
    simulation.init(parameter_set="initialValues")
    sample()  # t = 0, after initialisation and the first exchange
    points = trials * SAMPLES_PER_TRIAL
    simulation.step(points - 1)
    simulation.terminate()
    return [dict(k=k, **observed[k]) for k in range(points)]


def observe_libcosim(execution, observer, plant, controller, points, step_ns):
    """Rows k = 0 .. points - 1 of a libcosim run, as described above run_libcosim."""
    observed = {}
    for n in range(1, points + 1):
        assert execution.step(1), f"libcosim: step {n} failed"
        ns = execution.status().current_time
        k = round(ns / step_ns)
        position, received = observer.last_real_values(plant, [PLANT["position"], PLANT["stimulation"]])
        (reference,) = observer.last_real_values(controller, [CONTROLLER["reference"]])
        (trial,) = observer.last_integer_values(controller, [CONTROLLER["trial"]])
        observed.setdefault(k, {}).update(position=position, reference=reference, trial=trial)
        observed.setdefault(k - 1, {})["stimulation"] = received
    observed[0].update(position=0.0, reference=0.0, trial=0)
    return [dict(k=k, **observed[k]) for k in range(points)]


def run_libcosim_ssp(ssp, trials):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.DEBUG)
    # no step given: libcosim must find it in the archive (osp:FixedStepAlgorithm)
    execution = CosimExecution.from_ssp_file(ssp)
    assert execution.num_slaves() == 2, f"libcosim found {execution.num_slaves()} components"
    index = {}
    for info in execution.slave_infos():
        name = info.name.decode() if isinstance(info.name, bytes) else info.name
        index[name] = info.index
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    step_ns = int(round(STEP * 1e9))
    return observe_libcosim(execution, observer, index["plant"], index["controller"],
                            trials * SAMPLES_PER_TRIAL, step_ns)


def run_libcosim_ssp_signals(ssp, steps, signals):
    """Any SSP in libcosim: after each of `steps` steps, the named signals
    (component.variable:Real|Boolean:valueReference), as rows k = 1 .. steps."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.DEBUG)
    execution = CosimExecution.from_ssp_file(ssp)
    index = {}
    for info in execution.slave_infos():
        index[info.name.decode() if isinstance(info.name, bytes) else info.name] = info.index
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    parsed = []
    for signal in signals:
        name, kind, vr = signal.split(":")
        component, _ = name.split(".", 1)
        parsed.append((name, index[component], kind, int(vr)))
    rows = []
    for n in range(1, steps + 1):
        assert execution.step(1), f"libcosim: step {n} failed"
        row = {"k": n}
        for name, slave, kind, vr in parsed:
            get = observer.last_real_values if kind == "Real" else observer.last_boolean_values
            (value,) = get(slave, [vr])
            row[name] = float(value)
        rows.append(row)
    return rows


def run_fmpy_ssp(ssp, trials):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, find_components, read_ssd

    # fmpy reads (and schema-validates) the bindings but simulate_ssp applies only the
    # parameter_set it is given, with names component.variable
    description = read_ssd(ssp)
    parameters = ParameterSet(name="bindings")
    for component in find_components(description.system):
        for binding in component.parameterBindings:
            for parameter_set in binding.parameterValues:
                for p in parameter_set.parameters:
                    p.name = f"{component.name}.{binding.prefix or ''}{p.name}"
                    parameters.parameters.append(p)
    assert parameters.parameters, "the archive binds no parameters"
    points = trials * SAMPLES_PER_TRIAL
    # fmpy accumulates time and steps while t < stop: a stop half a step after the last
    # step's start gives points - 1 steps whatever the rounding
    result = simulate_ssp(ssp, stop_time=(points - 1.5) * STEP, step_size=STEP, parameter_set=parameters)
    assert len(result) == points - 1, f"fmpy took {len(result)} steps, expected {points - 1}"
    # fmpy's row i holds the values after step i + 1 (at t_{i+1}) under the time t_i,
    # with every connector's value after the exchange: the plant's input there is the
    # stimulation it receives over the next step, [t_{i+1}, t_{i+2}]. At t_0 the plant
    # is at rest and every connector starts at 0 (fmpy's initial value).
    rows = [dict(k=0, position=0.0, reference=0.0, trial=0, stimulation=0.0)]
    for i, row in enumerate(result):
        rows.append(dict(k=i + 1, position=float(row["plant.position"]), reference=float(row["controller.reference"]),
                         trial=int(row["controller.trial"]), stimulation=float(row["plant.stimulation"])))
    return rows


def bench_ecos(plant_fmu, controller_fmu, trials):
    """Seconds per co-simulation step of ecos on the pair (P-ILC L = 0.1, no listener,
    the log quiet), for fes-ilc bench."""
    import time

    simulation = ecos_simulation(plant_fmu, controller_fmu, {("controller", "mode"): 1, ("controller", "L"): 0.1}, "warn")
    simulation.init(parameter_set="initialValues")
    steps = trials * SAMPLES_PER_TRIAL
    started = time.perf_counter()
    simulation.step(steps)
    elapsed = time.perf_counter() - started
    simulation.terminate()
    return elapsed / steps


def main():
    master = sys.argv[1]
    if master == "ecos-bench":
        plant_fmu, controller_fmu, trials = sys.argv[2:5]
        per_step = bench_ecos(os.path.abspath(plant_fmu), os.path.abspath(controller_fmu), int(trials))
        print(f"per_step_us {per_step * 1e6}", flush=True)
        return
    if master == "libcosim-ssp-signals":
        ssp, out, steps = sys.argv[2:5]
        rows = run_libcosim_ssp_signals(os.path.abspath(ssp), int(steps), sys.argv[5:])
        with open(out, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            for row in rows:
                writer.writerow({key: repr(value) for key, value in row.items()})
        print(f"{master}: wrote {len(rows)} points to {out}", flush=True)
        return
    if master.endswith("-ssp"):
        ssp, out, trials = sys.argv[2:5]
        run = {"libcosim-ssp": run_libcosim_ssp, "fmpy-ssp": run_fmpy_ssp}[master]
        rows = run(os.path.abspath(ssp), int(trials))
    else:
        plant_fmu, controller_fmu, out, trials = sys.argv[2:6]
        settings = parse_settings(sys.argv[6:])
        run = {"libcosim": run_libcosim, "ecos": run_ecos}[master]
        rows = run(os.path.abspath(plant_fmu), os.path.abspath(controller_fmu), int(trials), settings)
    with open(out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["k", "position", "stimulation", "reference", "trial"])
        writer.writeheader()
        for row in rows:
            writer.writerow({key: repr(value) if isinstance(value, float) else value for key, value in row.items()})
    print(f"{master}: wrote {len(rows)} points to {out}", flush=True)


if __name__ == "__main__":
    main()
