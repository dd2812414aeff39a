//! Typed batch calls: the values of one slave and type read or written in one call.

use super::{Slave, SlaveError, VariableType};

/// Values read or written in one batch: one call per slave and type.
pub(crate) struct Batch {
    pub slave: usize,
    pub kind: VariableType,
    pub vrs: Vec<u32>,
}

/// Scratch buffers for typed batch calls.
#[derive(Default)]
pub(crate) struct Buffers {
    integers: Vec<i32>,
    booleans: Vec<bool>,
}

pub(crate) fn read(
    slave: &mut dyn Slave,
    kind: VariableType,
    vrs: &[u32],
    out: &mut [f64],
    buffers: &mut Buffers,
) -> Result<(), SlaveError> {
    match kind {
        VariableType::Real => slave.get_real(vrs, out),
        VariableType::Integer | VariableType::Enumeration => {
            buffers.integers.resize(vrs.len(), 0);
            slave.get_integer(vrs, &mut buffers.integers)?;
            for (o, v) in out.iter_mut().zip(&buffers.integers) {
                *o = *v as f64;
            }
            Ok(())
        }
        VariableType::Boolean => {
            buffers.booleans.resize(vrs.len(), false);
            slave.get_boolean(vrs, &mut buffers.booleans)?;
            for (o, v) in out.iter_mut().zip(&buffers.booleans) {
                *o = if *v { 1.0 } else { 0.0 };
            }
            Ok(())
        }
        VariableType::String => Err(not_a_number()),
    }
}

/// String values are never exchanged or observed as numbers (refused on loading).
fn not_a_number() -> SlaveError {
    SlaveError {
        message: "String variables cannot be exchanged as numbers".into(),
    }
}

pub(crate) fn write(
    slave: &mut dyn Slave,
    kind: VariableType,
    vrs: &[u32],
    values: &[f64],
    buffers: &mut Buffers,
) -> Result<(), SlaveError> {
    match kind {
        VariableType::Real => slave.set_real(vrs, values),
        VariableType::Integer | VariableType::Enumeration => {
            buffers.integers.clear();
            buffers.integers.extend(values.iter().map(|v| *v as i32));
            slave.set_integer(vrs, &buffers.integers)
        }
        VariableType::Boolean => {
            buffers.booleans.clear();
            buffers.booleans.extend(values.iter().map(|v| *v != 0.0));
            slave.set_boolean(vrs, &buffers.booleans)
        }
        VariableType::String => Err(not_a_number()),
    }
}
