//! The one stop of a running command, whoever asks for it: a signal (SIGINT, SIGTERM,
//! SIGHUP), the live page's stop button, the terminal's stop key. During `run`,
//! `session` and `simulate` it asks the run to stop as a fault does (the master sees it
//! before the next point or step: safe inputs, fmi2Terminate, the record kept); a
//! second request while stopping is said and ignored, and a run still going after
//! [`STOPPING_GRACE`] is ended. During any other command the process cleans its
//! temporary folders and ends.

use cosim::master::{StopFlag, StopReason, stop};

/// How long a stopping run has, after the first request, to set its safe inputs,
/// terminate its FMUs and keep its record before the process ends regardless.
pub const STOPPING_GRACE: std::time::Duration = std::time::Duration::from_secs(10);

/// End the process now (its temporary folders cleaned, the terminal given back).
pub fn exit_now(status: i32) -> ! {
    crate::terminal::restore();
    cosim::archive::remove_live_folders();
    cosim::output::remove_live_outputs();
    std::process::exit(status);
}

/// Ask the running command to stop, for `reason`.
pub fn request(reason: StopReason) {
    if !stop::armed() {
        cosim::say(&format!("stopped by {reason}"));
        exit_now(reason.exit_status());
    }
    if StopFlag::process().request(reason) {
        cosim::say(&format!(
            "{reason}: stopping the run (safe inputs, every FMU terminated, the record kept)"
        ));
        std::thread::spawn(move || {
            std::thread::sleep(STOPPING_GRACE);
            cosim::say(&format!(
                "{reason}: the run did not stop within {} s; ending the process",
                STOPPING_GRACE.as_secs()
            ));
            exit_now(reason.exit_status());
        });
    } else {
        cosim::say(&format!(
            "{reason}: already stopping; the run's stop is under way"
        ));
    }
}
