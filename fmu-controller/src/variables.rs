//! FesController's variable table: names, value references, causality, units, descriptions.

use crate::controller::FesController;
use fmi_boundary::model::{Access, Causality, Unit, Variability, Variable};

macro_rules! real_parameter {
    ($name:expr, $vr:expr, $unit:expr, $min:expr, $max:expr, $description:expr, $($field:ident).+) => {
        Variable {
            name: $name, value_reference: $vr, causality: Causality::Parameter, variability: Variability::Fixed,
            description: $description, unit: $unit, min: $min, max: $max, depends_on: &[],
            access: Access::Real { get: |m: &FesController| m.parameters.$($field).+, set: Some(|m: &mut FesController, v| m.parameters.$($field).+ = v) },
        }
    };
}

macro_rules! integer_parameter {
    ($name:expr, $vr:expr, $min:expr, $max:expr, $description:expr, $field:ident) => {
        Variable {
            name: $name,
            value_reference: $vr,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: $description,
            unit: None,
            min: Some($min),
            max: $max,
            depends_on: &[],
            access: Access::Integer {
                get: |m: &FesController| m.parameters.$field,
                set: Some(|m: &mut FesController, v| m.parameters.$field = v),
            },
        }
    };
}

macro_rules! output {
    ($name:expr, $vr:expr, $variability:expr, $unit:expr, $depends:expr, $description:expr, $kind:ident, $get:expr) => {
        Variable {
            name: $name,
            value_reference: $vr,
            causality: Causality::Output,
            variability: $variability,
            description: $description,
            unit: $unit,
            min: None,
            max: None,
            depends_on: $depends,
            access: Access::$kind {
                get: $get,
                set: None,
            },
        }
    };
}

pub static UNITS: &[Unit] = &[
    Unit::new("m", 0, 1, 0, 0),
    Unit::new("m/s", 0, 1, -1, 0),
    Unit::new("s", 0, 0, 1, 0),
    Unit::new("Hz", 0, 0, -1, 0),
];

const ON_POSITION: &[&str] = &["position"];
const CONTINUOUS: Variability = Variability::Continuous;
const DISCRETE: Variability = Variability::Discrete;

pub static VARIABLES: &[Variable<FesController>] = &[
    Variable {
        name: "position",
        value_reference: 0,
        causality: Causality::Input,
        variability: CONTINUOUS,
        description: "Plant displacement along the task line (y_k)",
        unit: Some("m"),
        min: None,
        max: None,
        depends_on: &[],
        access: Access::Real {
            get: |m| m.position,
            set: Some(|m, v| m.position = v),
        },
    },
    Variable {
        name: "velocity",
        value_reference: 1,
        causality: Causality::Input,
        variability: CONTINUOUS,
        description: "Plant velocity along the task line; its magnitude is the resultant velocity r_i of eqs 15-17",
        unit: Some("m/s"),
        min: None,
        max: None,
        depends_on: &[],
        access: Access::Real {
            get: |m| m.velocity,
            set: Some(|m, v| m.velocity = v),
        },
    },
    output!(
        "stimulation",
        10,
        CONTINUOUS,
        None,
        ON_POSITION,
        "W_PD to the muscle: the PD output after SAT (eq 19), clamped to +-maxStimulation, 0 after an error",
        Real,
        |m| m.cached.outputs.stimulation
    ),
    output!(
        "pdOutput",
        11,
        CONTINUOUS,
        None,
        ON_POSITION,
        "u_pd: the lead/PD output before SAT",
        Real,
        |m| m.cached.outputs.pd_output
    ),
    output!(
        "reference",
        12,
        CONTINUOUS,
        Some("m"),
        &[],
        "y_d: the reference displacement along the task line",
        Real,
        |m| m.cached.outputs.reference
    ),
    output!(
        "learnedOffset",
        13,
        CONTINUOUS,
        Some("m"),
        &[],
        "U_k: the P-ILC feed-forward added to the reference of the feedback loop",
        Real,
        |m| m.cached.outputs.learned_offset
    ),
    output!(
        "constraint",
        14,
        DISCRETE,
        None,
        &[],
        "V: the SAT level on the PD output in force (maxStimulation while no constraint is applied)",
        Real,
        |m| m.cached.outputs.constraint
    ),
    output!(
        "constraintApplied",
        15,
        DISCRETE,
        None,
        &[],
        "Whether the learning velocity constraint's SAT is applied in this trial",
        Boolean,
        |m| m.cached.outputs.constraint_applied
    ),
    output!(
        "trial",
        16,
        DISCRETE,
        None,
        &[],
        "Index of the current trial, from 0",
        Integer,
        |m| m.runtime.trial() as i32
    ),
    output!(
        "resetPlant",
        17,
        DISCRETE,
        None,
        &[],
        "True during the last step of each trial, in which the plant must return to rest",
        Boolean,
        |m| m.runtime.is_reset_step()
    ),
    output!(
        "identifiedVelocityLimit",
        18,
        DISCRETE,
        Some("m/s"),
        &[],
        "r_max: the patient-specific maximum velocity (identified in trial 0 or given); 0 until known",
        Real,
        |m| m.identified_velocity_limit()
    ),
    output!(
        "initialConstraint",
        19,
        DISCRETE,
        None,
        &[],
        "V_0: the initial constraint (peak |PD output| of trial 0, or given); 0 until known",
        Real,
        |m| m.identified_initial_constraint()
    ),
    output!(
        "referenceX",
        20,
        CONTINUOUS,
        Some("m"),
        &[],
        "Task-plane x of the reference point",
        Real,
        |m| m.cached.reference_point.0
    ),
    output!(
        "referenceY",
        21,
        CONTINUOUS,
        Some("m"),
        &[],
        "Task-plane y of the reference point",
        Real,
        |m| m.cached.reference_point.1
    ),
    output!(
        "plantX",
        22,
        CONTINUOUS,
        Some("m"),
        ON_POSITION,
        "Task-plane x of the plant's point on the line",
        Real,
        |m| m.cached.plant_point.0
    ),
    output!(
        "plantY",
        23,
        CONTINUOUS,
        Some("m"),
        ON_POSITION,
        "Task-plane y of the plant's point on the line",
        Real,
        |m| m.cached.plant_point.1
    ),
    integer_parameter!(
        "mode",
        100,
        0.0,
        Some(2.0),
        "0: PD only; 1: PD + P-ILC; 2: PD + P-ILC + learning velocity constraint",
        mode
    ),
    real_parameter!(
        "Kp",
        101,
        None,
        Some(0.0),
        None,
        "Proportional gain of the lead compensator (eq 6); 10 from eq 9",
        gains.kp
    ),
    real_parameter!(
        "Kd",
        102,
        None,
        Some(0.0),
        None,
        "Derivative gain; tau = Kd/Kp (eq 7); 2 from eq 9",
        gains.kd
    ),
    real_parameter!(
        "varpi",
        103,
        None,
        Some(0.0),
        Some(1.0),
        "Lead ratio 0 < varpi < 1 (eq 7); 0.05 from eq 9",
        gains.varpi
    ),
    integer_parameter!(
        "leadDiscretisation",
        104,
        0.0,
        Some(1.0),
        "0: bilinear (Tustin) at the communication step; 1: exact zero-order hold",
        lead_discretisation
    ),
    real_parameter!(
        "L",
        105,
        None,
        Some(0.0),
        Some(2.0),
        "P-ILC proportional learning gain (eq 10)",
        learning_gain
    ),
    integer_parameter!(
        "qFilter",
        106,
        0.0,
        Some(2.0),
        "Q of eq 10: 0 none (Q = 1); 1 causal first-order low-pass (eq 13); 2 zero-phase (forward-backward)",
        q_filter
    ),
    real_parameter!(
        "qCutoff",
        107,
        Some("Hz"),
        Some(0.0),
        None,
        "Cutoff of the Q filter (eq 12: 0.40 Hz)",
        q_cutoff
    ),
    integer_parameter!(
        "phaseLead",
        108,
        0.0,
        None,
        "m: learn from e_k(t + m h) (phase-lead ILC, the paper's ref 14); default 0",
        phase_lead
    ),
    integer_parameter!(
        "constraintUpdate",
        109,
        0.0,
        Some(1.0),
        "Update of V: 0 peak (scalar, tightens when violated); 1 paper (eqs 15, 17, 18 as printed)",
        constraint_update
    ),
    real_parameter!(
        "psi",
        110,
        None,
        Some(0.0),
        None,
        "Slow derivative learning gain psi of eq 15 (the paper gives none)",
        psi
    ),
    real_parameter!(
        "velocityLimit",
        111,
        Some("m/s"),
        Some(0.0),
        None,
        "r_max; 0 identifies it as the peak |velocity| of trial 0 under PD alone",
        velocity_limit
    ),
    real_parameter!(
        "initialConstraintGiven",
        112,
        None,
        Some(0.0),
        None,
        "V_0; 0 identifies it as the peak |PD output| of trial 0",
        initial_constraint
    ),
    real_parameter!(
        "maxStimulation",
        113,
        None,
        Some(0.0),
        None,
        "Hard limit on |stimulation|: what the stimulator may ever deliver",
        max_stimulation
    ),
    real_parameter!(
        "trialDuration",
        114,
        Some("s"),
        Some(0.0),
        None,
        "Duration of the task in each trial (a trial lasts trialDuration + communicationStep)",
        trial_duration
    ),
    real_parameter!(
        "communicationStep",
        115,
        Some("s"),
        Some(0.0),
        None,
        "The fixed communication step h the controller runs at; must divide trialDuration",
        communication_step
    ),
    real_parameter!(
        "startX",
        116,
        Some("m"),
        None,
        None,
        "Task-plane x of the line's start point (eqs 20-22)",
        start_x
    ),
    real_parameter!(
        "startY",
        117,
        Some("m"),
        None,
        None,
        "Task-plane y of the line's start point",
        start_y
    ),
    real_parameter!(
        "endX",
        118,
        Some("m"),
        None,
        None,
        "Task-plane x of the line's end point",
        end_x
    ),
    real_parameter!(
        "endY",
        119,
        Some("m"),
        None,
        None,
        "Task-plane y of the line's end point",
        end_y
    ),
    integer_parameter!(
        "referenceProfile",
        120,
        0.0,
        Some(1.0),
        "0: constant velocity (ramp); 1: minimum jerk",
        reference_profile
    ),
];
