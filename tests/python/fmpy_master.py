"""A co-simulation master written with fmpy's FMU2Slave that knows nothing of ILC.

It connects FesPlant and FesController (plant.position -> controller.position,
plant.velocity -> controller.velocity, controller.stimulation -> plant.stimulation,
controller.resetPlant -> plant.reset) and steps them at a fixed communication step,
in dependency order (Gauss-Seidel: plant outputs, controller, plant inputs) or, with
jacobi=True, with every input taken from the previous step's outputs.

Run as a script it writes the same CSV columns as `fes-ilc` so the two can be
compared sample by sample:
    python fmpy_master.py PLANT.fmu CONTROLLER.fmu --mode 1 --L 0.1 --trials 16 --out run.csv
"""

import argparse
import csv
import shutil
import time

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

COLUMNS = ["time", "trial", "sample", "reference", "position", "velocity",
           "pd_output", "stimulation", "learned_offset", "constraint", "torque_demand", "torque"]


class Slave3:
    """fmpy's FMU3Slave behind the FMU2Slave calls the loop below makes, so that one
    loop drives both versions."""

    def __init__(self, description, directory, instance_name):
        from fmpy.fmi3 import FMU3Slave
        self.fmu = FMU3Slave(guid=description.guid, unzipDirectory=directory,
                             modelIdentifier=description.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.last_step = None

    def instantiate(self):
        self.fmu.instantiate()

    def setupExperiment(self, startTime):
        self.start = startTime

    def enterInitializationMode(self):
        self.fmu.enterInitializationMode(startTime=self.start)

    def exitInitializationMode(self):
        self.fmu.exitInitializationMode()

    def getReal(self, vrs, nValues=None):
        return self.fmu.getFloat64(vrs, nValues)

    def setReal(self, vrs, values):
        self.fmu.setFloat64(vrs, values)

    def getInteger(self, vrs):
        return self.fmu.getInt32(vrs)

    def setInteger(self, vrs, values):
        self.fmu.setInt32(vrs, values)

    def getBoolean(self, vrs):
        return self.fmu.getBoolean(vrs)

    def setBoolean(self, vrs, values):
        self.fmu.setBoolean(vrs, values)

    def doStep(self, currentCommunicationPoint, communicationStepSize):
        # (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
        self.last_step = self.fmu.doStep(currentCommunicationPoint, communicationStepSize)

    def terminate(self):
        self.fmu.terminate()

    def freeInstance(self):
        self.fmu.freeInstance()


class Component:
    def __init__(self, path, instance_name):
        self.description = read_model_description(path)
        self.directory = extract(path)
        self.fmi3 = self.description.fmiVersion.startswith("3")
        if self.fmi3:
            self.slave = Slave3(self.description, self.directory, instance_name)
        else:
            self.slave = FMU2Slave(guid=self.description.guid,
                                   unzipDirectory=self.directory,
                                   modelIdentifier=self.description.coSimulation.modelIdentifier,
                                   instanceName=instance_name)
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.types = {v.name: v.type for v in self.description.modelVariables}

    def start(self, parameters, arrays=None):
        """Parameters by name; `arrays` (FMI 3.0): Float64 arrays by name, set in
        Initialization Mode as well."""
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in parameters.items():
            if self.types[name] in ("Integer", "Int32"):
                self.slave.setInteger([self.vr[name]], [int(value)])
            elif self.types[name] == "Boolean":
                self.slave.setBoolean([self.vr[name]], [bool(value)])
            else:
                self.slave.setReal([self.vr[name]], [float(value)])
        for name, values in (arrays or {}).items():
            self.slave.setReal([self.vr[name]], list(values))
        self.slave.exitInitializationMode()

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.directory, ignore_errors=True)


def run(plant_path, controller_path, controller_parameters, trials, step=0.05,
        jacobi=False, record=True, plant_parameters=None, controller_arrays=None, read_arrays=()):
    """Run `trials` trials; returns (rows, seconds spent stepping), and with
    `read_arrays` (FMI 3.0 array outputs of the controller, by name) also their values
    after the last step: (rows, seconds, {name: values})."""
    plant = Component(plant_path, "plant")
    controller = Component(controller_path, "controller")
    plant.start(plant_parameters or {})
    controller.start(dict(controller_parameters, communicationStep=step), controller_arrays)
    p, c = plant.vr, controller.vr
    plant_out = [p["position"], p["velocity"], p["torque"]]
    controller_in = [c["position"], c["velocity"]]
    controller_out = [c["stimulation"], c["reference"], c["pdOutput"], c["learnedOffset"], c["constraint"],
                      c["torqueDemand"]]
    trial_vr, reset_vr = [c["trial"]], [c["resetPlant"]]
    duration = controller.slave.getReal([c["trialDuration"]])[0]
    samples = int(round(duration / step)) + 1
    rows = []
    started = time.perf_counter()
    for n in range(trials * samples):
        t = n * step
        y = plant.slave.getReal(plant_out)
        if jacobi:
            u = controller.slave.getReal(controller_out)
            reset = controller.slave.getBoolean(reset_vr)
            trial = controller.slave.getInteger(trial_vr)[0]
            controller.slave.setReal(controller_in, y[:2])
        else:
            controller.slave.setReal(controller_in, y[:2])
            u = controller.slave.getReal(controller_out)
            reset = controller.slave.getBoolean(reset_vr)
            trial = controller.slave.getInteger(trial_vr)[0]
        plant.slave.setReal([p["stimulation"]], [u[0]])
        plant.slave.setBoolean([p["reset"]], reset)
        if record:
            rows.append([t, trial, n % samples, u[1], y[0], y[1], u[2], u[0], u[3], u[4], u[5], y[2]])
        controller.slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        plant.slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
    elapsed = time.perf_counter() - started
    arrays = {name: list(controller.slave.getReal([c[name]], samples)) for name in read_arrays}
    plant.close()
    controller.close()
    if read_arrays:
        return rows, elapsed, arrays
    return rows, elapsed


def rmse_per_trial(rows, samples):
    """Eq 23 over the samples of each trial."""
    out = []
    for k in range(len(rows) // samples):
        errors = [(r[3] - r[4]) ** 2 for r in rows[k * samples:(k + 1) * samples]]
        out.append((sum(errors) / samples) ** 0.5)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("plant")
    parser.add_argument("controller")
    parser.add_argument("--mode", type=int, default=1)
    parser.add_argument("--L", type=float, default=0.1)
    parser.add_argument("--trials", type=int, default=16)
    parser.add_argument("--step", type=float, default=0.05)
    parser.add_argument("--jacobi", action="store_true")
    parser.add_argument("--set", action="append", default=[], help="controller parameter name=value")
    parser.add_argument("--out", help="CSV of signals")
    parser.add_argument("--no-record", action="store_true", help="time the stepping only")
    args = parser.parse_args()
    parameters = {"mode": args.mode, "L": args.L}
    for assignment in args.set:
        name, value = assignment.split("=", 1)
        parameters[name] = float(value)
    rows, elapsed = run(args.plant, args.controller, parameters, args.trials, args.step,
                        args.jacobi, record=not args.no_record)
    steps = args.trials * (int(round(10.0 / args.step)) + 1)
    print(f"steps {steps} seconds {elapsed:.6f} per_step_us {1e6 * elapsed / steps:.3f}")
    if args.out:
        with open(args.out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(COLUMNS)
            for r in rows:
                w.writerow([repr(x) if isinstance(x, float) else x for x in r])


if __name__ == "__main__":
    main()
