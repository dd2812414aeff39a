//! Typed batch calls: the values of one slave and type read or written in one call.

use super::{Slave, SlaveError, VariableType};

/// Values read or written in one batch: one call per slave and type.
pub(crate) struct Batch {
    pub slave: usize,
    pub kind: VariableType,
    pub vrs: Vec<u32>,
}

pub(crate) fn read(
    slave: &mut dyn Slave,
    kind: VariableType,
    vrs: &[u32],
    out: &mut [f64],
) -> Result<(), SlaveError> {
    slave.get_numbers(kind, vrs, out)
}

pub(crate) fn write(
    slave: &mut dyn Slave,
    kind: VariableType,
    vrs: &[u32],
    values: &[f64],
) -> Result<(), SlaveError> {
    slave.set_numbers(kind, vrs, values)
}
