//! What the algorithm knows of a simulation unit: the [`Slave`] trait (an FMU, or a mock
//! in a test), its variables by reference, and the outcome of its step.

/// The type a value is exchanged as (an Enumeration as an Integer).
pub use fmi_boundary::model::VariableType;

/// A variable of one slave: (slave index, type, value reference).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VariableRef {
    pub slave: usize,
    pub kind: VariableType,
    pub vr: u32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SlaveError {
    pub message: String,
}

impl SlaveError {
    /// String values are never exchanged or observed as numbers (refused on loading).
    pub fn strings_are_not_numbers() -> SlaveError {
        SlaveError {
            message: "String variables cannot be exchanged as numbers".into(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepResult {
    Completed,
    Discarded { terminate: bool },
}

/// What the master needs of a simulator.
pub trait Slave {
    fn name(&self) -> &str;
    fn get_real(&mut self, vr: &[u32], values: &mut [f64]) -> Result<(), SlaveError>;
    fn set_real(&mut self, vr: &[u32], values: &[f64]) -> Result<(), SlaveError>;
    fn get_integer(&mut self, vr: &[u32], values: &mut [i32]) -> Result<(), SlaveError>;
    fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> Result<(), SlaveError>;
    fn get_boolean(&mut self, vr: &[u32], values: &mut [bool]) -> Result<(), SlaveError>;
    fn set_boolean(&mut self, vr: &[u32], values: &[bool]) -> Result<(), SlaveError>;
    fn do_step(&mut self, time: f64, step: f64) -> Result<StepResult, SlaveError>;
    /// The end of the run (fmi2Terminate), before the slave is freed; a slave that
    /// cannot terminate (it failed) is left to be freed.
    fn terminate(&mut self) {}
    /// Read values of type `kind` as numbers (Booleans as 0 and 1, Enumerations as
    /// Integers): the master's one call per slave and type. A slave may override it to
    /// convert in place of the typed calls' buffers.
    fn get_numbers(
        &mut self,
        kind: VariableType,
        vrs: &[u32],
        out: &mut [f64],
    ) -> Result<(), SlaveError> {
        match kind {
            VariableType::Real => self.get_real(vrs, out),
            VariableType::Integer | VariableType::Enumeration => {
                let mut values = vec![0; vrs.len()];
                self.get_integer(vrs, &mut values)?;
                for (o, v) in out.iter_mut().zip(&values) {
                    *o = *v as f64;
                }
                Ok(())
            }
            VariableType::Boolean => {
                let mut values = vec![false; vrs.len()];
                self.get_boolean(vrs, &mut values)?;
                for (o, v) in out.iter_mut().zip(&values) {
                    *o = if *v { 1.0 } else { 0.0 };
                }
                Ok(())
            }
            VariableType::String => Err(SlaveError::strings_are_not_numbers()),
        }
    }
    /// Write numbers to values of type `kind` (Integers truncated toward zero as the
    /// master has always written them, Booleans true when nonzero).
    fn set_numbers(
        &mut self,
        kind: VariableType,
        vrs: &[u32],
        values: &[f64],
    ) -> Result<(), SlaveError> {
        match kind {
            VariableType::Real => self.set_real(vrs, values),
            VariableType::Integer | VariableType::Enumeration => {
                let v: Vec<i32> = values.iter().map(|x| *x as i32).collect();
                self.set_integer(vrs, &v)
            }
            VariableType::Boolean => {
                let v: Vec<bool> = values.iter().map(|x| *x != 0.0).collect();
                self.set_boolean(vrs, &v)
            }
            VariableType::String => Err(SlaveError::strings_are_not_numbers()),
        }
    }
    /// After a step the slave ended (fmi2Discard with fmi2Terminated): the time it
    /// reached (fmi2GetRealStatus(fmi2LastSuccessfulTime)), where it says.
    fn last_successful_time(&mut self) -> Option<f64> {
        None
    }
}
