//! FesController's variable table: names, value references, causality, units, descriptions.

use fmi_boundary::model::Unit;

/// The controller's own units, then those of the plant parameters its nominal model repeats.
pub static UNITS: &[Unit] = &[
    Unit::new("m", 0, 1, 0, 0).displayed_as("mm", 1000.0),
    Unit::new("m/s", 0, 1, -1, 0).displayed_as("mm/s", 1000.0),
    Unit::new("s", 0, 0, 1, 0),
    Unit::new("Hz", 0, 0, -1, 0),
    Unit::new("kg", 1, 0, 0, 0),
    Unit::new("rad", 0, 0, 0, 1).displayed_as("deg", 180.0 / std::f64::consts::PI),
    Unit::new("rad/s", 0, 0, -1, 1).displayed_as("deg/s", 180.0 / std::f64::consts::PI),
    Unit::new("kg.m2", 1, 2, 0, 0),
    Unit::new("N.m.s", 1, 2, -1, 0),
    Unit::new("N.m", 1, 2, -2, 0),
];

/// The variable table of the model type `$model`, which the model's `impl Model` passes
/// in, so that this file names nothing of the model it describes and the model's file is
/// the one that ties the two: `static VARIABLES: &[Variable<FesController>] =
/// variable_table!(FesController);`.
macro_rules! variable_table {
    ($model:ty) => {{
        use ::fmi_boundary::model::{Access, Variability, Variable};
        use ::fmi_boundary::{integer_field, real_field, real_output};
        type C = $model;
        type V = Variable<C>;
        const CONTINUOUS: Variability = Variability::Continuous;
        const DISCRETE: Variability = Variability::Discrete;
        const ON_POSITION: &[&str] = &["position"];
        /// With the linearisation on, the stimulation follows F_ma of the measured velocity too.
        const ON_MEASUREMENT: &[&str] = &["position", "velocity"];
        const NON_NEGATIVE: Option<f64> = Some(0.0);
        /// The task plane of an upper-limb robot: a few metres at most either way.
        const TASK_PLANE_MIN: Option<f64> = Some(-10.0);
        const TASK_PLANE_MAX: Option<f64> = Some(10.0);

        fes_plant::plant_parameter_table!(C, [parameters.plant_model], "plantModel.",
            "The controller's nominal model of the plant (used by feedthrough = 1, learningLaw 1 to 3 and the linearisation; defaults as the plant's): ", 200, [
            V::input("position", 0, CONTINUOUS, "Plant displacement along the task line (y_k)", real_field!(C, position)).unit("m"),
            V::input("velocity", 1, CONTINUOUS,
                "Plant velocity along the task line; its magnitude is the resultant velocity r_i of eqs 15-17",
                real_field!(C, velocity)).unit("m/s"),
            V::output("stimulation", 10, CONTINUOUS,
                "To the muscle: W_PD, the PD output after SAT (eq 19) clamped to +-maxStimulation, 0 after an error and during a rest; with linearisation on, the normalised pulse width in [0, min(1, maxStimulation)] that the nominal Hill muscle turns into W_PD (eq 5.6)",
                real_output!(C, cached.outputs.stimulation)).depends_on(ON_MEASUREMENT),
            V::output("pdOutput", 11, CONTINUOUS, "u_pd: the lead/PD output before SAT", real_output!(C, cached.outputs.pd_output))
                .depends_on(ON_POSITION),
            V::output("reference", 12, CONTINUOUS, "y_d: the reference displacement along the task line",
                real_output!(C, cached.outputs.reference)).unit("m"),
            V::output("learnedOffset", 13, CONTINUOUS, "U_k: the P-ILC feed-forward added to the reference of the feedback loop",
                real_output!(C, cached.outputs.learned_offset)).unit("m"),
            V::output("constraint", 14, DISCRETE,
                "V: the SAT level on the PD output in force (maxStimulation while no constraint is applied)",
                real_output!(C, cached.outputs.constraint)),
            V::output("constraintApplied", 15, DISCRETE, "Whether the learning velocity constraint's SAT is applied in this trial",
                Access::Boolean { get: |m| m.cached.outputs.constraint_applied, set: None }),
            V::output("trial", 16, DISCRETE, "Index of the current trial, from 0",
                Access::Integer { get: |m| m.runtime.trial() as i32, set: None }),
            V::output("resetPlant", 17, DISCRETE, "True during the last step of each trial, in which the plant must return to rest, and through the rest that follows it (restDuration)",
                Access::Boolean { get: |m| m.runtime.holds_plant(), set: None }),
            V::output("identifiedVelocityLimit", 18, DISCRETE,
                "r_max: the patient-specific maximum velocity (identified in trial 0 or given); 0 until known",
                real_output!(C, runtime.identified_velocity_limit)).unit("m/s"),
            V::output("initialConstraint", 19, DISCRETE,
                "V_0: the initial constraint (peak |PD output| of trial 0, or given); 0 until known",
                real_output!(C, runtime.identified_initial_constraint)),
            V::output("referenceX", 20, CONTINUOUS, "Task-plane x of the reference point", real_output!(C, cached.reference_point.0)).unit("m"),
            V::output("referenceY", 21, CONTINUOUS, "Task-plane y of the reference point", real_output!(C, cached.reference_point.1)).unit("m"),
            V::output("plantX", 22, CONTINUOUS, "Task-plane x of the plant's point on the line", real_output!(C, cached.plant_point.0))
                .unit("m").depends_on(ON_POSITION),
            V::output("plantY", 23, CONTINUOUS, "Task-plane y of the plant's point on the line", real_output!(C, cached.plant_point.1))
                .unit("m").depends_on(ON_POSITION),
            V::output("torqueDemand", 24, CONTINUOUS,
                "W_PD: the PD output after SAT and the +-maxStimulation limit, the torque asked of the (linearised) muscle; equals stimulation while linearisation is off",
                real_output!(C, cached.outputs.torque_demand)).unit("N.m").depends_on(ON_POSITION),
            V::output("resting", 25, DISCRETE,
                "True during the rest after a trial's reset step (restDuration): no stimulation, the muscle recovers; not part of the trial's metrics",
                Access::Boolean { get: |m| m.runtime.is_resting(), set: None }),
            V::structural_parameter("samplesPerTrial", 30,
                "FMI 3.0: the samples of a trial, S + 1 = trialDuration / communicationStep + 1 (201 by default): the size of the arrays below; it must agree with trialDuration and communicationStep (checked at fmi3ExitInitializationMode)",
                Access::UInt64 { get: |m| m.samples_per_trial(), set: Some(|m, v| m.parameters.samples_per_trial = Some(v)) })
                .range(Some(2.0), Some(1_000_001.0)),
            V::output("trialLearnedOffset", 31, DISCRETE,
                "FMI 3.0: U over the samples of the trial in progress; after a trial's reset step, the U learned for the next trial. Read it after the last trial of a session and give it to the next session's initialLearnedOffset to carry the learning on",
                Access::RealArray { get: |m| m.trial_learned_offset(), set: None, dimension: "samplesPerTrial" }).unit("m"),
            V::output("trialConstraint", 32, DISCRETE,
                "FMI 3.0: V over the trial's samples (the peak rule's level at every sample); 0 until the constraint is known (mode 2, after trial 0). Carried on through initialConstraintProfile, with identifiedVelocityLimit as velocityLimit",
                Access::RealArray { get: |m| m.trial_constraint(), set: None, dimension: "samplesPerTrial" }),
            V::parameter("initialLearnedOffset", 130,
                "FMI 3.0: U_0, the learned offset of the first trial (a previous session's trialLearnedOffset); zeros by default (the paper's start)",
                Access::RealArray { get: |m| m.initial_learned_offset(), set: Some(|m, v| m.parameters.initial_learned_offset = v.to_vec()), dimension: "samplesPerTrial" })
                .unit("m").range(TASK_PLANE_MIN, TASK_PLANE_MAX),
            V::parameter("initialConstraintProfile", 131,
                "FMI 3.0: V_0 over the samples (a previous session's trialConstraint); all zeros (the default): none, V_0 identified in trial 0 or initialConstraintGiven. When given, velocityLimit must be given too",
                Access::RealArray { get: |m| m.initial_constraint_profile(), set: Some(|m, v| m.parameters.initial_constraint_profile = v.to_vec()), dimension: "samplesPerTrial" })
                .range(NON_NEGATIVE, None),
            V::parameter("mode", 100, "0: PD only; 1: PD + P-ILC; 2: PD + P-ILC + learning velocity constraint",
                integer_field!(C, parameters.mode)).range(NON_NEGATIVE, Some(2.0)),
            V::parameter("Kp", 101, "Proportional gain of the lead compensator (eq 6); 10 from eq 9",
                real_field!(C, parameters.gains.kp)).range(NON_NEGATIVE, None),
            V::parameter("Kd", 102, "Derivative gain; tau = Kd/Kp (eq 7); 2 from eq 9",
                real_field!(C, parameters.gains.kd)).range(NON_NEGATIVE, None),
            V::parameter("varpi", 103, "Lead ratio 0 < varpi < 1 (eq 7); 0.05 from eq 9",
                real_field!(C, parameters.gains.varpi)).range(NON_NEGATIVE, Some(1.0)),
            V::parameter("leadDiscretisation", 104, "0: bilinear (Tustin) at the communication step; 1: exact zero-order hold",
                integer_field!(C, parameters.lead_discretisation)).range(NON_NEGATIVE, Some(1.0)),
            V::parameter("L", 105, "P-ILC proportional learning gain (eq 10)",
                real_field!(C, parameters.learning_gain)).range(NON_NEGATIVE, Some(2.0)),
            V::parameter("qFilter", 106,
                "Q of eq 10: 0 none (Q = 1); 1 causal first-order low-pass (eq 13); 2 zero-phase (forward-backward)",
                integer_field!(C, parameters.q_filter)).range(NON_NEGATIVE, Some(2.0)),
            V::parameter("qCutoff", 107, "Cutoff of the Q filter (eq 12: 0.40 Hz)",
                real_field!(C, parameters.q_cutoff)).unit("Hz").range(NON_NEGATIVE, None),
            V::parameter("phaseLead", 108, "m: learn from e_k(t + m h) (phase-lead ILC, the paper's ref 14); default 0",
                integer_field!(C, parameters.phase_lead)).range(NON_NEGATIVE, None),
            V::parameter("constraintUpdate", 109,
                "Update of V: 0 peak (scalar, tightens when violated); 1 paper (eqs 15, 17, 18 as printed)",
                integer_field!(C, parameters.constraint_update)).range(NON_NEGATIVE, Some(1.0)),
            V::parameter("psi", 110, "Slow derivative learning gain psi of eq 15 (the paper gives none)",
                real_field!(C, parameters.psi)).range(NON_NEGATIVE, None),
            V::parameter("velocityLimit", 111, "r_max; 0 identifies it as the peak |velocity| of trial 0 under PD alone",
                real_field!(C, parameters.velocity_limit)).unit("m/s").range(NON_NEGATIVE, None),
            V::parameter("initialConstraintGiven", 112, "V_0; 0 identifies it as the peak |PD output| of trial 0",
                real_field!(C, parameters.initial_constraint)).range(NON_NEGATIVE, None),
            V::parameter("maxStimulation", 113, "Hard limit on |stimulation|: what the stimulator may ever deliver",
                real_field!(C, parameters.max_stimulation)).range(NON_NEGATIVE, None),
            V::parameter("trialDuration", 114, "Duration of the task in each trial (a trial lasts trialDuration + communicationStep)",
                real_field!(C, parameters.trial_duration)).unit("s").range(NON_NEGATIVE, None),
            V::parameter("communicationStep", 115, "The fixed communication step h the controller runs at; must divide trialDuration",
                real_field!(C, parameters.communication_step)).unit("s").range(NON_NEGATIVE, None),
            V::parameter("startX", 116, "Task-plane x of the line's start point (eqs 20-22)", real_field!(C, parameters.start_x)).unit("m").range(TASK_PLANE_MIN, TASK_PLANE_MAX),
            V::parameter("startY", 117, "Task-plane y of the line's start point", real_field!(C, parameters.start_y)).unit("m").range(TASK_PLANE_MIN, TASK_PLANE_MAX),
            V::parameter("endX", 118, "Task-plane x of the line's end point", real_field!(C, parameters.end_x)).unit("m").range(TASK_PLANE_MIN, TASK_PLANE_MAX),
            V::parameter("endY", 119, "Task-plane y of the line's end point", real_field!(C, parameters.end_y)).unit("m").range(TASK_PLANE_MIN, TASK_PLANE_MAX),
            V::parameter("referenceProfile", 120, "0: constant velocity (ramp); 1: minimum jerk",
                integer_field!(C, parameters.reference_profile)).range(NON_NEGATIVE, Some(1.0)),
            V::parameter("feedthrough", 121,
                "When stimulation is computed. 0 direct: from position at the same communication point (the paper's loop; needs a master that orders the exchange by the declared dependency). 1 predicted: at the end of fmi2DoStep, from the inputs of the step's start and a one-step position prediction by the plantModel.* parameters (ordering-independent; equal to 0 with the nominal model). 2 delayed: at the end of fmi2DoStep, the output for the inputs of the step's start (ordering-independent; a one-sample computation delay)",
                integer_field!(C, parameters.feedthrough)).range(NON_NEGATIVE, Some(2.0)),
            V::parameter("learningLaw", 122,
                "The learning law between trials (mode >= 1). 0 P-ILC (eq 10, the paper's); 1 norm-optimal ILC: dU minimises errorWeight |e_next|^2 + changeWeight |dU|^2 + stimulationChangeWeight |G_s dU|^2 over the lifted (trial-long) model of the nominal loop (plantModel.*); 2 gradient ILC: dU = gradientStep G^T e; 3 the norm-optimal objective subject to |stimulation| <= maxStimulation and |velocity| <= velocityLimit (else trial 0's peak), predicted by the lifted model, a quadratic programme solved by a dual active-set method on a Hessian factored once. 1 to 3 need feedthrough 0 or 1",
                integer_field!(C, parameters.learning_law)).range(NON_NEGATIVE, Some(3.0)),
            V::parameter("errorWeight", 123, "q: weight of the next trial's predicted tracking error (learningLaw 1 and 3)",
                real_field!(C, parameters.weights.error)).range(NON_NEGATIVE, None),
            V::parameter("changeWeight", 124, "r: weight of the change of the learned offset (learningLaw 1 and 3; 1/m2 relative to errorWeight)",
                real_field!(C, parameters.weights.change)).range(NON_NEGATIVE, None),
            V::parameter("stimulationChangeWeight", 125, "s: weight of the change of the stimulation it asks for (learningLaw 1 and 3)",
                real_field!(C, parameters.weights.stimulation_change)).range(NON_NEGATIVE, None),
            V::parameter("gradientStep", 126, "beta: the gradient law's step (learningLaw 2); monotonic below 2 / sigma_max(G)^2 (fes-ilc convergence)",
                real_field!(C, parameters.weights.gradient_step)).range(NON_NEGATIVE, None),
            V::parameter("linearisation", 127,
                "The inverse-dynamics linearisation of eq 5.6 after SAT: stimulation = H_irc^-1((W_PD - F_mp) / F_ma) with the nominal model's Hill parameters (plantModel.a1 ... plantModel.passiveTorque) at the measured position and velocity, for a Hill plant (muscleModel = 1)",
                fmi_boundary::boolean_field!(C, parameters.linearisation)),
            V::parameter("restDuration", 128,
                "Rest after each trial's reset step (a whole number of communication steps): stimulation 0, resetPlant held, the muscle recovers; 0 (the default) is the paper's sequence",
                real_field!(C, parameters.rest_duration)).unit("s").range(NON_NEGATIVE, None),
            V::parameter("updateDeadline", 129,
                "The wall-clock time a constrained update (learningLaw 3) may take before it is left for the next trial, logged (s); 0 (the default): none, only the counted work budget of 2 million multiply-adds, so that results are the same on every machine. At the rig: 5 % of h",
                real_field!(C, parameters.update_deadline)).unit("s").range(NON_NEGATIVE, None),
            V::parameter("identificationExcitation", 132,
                "RMS of a multisine added to the torque demand in the first trial only (after SAT, before the +-maxStimulation limit), so that the trial identifies the patient (fes-ilc identify): 12 sines from excitationLowestFrequency to 16 rad/s, log-spaced, Schroeder phases, each of amplitude identificationExcitation / sqrt(6), faded in and out over the first and last second; 0 (the default): none, the paper's trial 1",
                real_field!(C, parameters.identification_excitation)).range(Some(0.0), Some(10.0)),
            V::parameter("excitationLowestFrequency", 133,
                "The lowest frequency of the first trial's multisine (identificationExcitation); the highest is 16 rad/s",
                real_field!(C, parameters.excitation_lowest_frequency)).unit("rad/s").range(Some(0.0), Some(16.0)),
            V::parameter("excitationVelocityLimit", 134,
                "The safe velocity of the first trial's excitation: the excitation is scaled by 1 - |velocity| / excitationVelocityLimit at each point (the measured velocity), and from the first point whose |velocity| exceeds the limit it stops for the rest of the trial (the PD goes on); 0.1 m/s, 3.5 times the paper's reference speed",
                real_field!(C, parameters.excitation_velocity_limit)).unit("m/s").range(Some(0.0), None),
        ], [])
    }};
}
pub(crate) use variable_table;
