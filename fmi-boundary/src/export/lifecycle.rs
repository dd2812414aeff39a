//! What an instance of either API version does with its run in the same way: the part of
//! an instance both keep ([`Run`]: the model, the machine state, the experiment's times,
//! a pending terminate request), and the calls whose logic is the same in FMI 2.0 and
//! FMI 3.0 over it: leaving initialization, terminating, resetting, and saving and
//! restoring an FMU state. Each version's instance lends its fields as a [`Run`]; the
//! version's own machine states are passed in.

use super::snapshots::{SNAPSHOT_FORMAT, Snapshot};
use crate::model::{Fresh, Model};

/// The fields of an instance (FMI 2.0's or FMI 3.0's, machine state type `S`) that both
/// versions use alike, borrowed for one call.
pub(crate) struct Run<'a, M: Model, S> {
    pub(crate) model: &'a mut Fresh<M>,
    pub(crate) state: &'a mut S,
    pub(crate) start_time: &'a mut f64,
    pub(crate) stop_time: &'a mut Option<f64>,
    pub(crate) time: &'a mut f64,
    pub(crate) terminate_requested: &'a mut bool,
}

impl<M: Model, S: Copy> Run<'_, M, S> {
    /// fmi2ExitInitializationMode, fmi3ExitInitializationMode (`function`): the model
    /// leaves initialization for the experiment's times, the instance starts at startTime
    /// in `stepping` (StepComplete, StepMode).
    pub(crate) fn exit_initialization(
        &mut self,
        function: &str,
        stepping: S,
    ) -> Result<(), String> {
        let (start, stop) = (*self.start_time, *self.stop_time);
        self.model
            .change(|m| m.exit_initialization(start, stop))
            .map_err(|e| format!("{function}: {e}"))?;
        *self.time = start;
        *self.state = stepping;
        Ok(())
    }

    /// fmi2Terminate, fmi3Terminate: the model lets go of what it holds (a device, a
    /// port) and the instance is `terminated`.
    pub(crate) fn terminate(&mut self, terminated: S) {
        self.model.change(|m| m.release());
        *self.state = terminated;
    }

    /// fmi2Reset, fmi3Reset: the model let go of and made anew from its defaults, the
    /// experiment's times cleared, the instance `instantiated` again.
    pub(crate) fn reset(&mut self, instantiated: S) {
        self.model.change(|m| m.release());
        *self.model = Fresh::new(M::default());
        *self.state = instantiated;
        *self.start_time = 0.0;
        *self.stop_time = None;
        *self.time = 0.0;
        *self.terminate_requested = false;
    }

    /// fmi2GetFMUstate, fmi3GetFMUState: what the instance is now, under `identity` (the
    /// GUID or the instantiationToken).
    pub(crate) fn snapshot(&self, identity: String) -> Snapshot<M, S> {
        Snapshot {
            format_version: SNAPSHOT_FORMAT,
            guid: identity,
            model: self.model.state().clone(),
            time: *self.time,
            start_time: *self.start_time,
            stop_time: *self.stop_time,
            machine_state: *self.state,
            terminate_requested: *self.terminate_requested,
        }
    }

    /// fmi2SetFMUstate, fmi3SetFMUState: the instance as `snapshot` saved it (the model
    /// told that it was restored).
    pub(crate) fn restore(&mut self, snapshot: &Snapshot<M, S>) {
        let mut model = snapshot.model.clone();
        model.state_restored();
        *self.model = Fresh::new(model);
        *self.time = snapshot.time;
        *self.start_time = snapshot.start_time;
        *self.stop_time = snapshot.stop_time;
        *self.state = snapshot.machine_state;
        *self.terminate_requested = snapshot.terminate_requested;
    }
}
