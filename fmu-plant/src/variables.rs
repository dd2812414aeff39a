//! FesPlant's variable table: names, value references, causality, units, descriptions.

use crate::plant::FesPlant;
use fmi_boundary::model::{Access, Unit, Variability, Variable};
use fmi_boundary::{boolean_field, real_field};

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

const fn read(get: fn(&FesPlant) -> f64) -> Access<FesPlant> {
    Access::Real { get, set: None }
}

type V = Variable<FesPlant>;

/// The plant's parameter rows (Table 1, eqs 3 to 5.8), written once and used twice:
/// by the plant's own table (`plant_parameter_table!(FesPlant, [], "", "", 10, [..], [..])`)
/// and by the controller's table for its nominal model of the plant, under a name prefix
/// and at other value references. `$path` is the field path to the model's
/// `arm_robot` and `muscle` fields; `$before` and `$after` are the model's other rows.
/// Ranges: what a human forearm on an upper-limb robot can physically be, wide enough
/// for any patient (the paper's values sit well inside), narrow enough that the model
/// stays computable. `TAU` is a full turn.
#[macro_export]
macro_rules! plant_parameter_table {
    ($model:ty, [$($path:ident).*], $prefix:literal, $about:literal, $vr:literal,
     [$($before:expr),* $(,)?], [$($after:expr),* $(,)?]) => {
        {
        const TAU: f64 = ::std::f64::consts::TAU;
        &[
            $($before,)*
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "m_f"), $vr,
                concat!($about, "Mass of forearm (Table 1)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.forearm_mass)).unit("kg").range(Some(0.0), Some(50.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "l_f1"), $vr + 1,
                concat!($about, "Length of forearm from the olecranon joint to the forearm centre of gravity (Table 1)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.forearm_length_to_centre)).unit("m").range(Some(0.0), Some(2.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "l_f2"), $vr + 2,
                concat!($about, "Length of forearm from the centre of gravity to the thumb web (Table 1)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.forearm_length_from_centre)).unit("m").range(Some(0.0), Some(2.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "l_u1"), $vr + 3,
                concat!($about, "Length of upper arm from the shoulder joint to its centre of gravity (Table 1; not used by eq 3)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.upper_arm_length_to_centre)).unit("m").range(Some(0.0), Some(2.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "l_u2"), $vr + 4,
                concat!($about, "Length of upper arm from its centre of gravity to the olecranon (Table 1; not used by eq 3)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.upper_arm_length_from_centre)).unit("m").range(Some(0.0), Some(2.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "I_f"), $vr + 5,
                concat!($about, "Inertia of forearm (Table 1)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.forearm_inertia)).unit("kg.m2").range(Some(0.0), Some(10.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "I_e"), $vr + 6,
                concat!($about, "Moment of forearm (Table 1)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.forearm_moment)).unit("kg.m2").range(Some(0.0), Some(10.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "gamma"), $vr + 7,
                concat!($about, "Constrained forearm elevation angle (Table 1)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.elevation_angle)).unit("rad").range(Some(-TAU), Some(TAU)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "elbowAngle"), $vr + 8,
                concat!($about, "Elbow angle at which eq 3's c_f is evaluated"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.elbow_angle)).unit("rad").range(Some(-TAU), Some(TAU)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "K_M2"), $vr + 9,
                concat!($about, "Robot end-effector virtual mass gain; the default makes b_a3 + K_M2 = 0.5571 (eq 4)"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.virtual_mass)).unit("kg.m2").range(Some(-10.0), Some(10.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "K_B2"), $vr + 10,
                concat!($about, "Robot end-effector virtual damping gain; the default 5.78 is eq 4's"),
                ::fmi_boundary::real_field!($model, $($path.)* arm_robot.virtual_damping)).unit("N.m.s").range(Some(0.0), Some(1000.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "wn"), $vr + 11,
                concat!($about, "Muscle natural frequency; the default sqrt(7.129) is eq 5.8's"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.natural_frequency)).unit("rad/s").range(Some(0.0), Some(1000.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "zeta"), $vr + 12,
                concat!($about, "Muscle damping ratio; the default 1 gives eq 5.8's 5.34 = 2 zeta wn"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.damping_ratio)).range(Some(0.0), Some(100.0)),
            $($after,)*
        ]
        }
    };
}

pub static VARIABLES: &[V] = plant_parameter_table!(
    FesPlant,
    [],
    "",
    "",
    10,
    [
        V::input(
            "stimulation",
            0,
            Variability::Continuous,
            "W_PD: stimulation from the controller (pulse-width duty, dimensionless), held over each step",
            real_field!(FesPlant, stimulation)
        ),
        V::input(
            "reset",
            0,
            Variability::Discrete,
            "While true over a step, the arm is returned to rest at the start of the task line by the end of that step (the reset of the reset-test-run trials)",
            boolean_field!(FesPlant, reset)
        ),
        V::output(
            "position",
            1,
            Variability::Continuous,
            "Displacement along the task line (the plant output of eqs 2 and 4)",
            read(|m| m.position())
        )
        .unit("m"),
        V::output(
            "velocity",
            2,
            Variability::Continuous,
            "Velocity along the task line",
            read(|m| m.velocity())
        )
        .unit("m/s"),
        V::output(
            "torque",
            3,
            Variability::Continuous,
            "T_beta: muscle activation produced by the stimulation (eq 5.7)",
            read(|m| m.torque())
        )
        .unit("N.m"),
    ],
    [
        V::calculated_parameter(
            "b_a3",
            30,
            "Eq 3: m_f l_f1^2 + I_f + I_e (sin gamma / (1 - cos^2 elbowAngle cos^2 gamma))^2",
            read(|m| m.arm_robot.b_a3())
        )
        .unit("kg.m2"),
        V::calculated_parameter(
            "inertia",
            31,
            "Total inertia b_a3 + K_M2, the s^2 coefficient of eq 2 (0.5571 in eq 4)",
            read(|m| m.arm_robot.total_inertia())
        )
        .unit("kg.m2"),
    ]
);
