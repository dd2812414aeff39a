"""Our FMUs in fmpy, a tool that knows nothing of this project."""

import math

import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import fmpy_master


def test_validation_reports_no_problem(plant_fmu, controller_fmu):
    for path in (plant_fmu, controller_fmu):
        assert validate_fmu(path) == [], path


def step_position(t, wn, j, b_damping):
    """Closed-form unit-step response of the plant's position for zeta = 1,
    K / (s^2 (s + a)^2 (s + b)) by partial fractions (a = wn, b = K_B2 / J, K = wn^2 / J)."""
    k = wn * wn / j
    a, b = wn, b_damping / j
    c1 = k / (a * a * b)
    c2 = k * (-2 / (a ** 3 * b) - 1 / (a * a * b * b))
    d1 = k / (a * a * (b - a))
    d2 = k * (2 / (a ** 3 * (b - a)) - 1 / (a * a * (b - a) ** 2))
    f = k / (b * b * (a - b) ** 2)
    return c1 * t + c2 + d1 * t * math.exp(-a * t) + d2 * math.exp(-a * t) + f * math.exp(-b * t)


def test_simulate_fmu_plant_alone_matches_closed_form(plant_fmu):
    # stimulation 0 until t = 1 s, then a unit step: fmpy interpolates the input table
    # at the communication points and the plant holds it over each step
    signals = np.array([(0.0, 0.0), (0.999999, 0.0), (1.0, 1.0), (10.0, 1.0)],
                       dtype=[("time", np.float64), ("stimulation", np.float64)])
    result = simulate_fmu(plant_fmu, start_time=0.0, stop_time=10.0, step_size=0.05,
                          output_interval=0.05, input=signals, output=["position", "velocity"])
    wn, j, damping = math.sqrt(7.129), 0.5571, 5.78
    worst = 0.0
    for t, y in zip(result["time"], result["position"]):
        expected = step_position(t - 1.0, wn, j, damping) if t > 1.0 + 1e-9 else 0.0
        worst = max(worst, abs(y - expected))
    assert worst < 1e-11, worst


def test_fmu2slave_master_reproduces_table_3_at_L_0_1(plant_fmu, controller_fmu, paper_tables):
    rows, _ = fmpy_master.run(plant_fmu, controller_fmu, {"mode": 1, "L": 0.1}, trials=16)
    ours = fmpy_master.rmse_per_trial(rows, 201)
    paper = paper_tables["table3_p_ilc"]["rmse"]["0.1"]
    assert len(ours) == 16
    for k, (o, p) in enumerate(zip(ours, paper)):
        assert abs(o - p) <= 0.0005, f"trial {k + 1}: ours {o:.5f} paper {p}"


def test_fmpy_simulate_runs_sixteen_trials_of_the_controller_alone(controller_fmu):
    # a plain fmpy simulation of the controller with its default experiment (16 trials)
    result = simulate_fmu(controller_fmu, step_size=0.05, output_interval=0.05,
                          output=["trial", "resetPlant", "stimulation"])
    # 16 trials of 10.05 s: the last sample of trial 15 (0-based) is followed, at the
    # stop time 160.8 s, by the first point of trial 16
    assert result["trial"][-2] == 15 and result["trial"][-1] == 16
    assert int(np.sum(result["resetPlant"])) == 16
    assert np.all(np.isfinite(result["stimulation"]))
    assert np.all(np.abs(result["stimulation"]) <= 5.0)
