//! FesPlant's variable table: names, value references, causality, units, descriptions.

use fmi_boundary::model::Unit;

pub static UNITS: &[Unit] = &[
    Unit::new("kg", 1, 0, 0, 0),
    Unit::new("m", 0, 1, 0, 0).displayed_as("mm", 1000.0),
    Unit::new("m/s", 0, 1, -1, 0).displayed_as("mm/s", 1000.0),
    Unit::new("rad", 0, 0, 0, 1).displayed_as("deg", 180.0 / std::f64::consts::PI),
    Unit::new("rad/s", 0, 0, -1, 1).displayed_as("deg/s", 180.0 / std::f64::consts::PI),
    Unit::new("kg.m2", 1, 2, 0, 0),
    Unit::new("N.m", 1, 2, -2, 0),
    Unit::new("N.m.s", 1, 2, -1, 0),
    Unit::new("s", 0, 0, 1, 0),
    Unit::new("Hz", 0, 0, -1, 0),
];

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
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "a1"), $vr + 30,
                concat!($about, "Recruitment curve asymptote a1 of eq 5.2, the largest isometric torque (illustrative: the paper gives no value; 2 N.m)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.a1)).unit("N.m").range(Some(0.0), Some(1000.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "a2"), $vr + 31,
                concat!($about, "Recruitment curve rate a2 of eq 5.2 per unit normalised pulse width (illustrative: chosen so that a1 a2 / (1 + a3) F_ma(0) = 1, eq 5.8's static gain at rest)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.a2)).range(Some(0.0), Some(700.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "a3"), $vr + 32,
                concat!($about, "Recruitment curve shape a3 of eq 5.2 (> -1; > 1 is a sigmoid with its inflection at ln(a3) / a2; illustrative: 4)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.a3)).range(Some(-1.0), Some(1.0e6)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "forceVelocityGain"), $vr + 33,
                concat!($about, "Eq 5.4's 0.54 (F_ma = gain atan(slope v + shift) + offset; the paper, from its ref 24)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.force_velocity_gain)).range(Some(-100.0), Some(100.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "forceVelocitySlope"), $vr + 34,
                concat!($about, "Eq 5.4's 5.69"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.force_velocity_slope)).range(Some(-1000.0), Some(1000.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "forceVelocityShift"), $vr + 35,
                concat!($about, "Eq 5.4's 0.51"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.force_velocity_shift)).range(Some(-100.0), Some(100.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "forceVelocityOffset"), $vr + 36,
                concat!($about, "Eq 5.4's 0.745"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.force_velocity_offset)).range(Some(-100.0), Some(100.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "maxVelocity"), $vr + 37,
                concat!($about, "Arm velocity along the task line at which the muscle shortens at its maximum velocity; eq 5.4's v = -velocity / maxVelocity (illustrative: 1 m/s)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.max_velocity)).unit("m/s").range(Some(0.0), Some(1000.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "epsilon"), $vr + 38,
                concat!($about, "Shape factor epsilon of the force-length relation, eq 5.5 (sqrt(0.45): Thelen 2003's exp(-(l - 1)^2 / 0.45))"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.epsilon)).range(Some(0.0), Some(100.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "restLength"), $vr + 39,
                concat!($about, "Muscle length at the start of the task line; eq 5.5's l = (restLength - position) / maxLength (illustrative: 0.44 m)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.rest_length)).unit("m").range(Some(-100.0), Some(100.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "maxLength"), $vr + 40,
                concat!($about, "Muscle length at which eq 5.5 peaks, which normalises the length (illustrative: 0.3 m)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.max_length)).unit("m").range(Some(0.0), Some(100.0)),
            ::fmi_boundary::model::Variable::<$model>::parameter(concat!($prefix, "passiveTorque"), $vr + 41,
                concat!($about, "The torque F_mp = 1 stands for in eq 5 (the paper adds F_mp unscaled; 0: no passive torque, a relaxed muscle holds the arm still)"),
                ::fmi_boundary::real_field!($model, $($path.)* muscle.hill.passive_torque)).unit("N.m").range(Some(-1000.0), Some(1000.0)),
            $($after,)*
        ]
        }
    };
}

/// The variable table of the model type `$model`, which the model's `impl Model` passes
/// in with the indices of position and velocity in its state, so that this file names
/// nothing of the model it describes and the model's file is the one that ties the two:
/// `static VARIABLES: &[Variable<FesPlant>] = variable_table!(FesPlant, position:
/// POSITION, velocity: VELOCITY);`.
macro_rules! variable_table {
    ($model:ty, position: $position:expr, velocity: $velocity:expr) => {{
        use ::fmi_boundary::model::{Access, Variability, Variable};
        use ::fmi_boundary::{boolean_field, integer_field, real_field};
        const fn read(get: fn(&$model) -> f64) -> Access<$model> {
            Access::Real {
                get,
                set: None,
                field: None,
            }
        }

        type V = Variable<$model>;


        $crate::plant_parameter_table!(
            $model,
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
                    real_field!($model, stimulation)
                ),
                V::input(
                    "reset",
                    0,
                    Variability::Discrete,
                    "While true over a step, the arm is returned to rest at the start of the task line by the end of that step (the reset of the reset-test-run trials)",
                    boolean_field!($model, reset)
                )
                // FMI 2.0 numbers per type (Real 0 is the stimulation); FMI 3.0 wants one number
                // per variable
                .fmi3_value_reference(6),
                V::output(
                    "position",
                    1,
                    Variability::Continuous,
                    "Displacement along the task line (the plant output of eqs 2 and 4), as the robot's encoder measures it: truePosition plus the noise of standard deviation positionNoise (none by default)",
                    read(|m| m.measured_position())
                )
                .unit("m"),
                V::output(
                    "velocity",
                    2,
                    Variability::Continuous,
                    "Velocity along the task line, as the robot estimates it: trueVelocity plus the noise of standard deviation velocityNoise (none by default)",
                    read(|m| m.measured_velocity())
                )
                .unit("m/s"),
                V::output(
                    "torque",
                    3,
                    Variability::Continuous,
                    "T_beta: the muscle torque (eq 5.7 for the linear muscle; eq 5, fitness g(W_PD) F_ma + F_mp, for the Hill muscle)",
                    read(|m| m.torque())
                )
                .unit("N.m"),
                V::output(
                    "fitness",
                    4,
                    Variability::Continuous,
                    "Muscle fitness (Riener and Veltink 1998), which scales the active torque; 1 while fatigue is off",
                    read(|m| m.fitness)
                ),
                V::output(
                    "activation",
                    5,
                    Variability::Continuous,
                    "The recruitment curve's output H_irc(W_PD) / a1 (eq 5.2), the fraction of the muscle recruited, over the last step (for the linear muscle, of |W_PD|: what tires it)",
                    read(|m| m.activation())
                ),
                V::output(
                    "truePosition",
                    7,
                    Variability::Continuous,
                    "Displacement along the task line without the sensor's noise (for evaluation: no controller at the rig has it)",
                    ::fmi_boundary::real_element!($model, state: [f64; 4], $position)
                )
                .unit("m"),
                V::output(
                    "trueVelocity",
                    8,
                    Variability::Continuous,
                    "Velocity along the task line without the estimate's noise (for evaluation)",
                    ::fmi_boundary::real_element!($model, state: [f64; 4], $velocity)
                )
                .unit("m/s"),
                V::output(
                    "patientTorque",
                    9,
                    Variability::Continuous,
                    "The patient's own torque held over the coming step: the voluntary effort effortTorque sin^2(pi s / effortDuration) at the time s into the trial plus the random torque (0 by default)",
                    read(|m| m.patient_torque())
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
                V::parameter(
                    "muscleModel",
                    60,
                    "0: the linearised muscle of eq 5.8 (the paper's, the default); 1: the Hill-type muscle of eq 5 (eqs 5.1 to 5.5), whose stimulation is the normalised pulse width in [0, 1]",
                    integer_field!($model, muscle_model)
                )
                .range(Some(0.0), Some(1.0)),
                V::parameter(
                    "fatigue",
                    61,
                    "Muscle fatigue on: a fitness state scales the active torque, falling while the muscle is activated and recovering at rest (Riener and Veltink 1998); not reset by the reset input",
                    boolean_field!($model, fatigue.enabled)
                ),
                V::parameter(
                    "minimumFitness",
                    62,
                    "Fitness of a fully fatigued muscle (0.2, as cocofest's Riener-Veltink model)",
                    real_field!($model, fatigue.minimum_fitness)
                )
                .range(Some(0.0), Some(1.0)),
                V::parameter(
                    "fatigueTimeConstant",
                    63,
                    "Time constant of fatigue under full activation (30 s, as cocofest's Riener-Veltink model)",
                    real_field!($model, fatigue.fatigue_time_constant)
                )
                .unit("s")
                .range(Some(0.0), None),
                V::parameter(
                    "recoveryTimeConstant",
                    64,
                    "Time constant of recovery at rest (50 s, as cocofest's Riener-Veltink model)",
                    real_field!($model, fatigue.recovery_time_constant)
                )
                .unit("s")
                .range(Some(0.0), None),
                V::parameter(
                    "initialFitness",
                    65,
                    "Fitness at the start of the simulation (with fatigue on)",
                    real_field!($model, fatigue.initial_fitness)
                )
                .range(Some(0.0), Some(1.0)),
                V::parameter(
                    "positionNoise",
                    66,
                    "Standard deviation of the white Gaussian noise added to the position output at every communication point (0: a perfect encoder, the default)",
                    real_field!($model, patient.position_noise)
                )
                .unit("m")
                .range(Some(0.0), Some(1.0)),
                V::parameter(
                    "velocityNoise",
                    67,
                    "Standard deviation of the white Gaussian noise added to the velocity output at every communication point (0: a perfect estimate, the default)",
                    real_field!($model, patient.velocity_noise)
                )
                .unit("m/s")
                .range(Some(0.0), Some(10.0)),
                V::parameter(
                    "noiseSeed",
                    68,
                    "Seed of the random generator (ChaCha8) of the sensor noise and the random torque: the same seed gives the same numbers on every platform and in both FMI versions",
                    integer_field!($model, patient.noise_seed)
                ),
                V::parameter(
                    "effortTorque",
                    69,
                    "Peak of the patient's voluntary torque, the same in every trial: effortTorque sin^2(pi s / effortDuration) at the time s into the trial; positive pushes forward along the task line (with the stimulated muscle), negative resists (0: none, the default)",
                    real_field!($model, patient.effort_torque)
                )
                .unit("N.m")
                .range(Some(-10.0), Some(10.0)),
                V::parameter(
                    "effortDuration",
                    70,
                    "Duration of the voluntary effort's rise and fall in each trial (the paper's trial: 10 s); after it, no effort",
                    real_field!($model, patient.effort_duration)
                )
                .unit("s")
                .range(Some(0.0), None),
                V::parameter(
                    "disturbanceTorque",
                    71,
                    "Stationary standard deviation of the random torque, a first-order Gauss-Markov process new in every trial (0: none, the default)",
                    real_field!($model, patient.disturbance_torque)
                )
                .unit("N.m")
                .range(Some(0.0), Some(10.0)),
                V::parameter(
                    "disturbanceBandwidth",
                    72,
                    "Corner frequency of the random torque (its spectrum falls by half at this frequency)",
                    real_field!($model, patient.disturbance_bandwidth)
                )
                .unit("Hz")
                .range(Some(0.0), None),
            ]
        )
    }};
}
pub(crate) use variable_table;
