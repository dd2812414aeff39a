//! Typed batch calls: the values of one slave and type read or written in one call.

use super::{Kind, Slave, SlaveError};

/// Values read or written in one batch: one call per slave and type.
pub(crate) struct Batch {
    pub slave: usize,
    pub kind: Kind,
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
    kind: Kind,
    vrs: &[u32],
    out: &mut [f64],
    buffers: &mut Buffers,
) -> Result<(), SlaveError> {
    match kind {
        Kind::Real => slave.get_real(vrs, out),
        Kind::Integer => {
            buffers.integers.resize(vrs.len(), 0);
            slave.get_integer(vrs, &mut buffers.integers)?;
            for (o, v) in out.iter_mut().zip(&buffers.integers) {
                *o = *v as f64;
            }
            Ok(())
        }
        Kind::Boolean => {
            buffers.booleans.resize(vrs.len(), false);
            slave.get_boolean(vrs, &mut buffers.booleans)?;
            for (o, v) in out.iter_mut().zip(&buffers.booleans) {
                *o = if *v { 1.0 } else { 0.0 };
            }
            Ok(())
        }
    }
}

pub(crate) fn write(
    slave: &mut dyn Slave,
    kind: Kind,
    vrs: &[u32],
    values: &[f64],
    buffers: &mut Buffers,
) -> Result<(), SlaveError> {
    match kind {
        Kind::Real => slave.set_real(vrs, values),
        Kind::Integer => {
            buffers.integers.clear();
            buffers.integers.extend(values.iter().map(|v| *v as i32));
            slave.set_integer(vrs, &buffers.integers)
        }
        Kind::Boolean => {
            buffers.booleans.clear();
            buffers.booleans.extend(values.iter().map(|v| *v != 0.0));
            slave.set_boolean(vrs, &buffers.booleans)
        }
    }
}
