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

pub static VARIABLES: &[V] = &[
    V::input("stimulation", 0, Variability::Continuous,
        "W_PD: stimulation from the controller (pulse-width duty, dimensionless), held over each step",
        real_field!(FesPlant, stimulation)),
    V::input("reset", 0, Variability::Discrete,
        "While true over a step, the arm is returned to rest at the start of the task line by the end of that step (the reset of the reset-test-run trials)",
        boolean_field!(FesPlant, reset)),
    V::output("position", 1, Variability::Continuous,
        "Displacement along the task line (the plant output of eqs 2 and 4)", read(|m| m.position())).unit("m"),
    V::output("velocity", 2, Variability::Continuous, "Velocity along the task line", read(|m| m.velocity())).unit("m/s"),
    V::output("torque", 3, Variability::Continuous,
        "T_beta: muscle activation produced by the stimulation (eq 5.7)", read(|m| m.torque())).unit("N.m"),
    V::parameter("m_f", 10, "Mass of forearm (Table 1)", real_field!(FesPlant, arm_robot.forearm_mass)).unit("kg"),
    V::parameter("l_f1", 11, "Length of forearm from the olecranon joint to the forearm centre of gravity (Table 1)",
        real_field!(FesPlant, arm_robot.forearm_length_to_centre)).unit("m"),
    V::parameter("l_f2", 12, "Length of forearm from the centre of gravity to the thumb web (Table 1)",
        real_field!(FesPlant, arm_robot.forearm_length_from_centre)).unit("m"),
    V::parameter("l_u1", 13, "Length of upper arm from the shoulder joint to its centre of gravity (Table 1; not used by eq 3)",
        real_field!(FesPlant, arm_robot.upper_arm_length_to_centre)).unit("m"),
    V::parameter("l_u2", 14, "Length of upper arm from its centre of gravity to the olecranon (Table 1; not used by eq 3)",
        real_field!(FesPlant, arm_robot.upper_arm_length_from_centre)).unit("m"),
    V::parameter("I_f", 15, "Inertia of forearm (Table 1)", real_field!(FesPlant, arm_robot.forearm_inertia)).unit("kg.m2"),
    V::parameter("I_e", 16, "Moment of forearm (Table 1)", real_field!(FesPlant, arm_robot.forearm_moment)).unit("kg.m2"),
    V::parameter("gamma", 17, "Constrained forearm elevation angle (Table 1)", real_field!(FesPlant, arm_robot.elevation_angle)).unit("rad"),
    V::parameter("elbowAngle", 18, "Elbow angle at which eq 3's c_f is evaluated", real_field!(FesPlant, arm_robot.elbow_angle)).unit("rad"),
    V::parameter("K_M2", 19, "Robot end-effector virtual mass gain; the default makes b_a3 + K_M2 = 0.5571 (eq 4)",
        real_field!(FesPlant, arm_robot.virtual_mass)).unit("kg.m2"),
    V::parameter("K_B2", 20, "Robot end-effector virtual damping gain; the default 5.78 is eq 4's",
        real_field!(FesPlant, arm_robot.virtual_damping)).unit("N.m.s"),
    V::parameter("wn", 21, "Muscle natural frequency; the default sqrt(7.129) is eq 5.8's",
        real_field!(FesPlant, muscle.natural_frequency)).unit("rad/s"),
    V::parameter("zeta", 22, "Muscle damping ratio; the default 1 gives eq 5.8's 5.34 = 2 zeta wn",
        real_field!(FesPlant, muscle.damping_ratio)),
    V::calculated_parameter("b_a3", 30, "Eq 3: m_f l_f1^2 + I_f + I_e (sin gamma / (1 - cos^2 elbowAngle cos^2 gamma))^2",
        read(|m| m.arm_robot.b_a3())).unit("kg.m2"),
    V::calculated_parameter("inertia", 31, "Total inertia b_a3 + K_M2, the s^2 coefficient of eq 2 (0.5571 in eq 4)",
        read(|m| m.arm_robot.total_inertia())).unit("kg.m2"),
];
