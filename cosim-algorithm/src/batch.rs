//! A batch: the values of one slave and type read or written in one call
//! (`Slave::get_numbers` / `Slave::set_numbers`).

use crate::slave::VariableType;

/// Values read or written in one batch: one call per slave and type.
pub(crate) struct Batch {
    pub slave: usize,
    pub kind: VariableType,
    pub vrs: Vec<u32>,
}
