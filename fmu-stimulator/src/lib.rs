//! `FesStimulator`: HASOMED's RehaStim 2 as an FMI 2.0 co-simulation FMU, speaking
//! ScienceMode2's channel list mode over a serial line.
//!
//! * [`stimulator`]: the model: the mapping from the controller's stimulation to pulse
//!   widths, and stimulation stopped on every fault (`enable` false, a refused input, a
//!   device error or silence, fmi2Terminate, fmi2Reset, fmi2FreeInstance).
//! * [`device`]: the device's handshake, commands and acknowledgements over a `Link`.
//! * [`variables`]: the FMI variable table.
//!
//! No thread keeps the device alive: it is fed by the co-simulation's steps only, so
//! that a killed or hung master lets the device's own watchdog (about 1 s) stop it.

pub mod device;
pub mod stimulator;
pub mod variables;

pub use stimulator::FesStimulator;

/// The FMU documentation (documentation/index.html), before the generated variable table.
pub const DOCUMENTATION: &str = include_str!("../documentation.html");
