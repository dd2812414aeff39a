//! The paper's scenarios: the controller's mode, gain, constraint rule, feedthrough and
//! learning law of each run.

use super::settings::*;
use cosim::system::Value;

/// The controller's mode in a scenario (its `mode` parameter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// 0: PD only
    Pd,
    /// 1: PD + P-ILC (or the learning law of the scenario)
    Pilc,
    /// 2: PD + P-ILC + the learning velocity constraint
    PilcConstraint,
}

impl Mode {
    /// The name in summary.json.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Pd => "pd",
            Mode::Pilc => "pilc",
            Mode::PilcConstraint => "pilc_constraint",
        }
    }

    /// The controller's `mode` parameter.
    pub fn index(self) -> i64 {
        match self {
            Mode::Pd => 0,
            Mode::Pilc => 1,
            Mode::PilcConstraint => 2,
        }
    }
}

/// One scenario: a run of the paper system with these controller settings.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub mode: Mode,
    pub gain: Option<f64>,
    pub update: Option<&'static str>,
    pub feedthrough: Feedthrough,
    /// a run beside the paper's scenarios (scenario 2 with the delayed feedthrough),
    /// reported in its own table and left out of the paper's figures
    pub extra: bool,
    /// the controller's learningLaw (0 P-ILC; 1 norm-optimal; 3 constrained)
    pub law: i32,
    /// the whole muscle: the plant's Hill model (muscleModel = 1) behind the
    /// controller's inverse-dynamics linearisation (linearisation = 1), exact estimates
    pub hill: bool,
}

impl Scenario {
    pub fn constrained(&self) -> bool {
        self.mode == Mode::PilcConstraint
    }

    pub(crate) fn overrides(&self, step: f64) -> Vec<(String, String, Value)> {
        let c = |name: &str, v: Value| ("controller".to_string(), name.to_string(), v);
        let mode = self.mode.index();
        let mut out = vec![
            c("mode", Value::Integer(mode)),
            c("communicationStep", Value::Real(step)),
            c("feedthrough", Value::Integer(self.feedthrough.index())),
        ];
        if let Some(l) = self.gain {
            out.push(c("L", Value::Real(l)));
        }
        if self.law != 0 {
            out.push(c("learningLaw", Value::Integer(self.law as i64)));
        }
        if self.hill {
            out.push(("plant".into(), "muscleModel".into(), Value::Integer(1)));
            out.push(c("linearisation", Value::Boolean(true)));
        }
        if let Some(u) = self.update {
            out.push(c(
                "constraintUpdate",
                Value::Integer(if u == "paper" { 1 } else { 0 }),
            ));
        }
        out
    }
}

/// The scenarios of the paper, in order, with the controller's feedthrough; then, unless
/// that is already `delayed`, scenario 2 again with the delayed feedthrough.
pub fn scenarios(feedthrough: Feedthrough) -> Vec<Scenario> {
    let scenario = |name: String, mode, gain, update| Scenario {
        name,
        mode,
        gain,
        update,
        feedthrough,
        extra: false,
        law: 0,
        hill: false,
    };
    let mut s = vec![scenario("scenario1_pd".into(), Mode::Pd, None, None)];
    for l in [0.1, 0.2, 0.8, 0.9] {
        s.push(scenario(
            format!("scenario2_pilc_L{l}"),
            Mode::Pilc,
            Some(l),
            None,
        ));
    }
    for l in [0.1, 0.8] {
        s.push(scenario(
            format!("scenario3_peak_L{l}"),
            Mode::PilcConstraint,
            Some(l),
            Some("peak"),
        ));
    }
    s.push(scenario(
        "scenario3_paper_L0.1".into(),
        Mode::PilcConstraint,
        Some(0.1),
        Some("paper"),
    ));
    if feedthrough != Feedthrough::Delayed {
        for l in [0.1, 0.2, 0.8, 0.9] {
            s.push(Scenario {
                name: format!("scenario2_pilc_L{l}_delayed"),
                mode: Mode::Pilc,
                gain: Some(l),
                update: None,
                feedthrough: Feedthrough::Delayed,
                extra: true,
                law: 0,
                hill: false,
            });
        }
        // beside the paper (Table 4b): the model-based laws of the lifted nominal model
        for (name, law) in [("scenario4_norm_optimal", 1), ("scenario4_constrained", 3)] {
            s.push(Scenario {
                name: name.into(),
                mode: Mode::Pilc,
                gain: None,
                update: None,
                feedthrough,
                extra: true,
                law,
                hill: false,
            });
        }
    }
    // beside the paper: scenarios 1 and 2 with the whole muscle behind the linearisation
    s.push(Scenario {
        name: "hill_scenario1_pd".into(),
        mode: Mode::Pd,
        gain: None,
        update: None,
        feedthrough,
        extra: true,
        law: 0,
        hill: true,
    });
    for l in [0.1, 0.2, 0.8, 0.9] {
        s.push(Scenario {
            name: format!("hill_scenario2_pilc_L{l}"),
            mode: Mode::Pilc,
            gain: Some(l),
            update: None,
            feedthrough,
            extra: true,
            law: 0,
            hill: true,
        });
    }
    s
}
