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


class Component:
    def __init__(self, path, instance_name):
        self.description = read_model_description(path)
        self.directory = extract(path)
        self.slave = FMU2Slave(guid=self.description.guid,
                               unzipDirectory=self.directory,
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName=instance_name)
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.types = {v.name: v.type for v in self.description.modelVariables}

    def start(self, parameters):
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in parameters.items():
            if self.types[name] == "Integer":
                self.slave.setInteger([self.vr[name]], [int(value)])
            elif self.types[name] == "Boolean":
                self.slave.setBoolean([self.vr[name]], [bool(value)])
            else:
                self.slave.setReal([self.vr[name]], [float(value)])
        self.slave.exitInitializationMode()

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.directory, ignore_errors=True)


def run(plant_path, controller_path, controller_parameters, trials, step=0.05,
        jacobi=False, record=True, plant_parameters=None):
    """Run `trials` trials; returns (rows, seconds spent stepping)."""
    plant = Component(plant_path, "plant")
    controller = Component(controller_path, "controller")
    plant.start(plant_parameters or {})
    controller.start(dict(controller_parameters, communicationStep=step))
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
    plant.close()
    controller.close()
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
