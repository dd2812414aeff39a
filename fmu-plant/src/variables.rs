//! FesPlant's variable table: names, value references, causality, units, descriptions.

use crate::plant::FesPlant;
use fmi_boundary::model::{Access, Causality, Unit, Variability, Variable};

macro_rules! parameter {
    ($name:expr, $vr:expr, $unit:expr, $description:expr, $($field:ident).+) => {
        Variable {
            name: $name,
            value_reference: $vr,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            description: $description,
            unit: $unit,
            min: None,
            max: None,
            depends_on: &[],
            access: Access::Real { get: |m: &FesPlant| m.$($field).+, set: Some(|m: &mut FesPlant, v| m.$($field).+ = v) },
        }
    };
}

macro_rules! calculated {
    ($name:expr, $vr:expr, $causality:expr, $variability:expr, $unit:expr, $description:expr, $get:expr) => {
        Variable {
            name: $name,
            value_reference: $vr,
            causality: $causality,
            variability: $variability,
            description: $description,
            unit: $unit,
            min: None,
            max: None,
            depends_on: &[],
            access: Access::Real {
                get: $get,
                set: None,
            },
        }
    };
}

pub static UNITS: &[Unit] = &[
    Unit::new("kg", 1, 0, 0, 0),
    Unit::new("m", 0, 1, 0, 0),
    Unit::new("m/s", 0, 1, -1, 0),
    Unit::new("rad", 0, 0, 0, 1),
    Unit::new("rad/s", 0, 0, -1, 1),
    Unit::new("kg.m2", 1, 2, 0, 0),
    Unit::new("N.m", 1, 2, -2, 0),
    Unit::new("N.m.s", 1, 2, -1, 0),
];

pub static VARIABLES: &[Variable<FesPlant>] = &[
    Variable {
        name: "stimulation",
        value_reference: 0,
        causality: Causality::Input,
        variability: Variability::Continuous,
        description: "W_PD: stimulation from the controller (pulse-width duty, dimensionless), held over each step",
        unit: None,
        min: None,
        max: None,
        depends_on: &[],
        access: Access::Real {
            get: |m| m.stimulation,
            set: Some(|m, v| m.stimulation = v),
        },
    },
    Variable {
        name: "reset",
        value_reference: 0,
        causality: Causality::Input,
        variability: Variability::Discrete,
        description: "While true over a step, the arm is returned to rest at the start of the task line by the end of that step (the reset of the reset-test-run trials)",
        unit: None,
        min: None,
        max: None,
        depends_on: &[],
        access: Access::Boolean {
            get: |m| m.reset,
            set: Some(|m, v| m.reset = v),
        },
    },
    calculated!(
        "position",
        1,
        Causality::Output,
        Variability::Continuous,
        Some("m"),
        "Displacement along the task line (the plant output of eqs 2 and 4)",
        |m| m.position()
    ),
    calculated!(
        "velocity",
        2,
        Causality::Output,
        Variability::Continuous,
        Some("m/s"),
        "Velocity along the task line",
        |m| m.velocity()
    ),
    calculated!(
        "torque",
        3,
        Causality::Output,
        Variability::Continuous,
        Some("N.m"),
        "T_beta: muscle activation produced by the stimulation (eq 5.7)",
        |m| m.torque()
    ),
    parameter!(
        "m_f",
        10,
        Some("kg"),
        "Mass of forearm (Table 1)",
        arm_robot.forearm_mass
    ),
    parameter!(
        "l_f1",
        11,
        Some("m"),
        "Length of forearm from the olecranon joint to the forearm centre of gravity (Table 1)",
        arm_robot.forearm_length_to_centre
    ),
    parameter!(
        "l_f2",
        12,
        Some("m"),
        "Length of forearm from the centre of gravity to the thumb web (Table 1)",
        arm_robot.forearm_length_from_centre
    ),
    parameter!(
        "l_u1",
        13,
        Some("m"),
        "Length of upper arm from the shoulder joint to its centre of gravity (Table 1; not used by eq 3)",
        arm_robot.upper_arm_length_to_centre
    ),
    parameter!(
        "l_u2",
        14,
        Some("m"),
        "Length of upper arm from its centre of gravity to the olecranon (Table 1; not used by eq 3)",
        arm_robot.upper_arm_length_from_centre
    ),
    parameter!(
        "I_f",
        15,
        Some("kg.m2"),
        "Inertia of forearm (Table 1)",
        arm_robot.forearm_inertia
    ),
    parameter!(
        "I_e",
        16,
        Some("kg.m2"),
        "Moment of forearm (Table 1)",
        arm_robot.forearm_moment
    ),
    parameter!(
        "gamma",
        17,
        Some("rad"),
        "Constrained forearm elevation angle (Table 1)",
        arm_robot.elevation_angle
    ),
    parameter!(
        "elbowAngle",
        18,
        Some("rad"),
        "Elbow angle at which eq 3's c_f is evaluated",
        arm_robot.elbow_angle
    ),
    parameter!(
        "K_M2",
        19,
        Some("kg.m2"),
        "Robot end-effector virtual mass gain; the default makes b_a3 + K_M2 = 0.5571 (eq 4)",
        arm_robot.virtual_mass
    ),
    parameter!(
        "K_B2",
        20,
        Some("N.m.s"),
        "Robot end-effector virtual damping gain; the default 5.78 is eq 4's",
        arm_robot.virtual_damping
    ),
    parameter!(
        "wn",
        21,
        Some("rad/s"),
        "Muscle natural frequency; the default sqrt(7.129) is eq 5.8's",
        muscle.natural_frequency
    ),
    parameter!(
        "zeta",
        22,
        None,
        "Muscle damping ratio; the default 1 gives eq 5.8's 5.34 = 2 zeta wn",
        muscle.damping_ratio
    ),
    calculated!(
        "b_a3",
        30,
        Causality::CalculatedParameter,
        Variability::Fixed,
        Some("kg.m2"),
        "Eq 3: m_f l_f1^2 + I_f + I_e (sin gamma / (1 - cos^2 elbowAngle cos^2 gamma))^2",
        |m| m.arm_robot.b_a3()
    ),
    calculated!(
        "inertia",
        31,
        Causality::CalculatedParameter,
        Variability::Fixed,
        Some("kg.m2"),
        "Total inertia b_a3 + K_M2, the s^2 coefficient of eq 2 (0.5571 in eq 4)",
        |m| m.arm_robot.total_inertia()
    ),
];
