//! FesStimulator's variable table.

use fmi_boundary::model::Unit;

pub static UNITS: &[Unit] = &[
    Unit::new("s", 0, 0, 1, 0),
    Unit::new("ms", 0, 0, 1, 0).scaled(1e-3),
    Unit::new("us", 0, 0, 1, 0).scaled(1e-6),
];

/// The variable table of the model type `$model`, which the model's `impl Model` passes
/// in, so that this file names nothing of the model it describes and the model's file is
/// the one that ties the two: `static VARIABLES: &[Variable<FesStimulator>] =
/// variable_table!(FesStimulator);`.
macro_rules! variable_table {
    ($model:ty) => {{
        use ::fmi_boundary::model::{Access, Variability, Variable};
        use ::fmi_boundary::{boolean_field, integer_field, real_field, real_output};
        type S = $model;
        type V = Variable<S>;
        const CONTINUOUS: Variability = Variability::Continuous;
        const DISCRETE: Variability = Variability::Discrete;

        &[
            V::parameter("port", 0, "The serial device the RehaStim 2 is on (/dev/ttyUSB0, COM3); opened at fmi2ExitInitializationMode at 460,800 baud, 8 data bits, even parity, 1 stop bit",
                Access::String { get: |m| m.port.as_str(), set: Some(|m, v| m.port = v.to_string()) }),
            V::parameter("channel", 1, "The channel (1-8) stimulated with the positive stimulation", integer_field!(S, channel))
                .range(Some(1.0), Some(8.0)),
            V::parameter("antagonistChannel", 2, "The antagonist's channel (1-8), stimulated with the negative stimulation; 0 for none (negative stimulation is then no pulse)",
                integer_field!(S, antagonist_channel)).range(Some(0.0), Some(8.0)),
            V::parameter("current", 3, "The pulses' current for the session (mA); refused above maxCurrent", integer_field!(S, current))
                .range(Some(0.0), Some(130.0)),
            V::parameter("maxCurrent", 4, "The clinician's limit on current (mA), at most the device's 130 mA", integer_field!(S, max_current))
                .range(Some(0.0), Some(130.0)),
            V::parameter("maxPulseWidth", 5, "The pulse width of stimulation 1, the whole normalised pulse width of the muscle (us, 20 to the device's 500)",
                real_field!(S, max_pulse_width)).unit("us").range(Some(20.0), Some(500.0)),
            V::parameter("stimulationInterval", 6, "The main stimulation interval, 1 / pulse frequency (ms, 8 to 1025 in steps of 0.5)",
                real_field!(S, stimulation_interval)).unit("ms").range(Some(8.0), Some(1025.0)),
            V::parameter("answerTimeout", 7, "How long the device has to acknowledge a command before the step fails with deviceState 3 (s)",
                real_field!(S, answer_timeout)).unit("s").range(Some(0.0), Some(10.0)),
            V::parameter("initTimeout", 8, "How long the device has to send its Init after the port is opened (s)",
                real_field!(S, init_timeout)).unit("s").range(Some(0.0), Some(60.0)),
            V::parameter("realTimeFactor", 9, "How many times faster than the wall clock simulated time may reach the device: 1 at a patient; up to 10 only against an emulator. A step that arrives more than 20 ms before its time on the stimulator's own clock (started at the first step) is refused with stimulation stopped; so is one that comes more than 0.75 s after the previous step ended (the device's own watchdog stops it after about 1 s)",
                real_field!(S, real_time_factor)).range(Some(1.0), Some(10.0)),
            V::input("stimulation", 10, CONTINUOUS, "From the controller: the normalised pulse width in [0, 1] (its stimulation with linearisation on, for the whole muscle); pulse width = stimulation x maxPulseWidth, none below the device's 20 us; negative: none, or the antagonist's; beyond 1, or not finite: stimulation stopped and an error",
                real_field!(S, stimulation)),
            V::input("enable", 11, DISCRETE, "The operator's switch: false stops stimulation (StopChannelListMode) at that step; true again starts it anew",
                boolean_field!(S, enable)),
            V::output("pulseWidth", 20, DISCRETE, "The pulse width sent to channel by the last step (us)", real_output!(S, pulse_width)).unit("us"),
            V::output("antagonistPulseWidth", 21, DISCRETE, "The pulse width sent to antagonistChannel by the last step (us)",
                real_output!(S, antagonist_pulse_width)).unit("us"),
            V::output("stimulating", 22, DISCRETE, "Whether the last step sent a pulse width above 0",
                Access::Boolean { get: |m| m.is_stimulating(), set: None }),
            V::output("deviceState", 23, DISCRETE, "0 ready, 1 stimulating, 2 stopped (enable false, a refused input, fmi2Terminate, fmi2Reset), 3 no answer, 4 electrode error, 5 protocol error, 6 device error (emergency switch, stimulation module), 7 not connected (before fmi2ExitInitializationMode)",
                Access::Integer { get: |m| m.device_state as i32, set: None }),
        ]
    }};
}
pub(crate) use variable_table;
