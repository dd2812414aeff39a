//! The state machine of FMI 2.0 co-simulation (standard, section 4.2.4) and the table of
//! which function may be called in which state.

use serde::{Deserialize, Serialize};

/// The FMI 2.0 co-simulation states (standard, section 4.2.4) this layer uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MachineState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

/// The API functions that depend on the state, for the state table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetVariable,
    SetVariable,
    FmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
}

impl Function {
    /// The state table: in which states each function may be called, as a bit mask
    /// over [`MachineState`] (checked on every call, so one AND).
    #[inline]
    pub const fn states(self) -> u8 {
        use MachineState::*;
        const fn bits(states: &[MachineState]) -> u8 {
            let mut mask = 0;
            let mut i = 0;
            while i < states.len() {
                mask |= 1 << states[i] as u8;
                i += 1;
            }
            mask
        }
        match self {
            Function::SetDebugLogging | Function::Reset | Function::FmuState => bits(&[
                Instantiated,
                InitializationMode,
                StepComplete,
                StepFailed,
                Terminated,
                Error,
            ]),
            Function::SetupExperiment | Function::EnterInitializationMode => bits(&[Instantiated]),
            Function::ExitInitializationMode => bits(&[InitializationMode]),
            Function::Terminate => bits(&[StepComplete, StepFailed]),
            Function::GetVariable | Function::GetDirectionalDerivative => bits(&[
                InitializationMode,
                StepComplete,
                StepFailed,
                Terminated,
                Error,
            ]),
            Function::SetVariable | Function::SetRealInputDerivatives => {
                bits(&[Instantiated, InitializationMode, StepComplete])
            }
            Function::GetRealOutputDerivatives => {
                bits(&[StepComplete, StepFailed, Terminated, Error])
            }
            Function::DoStep => bits(&[StepComplete]),
            Function::CancelStep => 0,
            Function::GetStatus => bits(&[StepComplete, StepFailed, Terminated]),
        }
    }

    #[inline]
    pub fn allowed(self, state: MachineState) -> bool {
        self.states() & (1 << state as u8) != 0
    }

    pub fn name(self) -> &'static str {
        match self {
            Function::SetDebugLogging => "fmi2SetDebugLogging",
            Function::SetupExperiment => "fmi2SetupExperiment",
            Function::EnterInitializationMode => "fmi2EnterInitializationMode",
            Function::ExitInitializationMode => "fmi2ExitInitializationMode",
            Function::Terminate => "fmi2Terminate",
            Function::Reset => "fmi2Reset",
            Function::GetVariable => "fmi2Get{Real,Integer,Boolean,String}",
            Function::SetVariable => "fmi2Set{Real,Integer,Boolean,String}",
            Function::FmuState => "fmi2{Get,Set,Free,Serialize,DeSerialize}FMUstate",
            Function::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Function::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Function::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Function::DoStep => "fmi2DoStep",
            Function::CancelStep => "fmi2CancelStep",
            Function::GetStatus => "fmi2Get*Status",
        }
    }
}
