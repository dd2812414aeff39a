//! `cosim-fmu`: an FMU as a thing the master can open and trust: the archive and its
//! safe unpacking into a private folder, the FMI 2.0 and FMI 3.0 modelDescription
//! readers into one [`description::ModelDescription`], the loaded library (through
//! `fmi_boundary::import` and `import3`, the only code that touches the FMI C API), the
//! limits on what one run may ask for, and `fes-ilc info`'s summary of an FMU.
//!
//! Nothing here knows a system, a connection or the algorithm.
#![deny(unsafe_code)]

pub mod archive;
pub mod description;
pub mod info;
pub mod limits;
