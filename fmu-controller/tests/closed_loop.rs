//! The controller and plant models in process (no FFI), in Gauss-Seidel order,
//! against the paper's Tables 2 and 3 (../shared/paper-tables.json).

use fes_controller::FesController;
use fes_plant::FesPlant;
use fmi_boundary::model::{Events, Model};

struct Trials {
    rmse: Vec<f64>,
    peak_speed: Vec<f64>,
    peak_pd: Vec<f64>,
    velocity_limit: f64,
}

fn run(configure: impl Fn(&mut FesController), trials: usize) -> Trials {
    let mut controller = FesController::default();
    configure(&mut controller);
    let mut plant = FesPlant::default();
    plant.exit_initialization(0.0, None).unwrap();
    controller.exit_initialization(0.0, None).unwrap();
    let h = controller.parameters.communication_step;
    let samples = controller.runtime.samples;
    let mut events = Events::default();
    let mut out = Trials {
        rmse: vec![],
        peak_speed: vec![],
        peak_pd: vec![],
        velocity_limit: 0.0,
    };
    let (mut sum, mut speed, mut pd) = (0.0, 0.0f64, 0.0f64);
    for n in 0..(trials * samples) as u64 {
        let t = n as f64 * h;
        controller.position = plant.position();
        controller.velocity = plant.velocity();
        controller.refresh();
        let o = controller.cached.outputs;
        if controller.runtime.sample() < samples {
            let e = o.reference - plant.position();
            sum += e * e;
            speed = speed.max(plant.velocity().abs());
            pd = pd.max(o.pd_output.abs());
        }
        plant.stimulation = o.stimulation;
        plant.reset = controller.runtime.is_reset_step();
        let last = controller.runtime.is_reset_step();
        controller.do_step(t, h, &mut events).unwrap();
        plant.do_step(t, h, &mut events).unwrap();
        if last {
            out.rmse.push((sum / samples as f64).sqrt());
            out.peak_speed.push(speed);
            out.peak_pd.push(pd);
            (sum, speed, pd) = (0.0, 0.0, 0.0);
        }
    }
    out.velocity_limit = controller.identified_velocity_limit();
    out
}

fn paper_tables() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/paper-tables.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn table_2_pd_only() {
    let tables = paper_tables();
    let paper = numbers(&tables["table2_pd_only"]["rmse"]);
    let ours = run(|c| c.parameters.mode = 0, paper.len());
    for (k, (o, p)) in ours.rmse.iter().zip(&paper).enumerate() {
        assert!(
            (o - p).abs() <= 0.0005,
            "trial {}: ours {o:.5} paper {p}",
            k + 1
        );
    }
    // PD alone does not change from trial to trial: every trial starts from rest
    assert!(ours.rmse.iter().all(|r| (r - ours.rmse[0]).abs() < 1e-15));
}

#[test]
fn table_3_p_ilc() {
    let tables = paper_tables();
    for (gain, column) in tables["table3_p_ilc"]["rmse"].as_object().unwrap() {
        let paper = numbers(column);
        let l: f64 = gain.parse().unwrap();
        let ours = run(
            |c| {
                c.parameters.mode = 1;
                c.parameters.learning_gain = l;
            },
            paper.len(),
        );
        for (k, (o, p)) in ours.rmse.iter().zip(&paper).enumerate() {
            assert!(
                (o - p).abs() <= 0.0005,
                "L = {l}, trial {}: ours {o:.5} paper {p}",
                k + 1
            );
        }
    }
}

#[test]
fn zero_order_hold_lead_is_the_documented_alternative() {
    let ours = run(
        |c| {
            c.parameters.mode = 0;
            c.parameters.lead_discretisation = 1;
        },
        1,
    );
    assert!(
        (ours.rmse[0] - 0.0154).abs() < 0.0005,
        "ZOH PD RMSE {}",
        ours.rmse[0]
    );
}

#[test]
fn constrained_runs_keep_the_identified_velocity() {
    for l in [0.1, 0.8] {
        let ours = run(
            |c| {
                c.parameters.mode = 2;
                c.parameters.learning_gain = l;
            },
            16,
        );
        let limit = ours.velocity_limit;
        assert!((limit - ours.peak_speed[0]).abs() < 1e-15);
        for (k, v) in ours.peak_speed.iter().enumerate().skip(7) {
            assert!(
                *v <= 1.02 * limit,
                "L = {l}, trial {}: peak {v} > 1.02 * {limit}",
                k + 1
            );
        }
        let pd_only = run(|c| c.parameters.mode = 0, 1).rmse[0];
        assert!(
            ours.rmse[15] < pd_only,
            "L = {l}: final RMSE {} vs PD {pd_only}",
            ours.rmse[15]
        );
        eprintln!(
            "L = {l}: rmse {:?}\n peak speeds {:?} limit {limit}",
            ours.rmse, ours.peak_speed
        );
    }
}

#[test]
fn unconstrained_high_gain_shows_transient_growth() {
    let ours = run(
        |c| {
            c.parameters.mode = 1;
            c.parameters.learning_gain = 0.8;
        },
        16,
    );
    let best = ours.rmse.iter().cloned().fold(f64::INFINITY, f64::min);
    eprintln!("L = 0.8 unconstrained: {:?}", ours.rmse);
    assert!(
        ours.rmse[15] >= 2.0 * best,
        "trial 16 {} vs best {best}",
        ours.rmse[15]
    );
}
