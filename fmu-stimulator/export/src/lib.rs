//! The FesStimulator shared library: every fmi2* function of the co-simulation API, from fmi-boundary.
#![allow(non_snake_case)]
fmi_boundary::export_fmu!(fes_stimulator::FesStimulator);
