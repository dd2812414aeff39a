//! The common entry of every fmi2* call: the panic guard, the live-instance check, the
//! state table, the argument slices.

use crate::model::Model;
use crate::registry;
use crate::sys::*;
use std::panic::{AssertUnwindSafe, catch_unwind};

use super::instance::ModelInstance;
use super::state::{Function, MachineState};
use super::status::ERROR;

thread_local! {
    /// The message of the last panic on this thread, for the log (see [`silence_panics`]).
    static LAST_PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// The FMU runs inside someone else's process: a panic must neither cross the C
/// boundary (every entry catches it) nor print to the host's stderr. The default hook
/// prints a message and maybe a backtrace; this one keeps the message for the logger.
/// The hook belongs to this library's copy of std, so the host's own is untouched.
pub(crate) fn silence_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            let text = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            let place = info
                .location()
                .map(|l| format!(" at {}:{}", l.file(), l.line()))
                .unwrap_or_default();
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{text}{place}")));
        }));
    });
}

pub(crate) fn last_panic() -> String {
    LAST_PANIC
        .with(|p| p.borrow_mut().take())
        .unwrap_or_else(|| "no message".into())
}

pub(crate) fn guard<T>(fallback: T, body: impl FnOnce() -> T) -> T {
    silence_panics();
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(fallback)
}

/// Common entry: panic guard, live-instance check, state table, error handling.
/// The panic hook is already silenced here: a live instance was made by
/// fmi2Instantiate, whose [`guard`] installs it.
#[inline]
pub(crate) fn enter<M: Model>(
    c: fmi2Component,
    function: Function,
    body: impl FnOnce(&mut ModelInstance<M>) -> Result<fmi2Status, String>,
) -> fmi2Status {
    if c.is_null() || !registry::FMI2.contains(c as usize) {
        return ERROR;
    }
    let instance = unsafe { &mut *(c as *mut ModelInstance<M>) };
    if !function.allowed(instance.state) {
        return out_of_sequence(instance, function);
    }
    // the body's error is logged inside the guard, so that only a status leaves it
    match catch_unwind(AssertUnwindSafe(|| match body(instance) {
        Ok(status) => status,
        Err(message) => failed(instance, &message),
    })) {
        Ok(status) => status,
        Err(_) => panicked(instance, function),
    }
}

/// FMI 2.0, section 2.1.3: after fmi2Error "the simulation cannot be continued with
/// this FMU instance"; only fmi2SetFMUstate (of a state saved before), fmi2Reset and
/// fmi2FreeInstance (and getters, for debugging) may follow. A call out of sequence is
/// such an error: the instance enters the error state rather than carrying on as if
/// nothing happened.
#[cold]
#[inline(never)]
fn out_of_sequence<M: Model>(instance: &mut ModelInstance<M>, function: Function) -> fmi2Status {
    instance.log_error(&format!(
        "{} may not be called in state {:?}; the instance is now in the error state (fmi2Reset or fmi2FreeInstance)",
        function.name(),
        instance.state
    ));
    if instance.state != MachineState::Error {
        instance.enter_error();
    }
    ERROR
}

/// A call that failed: logged, and the instance in the error state.
#[cold]
#[inline(never)]
fn failed<M: Model>(instance: &mut ModelInstance<M>, message: &str) -> fmi2Status {
    instance.log_error(message);
    instance.enter_error();
    ERROR
}

/// A call that panicked (a bug of this layer or its model): as [`failed`], with the
/// panic's message.
#[cold]
#[inline(never)]
fn panicked<M: Model>(instance: &mut ModelInstance<M>, function: Function) -> fmi2Status {
    let message = format!(
        "internal error (panic) in {}: {}",
        function.name(),
        last_panic()
    );
    failed(instance, &message)
}

/// The start and stop time an importer gives (fmi2SetupExperiment, and
/// fmi3EnterInitializationMode: `function` names it), under one rule for both API
/// versions: startTime finite; a defined stopTime finite and >= startTime (+inf is
/// refused with the rest: a run without an end is asked for with stopTimeDefined =
/// false). Returns the stop time in force, None when none was defined.
pub(crate) fn check_experiment(
    function: &str,
    start_time: f64,
    stop_time_defined: bool,
    stop_time: f64,
) -> Result<Option<f64>, String> {
    if !start_time.is_finite() {
        return Err(format!(
            "{function}: startTime must be finite, got {start_time}"
        ));
    }
    if !stop_time_defined {
        return Ok(None);
    }
    if !(stop_time.is_finite() && stop_time >= start_time) {
        return Err(format!(
            "{function}: expected a finite stopTime >= startTime = {start_time} but got {stop_time} (without an end: stopTimeDefined = false)"
        ));
    }
    Ok(Some(stop_time))
}

/// The arguments of a DoStep (`function` names it: fmi2DoStep, fmi3DoStep) against the
/// instance's time and stop time: a step size > 0 and finite, a communication point at
/// the end of the previous step and a step that ends by the stop time, both within 1e-9
/// of the larger of |time|, h and 1. Plain comparisons, false for NaN: a NaN is refused
/// with the rest.
pub(crate) fn check_step(
    function: &str,
    time: f64,
    stop_time: Option<f64>,
    t: f64,
    h: f64,
) -> Result<(), String> {
    if !(h > 0.0 && h <= f64::MAX) {
        return Err(format!(
            "{function}: expected communicationStepSize > 0 but was {h}"
        ));
    }
    let tolerance = 1e-9 * time.abs().max(h).max(1.0);
    if !((t - time).abs() <= tolerance) {
        return Err(format!(
            "{function}: expected currentCommunicationPoint = {time} (the end of the previous step) but was {t}"
        ));
    }
    if let Some(stop) = stop_time {
        if t + h > stop + tolerance {
            return Err(format!(
                "{function}: the step to {} goes past stopTime = {stop}",
                t + h
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_rule_for_start_and_stop_times() {
        assert_eq!(check_experiment("f", 0.0, false, f64::NAN), Ok(None));
        assert_eq!(check_experiment("f", 0.0, true, 3.0), Ok(Some(3.0)));
        assert_eq!(check_experiment("f", 3.0, true, 3.0), Ok(Some(3.0)));
        for (start, stop) in [
            (0.0, f64::INFINITY),
            (0.0, f64::NEG_INFINITY),
            (0.0, f64::NAN),
            (1.0, 0.999),
        ] {
            let e = check_experiment("f", start, true, stop).unwrap_err();
            assert!(
                e.starts_with("f: expected a finite stopTime >= startTime"),
                "{e}"
            );
        }
        for start in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = check_experiment("f", start, false, 0.0).unwrap_err();
            assert!(e.contains("startTime must be finite"), "{e}");
        }
    }
}
