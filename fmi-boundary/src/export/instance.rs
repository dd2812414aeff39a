//! One FMU instance: the model, its state and logger, the value-reference index, and the
//! snapshots of fmi2GetFMUstate.

use super::*;

/// The layout of a serialized FMU state (fmi2SerializeFMUstate): raised whenever the
/// snapshot's fields change, so that an old state is refused with a message instead of
/// being misread.
pub const SNAPSHOT_FORMAT: u32 = 1;

/// The part of a serialized state read before the rest, to refuse other formats clearly.
#[derive(Deserialize)]
pub(crate) struct SnapshotHeader {
    pub(crate) format_version: Option<u32>,
}

/// What fmi2GetFMUstate saves: the model (with its learning memory) and the
/// instance's time and state.
#[derive(Clone, Serialize, Deserialize)]
#[serde(bound = "M: Model")]
pub(crate) struct Snapshot<M: Model> {
    /// [`SNAPSHOT_FORMAT`]: a serialized state of another layout is refused by name
    pub(crate) format_version: u32,
    pub(crate) guid: String,
    pub(crate) model: M,
    pub(crate) time: f64,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) machine_state: MachineState,
    pub(crate) terminate_requested: bool,
}

/// One FMU instance: the model and what the FMI layer needs around it.
pub struct ModelInstance<M: Model> {
    pub(crate) model: Fresh<M>,
    pub(crate) state: MachineState,
    pub(crate) name: CString,
    pub(crate) logger: fmi2CallbackLogger,
    pub(crate) environment: fmi2ComponentEnvironment,
    pub(crate) log_events: bool,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) time: f64,
    pub(crate) terminate_requested: bool,
    /// value reference -> row of the variable table, one map per base type
    pub(crate) index: [Vec<Option<&'static Variable<M>>>; 4],
    pub(crate) snapshots: HashSet<usize>,
    pub(crate) events: Events,
}

/// The slot of a type in the value-reference index: an enumeration is read and
/// written as an Integer (FMI 2.0), and this layer has no String variables (slot 3,
/// always empty).
#[inline]
pub(crate) fn type_slot(t: VariableType) -> usize {
    match t {
        VariableType::Real => 0,
        VariableType::Integer | VariableType::Enumeration => 1,
        VariableType::Boolean => 2,
        VariableType::String => 3,
    }
}

impl<M: Model> ModelInstance<M> {
    pub(crate) fn log(&self, status: fmi2Status, category: &str, message: &str) {
        if let Some(logger) = self.logger {
            let message = CString::new(message.replace('\0', " ")).unwrap_or_default();
            let category = CString::new(category).unwrap_or_default();
            // The message goes as an argument of "%s", never as the format itself.
            unsafe {
                logger(
                    self.environment,
                    self.name.as_ptr(),
                    status,
                    category.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                )
            };
        }
    }

    pub(crate) fn log_error(&self, message: &str) {
        self.log(ERROR, "logStatusError", message);
    }

    pub(crate) fn enter_error(&mut self) {
        self.state = MachineState::Error;
        self.model.change(|m| m.fail_safe());
    }

    /// After fmi2Set*: a parameter set before initialisation ends may change outputs
    /// that derive from it (see [`Model::parameters_changed`]).
    #[inline]
    pub(crate) fn after_set(&mut self, parameter: bool) {
        if parameter
            && matches!(
                self.state,
                MachineState::Instantiated | MachineState::InitializationMode
            )
        {
            self.model.change(|m| m.parameters_changed());
        }
    }

    pub(crate) fn flush_events(&mut self) {
        let messages = std::mem::take(&mut self.events.messages);
        for message in &messages {
            self.log(OK, "logEvents", message);
        }
    }

    #[inline]
    pub(crate) fn variable(
        &self,
        base_type: VariableType,
        vr: fmi2ValueReference,
    ) -> Result<&'static Variable<M>, String> {
        match self.index[type_slot(base_type)].get(vr as usize) {
            Some(Some(variable)) => Ok(variable),
            _ => Err(self.unknown_variable(base_type, vr)),
        }
    }

    #[cold]
    #[inline(never)]
    fn unknown_variable(&self, base_type: VariableType, vr: fmi2ValueReference) -> String {
        let other = [
            VariableType::Real,
            VariableType::Integer,
            VariableType::Boolean,
        ]
        .into_iter()
        .find_map(|t| {
            self.index[type_slot(t)]
                .get(vr as usize)
                .copied()
                .flatten()
                .map(|v| (t, v))
        });
        match other {
            Some((t, v)) => format!(
                "value reference {vr} is a {} variable ({}), not {}",
                t.name(),
                v.name,
                base_type.name()
            ),
            None => format!("unknown {} value reference {vr}", base_type.name()),
        }
    }

    #[inline]
    pub(crate) fn check_settable(&self, variable: &Variable<M>) -> Result<(), String> {
        if variable.causality == Causality::Input {
            return Ok(());
        }
        self.check_settable_other(variable)
    }

    #[inline(never)]
    fn check_settable_other(&self, variable: &Variable<M>) -> Result<(), String> {
        let allowed = match variable.causality {
            Causality::Input => true,
            Causality::Parameter => match variable.variability {
                Variability::Tunable => true,
                _ => matches!(
                    self.state,
                    MachineState::Instantiated | MachineState::InitializationMode
                ),
            },
            Causality::CalculatedParameter | Causality::Output => {
                return Err(format!(
                    "{} is a {} and cannot be set",
                    variable.name,
                    if variable.causality == Causality::Output {
                        "calculated output"
                    } else {
                        "calculated parameter"
                    }
                ));
            }
            Causality::Local | Causality::Independent => {
                return Err(format!(
                    "{} is {} and cannot be set",
                    variable.name, variable.causality
                ));
            }
        };
        if allowed {
            Ok(())
        } else {
            Err(format!(
                "{} is a fixed parameter and can only be set before fmi2ExitInitializationMode",
                variable.name
            ))
        }
    }

    pub(crate) fn snapshot(&self) -> Snapshot<M> {
        Snapshot {
            format_version: SNAPSHOT_FORMAT,
            guid: crate::description::guid::<M>(),
            model: self.model.state().clone(),
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
            machine_state: self.state,
            terminate_requested: self.terminate_requested,
        }
    }

    pub(crate) fn restore(&mut self, snapshot: &Snapshot<M>) {
        self.model = Fresh::new(snapshot.model.clone());
        self.time = snapshot.time;
        self.start_time = snapshot.start_time;
        self.stop_time = snapshot.stop_time;
        self.state = snapshot.machine_state;
        self.terminate_requested = snapshot.terminate_requested;
    }
}
