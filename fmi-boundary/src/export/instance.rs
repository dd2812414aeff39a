//! One FMU instance: the model, its state and logger, the value-reference index, and the
//! snapshots of fmi2GetFMUstate.

use crate::model::{
    Access, Causality, Events, Field, Fresh, Model, Variability, Variable, VariableType,
};
use crate::sys::*;
use std::ffi::CString;

use super::lifecycle::Run;
use super::snapshots::{Snapshot, Snapshots};
use super::state::MachineState;
use super::status::{ERROR, OK, WARNING};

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
    /// value reference -> variable, one table per base type
    pub(crate) index: Index<M>,
    pub(crate) snapshots: Snapshots<M, MachineState>,
    pub(crate) events: Events,
    /// what the last fmi2GetString handed out, valid until the next one
    pub(crate) strings_out: Vec<CString>,
}

/// One variable as fmi2Set* of its type uses it (and fmi2Get* on a failure, for its
/// name), resolved once at fmi2Instantiate from the variable table: its setter, whether
/// it is an input (an input may be set in every state fmi2Set* is allowed in, and sets
/// no parameter), and its declared range (the finite extremes where none is declared).
pub(crate) struct Slot<M: 'static, T> {
    pub(crate) set: Option<fn(&mut M, T)>,
    pub(crate) input: bool,
    pub(crate) min: f64,
    pub(crate) max: f64,
    pub(crate) variable: &'static Variable<M>,
}

/// Value reference -> variable, one table per base type (an enumeration is read and
/// written as an Integer in FMI 2.0).
pub(crate) struct Index<M: 'static> {
    pub(crate) reals: Vec<Option<Slot<M, f64>>>,
    pub(crate) integers: Vec<Option<Slot<M, i32>>>,
    pub(crate) booleans: Vec<Option<Slot<M, bool>>>,
    /// the getters, densely by value reference beside the slots, for fmi2Get*'s loop
    pub(crate) real_getters: Vec<Getter<M, f64>>,
    pub(crate) integer_getters: Vec<Getter<M, i32>>,
    pub(crate) boolean_getters: Vec<Getter<M, bool>>,
    /// the Real variables that are fields of the model, densely by value reference
    /// ([`Field::NONE`] for the others and where no Real variable is), so that
    /// fmi2GetReal reads a batch of fields without a call
    pub(crate) real_fields: Vec<Field<M, f64>>,
    /// the String variables by value reference
    pub(crate) strings: Vec<Option<&'static Variable<M>>>,
}

/// A value reference's getter in [`Index`], None where no variable of the type has it.
pub(crate) type Getter<M, T> = Option<fn(&M) -> T>;

/// A variable's slot and getter at its value reference in the tables of its type.
fn place<M, T>(
    slots: &mut Vec<Option<Slot<M, T>>>,
    getters: &mut Vec<Getter<M, T>>,
    variable: &'static Variable<M>,
    get: fn(&M) -> T,
    set: Option<fn(&mut M, T)>,
) {
    let vr = variable.value_reference as usize;
    if slots.len() <= vr {
        slots.resize_with(vr + 1, || None);
        getters.resize(vr + 1, None);
    }
    getters[vr] = Some(get);
    slots[vr] = Some(Slot {
        set,
        input: variable.causality == Causality::Input,
        // without a declared bound, the largest finite numbers: infinities and NaN fail
        // the two comparisons of a range check like values outside declared bounds
        // (a declared infinite bound is taken as the finite extreme too)
        min: variable.min.unwrap_or(f64::MIN).max(f64::MIN),
        max: variable.max.unwrap_or(f64::MAX).min(f64::MAX),
        variable,
    });
}

/// The fields of the Real variables by value reference.
fn real_fields<M>(variables: &'static [Variable<M>]) -> Vec<Field<M, f64>> {
    let mut table = Vec::new();
    for variable in crate::model::fmi2_variables(variables) {
        if let Access::Real {
            field: Some(field), ..
        } = variable.access
        {
            let vr = variable.value_reference as usize;
            if table.len() <= vr {
                table.resize(vr + 1, Field::NONE);
            }
            table[vr] = field;
        }
    }
    table
}

impl<M: Model> Index<M> {
    pub(crate) fn new(variables: &'static [Variable<M>]) -> Index<M> {
        let mut index = Index {
            reals: Vec::new(),
            integers: Vec::new(),
            booleans: Vec::new(),
            real_getters: Vec::new(),
            integer_getters: Vec::new(),
            boolean_getters: Vec::new(),
            real_fields: real_fields(variables),
            strings: Vec::new(),
        };
        for variable in crate::model::fmi2_variables(variables) {
            let i = &mut index;
            match variable.access {
                Access::Real { get, set, .. } => {
                    place(&mut i.reals, &mut i.real_getters, variable, get, set)
                }
                Access::Integer { get, set, .. } => {
                    place(&mut i.integers, &mut i.integer_getters, variable, get, set)
                }
                Access::Boolean { get, set, .. } => {
                    place(&mut i.booleans, &mut i.boolean_getters, variable, get, set)
                }
                Access::String { .. } => {
                    let vr = variable.value_reference as usize;
                    if i.strings.len() <= vr {
                        i.strings.resize(vr + 1, None);
                    }
                    i.strings[vr] = Some(variable);
                }
                // FMI 3.0-only rows, left out above
                Access::UInt64 { .. } | Access::RealArray { .. } => {}
            }
        }
        index
    }

    fn find(
        &self,
        base_type: VariableType,
        vr: fmi2ValueReference,
    ) -> Option<&'static Variable<M>> {
        fn variable<M, T>(
            table: &[Option<Slot<M, T>>],
            vr: fmi2ValueReference,
        ) -> Option<&'static Variable<M>> {
            table.get(vr as usize)?.as_ref().map(|s| s.variable)
        }
        match base_type {
            VariableType::Real => variable(&self.reals, vr),
            VariableType::Integer | VariableType::Enumeration => variable(&self.integers, vr),
            VariableType::Boolean => variable(&self.booleans, vr),
            VariableType::String => self.strings.get(vr as usize).copied().flatten(),
        }
    }

    /// The message for a value reference that no variable of `base_type` has.
    #[cold]
    #[inline(never)]
    pub(crate) fn unknown(&self, base_type: VariableType, vr: fmi2ValueReference) -> String {
        let other = [
            VariableType::Real,
            VariableType::Integer,
            VariableType::Boolean,
            VariableType::String,
        ]
        .into_iter()
        .find_map(|t| self.find(t, vr).map(|v| (t, v)));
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
        let warnings = std::mem::take(&mut self.events.warnings);
        for message in &warnings {
            self.log(WARNING, "logStatusWarning", message);
        }
    }

    /// Whether a variable that is not an input may be set now (inputs always may where
    /// fmi2Set* is allowed): tunable parameters always, fixed ones before initialisation
    /// ends, calculated variables never.
    #[inline(never)]
    pub(crate) fn check_settable(&self, variable: &Variable<M>) -> Result<(), String> {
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
            Causality::Local | Causality::Independent | Causality::StructuralParameter => {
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

    /// The fields both API versions use alike, lent for one call.
    pub(crate) fn run(&mut self) -> Run<'_, M, MachineState> {
        Run {
            model: &mut self.model,
            state: &mut self.state,
            start_time: &mut self.start_time,
            stop_time: &mut self.stop_time,
            time: &mut self.time,
            terminate_requested: &mut self.terminate_requested,
        }
    }

    pub(crate) fn snapshot(&mut self) -> Snapshot<M> {
        self.run().snapshot(crate::description::guid::<M>())
    }

    pub(crate) fn restore(&mut self, snapshot: &Snapshot<M>) {
        self.run().restore(snapshot)
    }
}
