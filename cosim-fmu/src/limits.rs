//! Limits on the work and memory a run may ask for, checked before anything is
//! allocated, so that a mistyped number (a stop time of 1e300, a step of 1e-300, a grid
//! of 1e12 points) is an error naming it, never an abort, a hang or a full memory.

use cosim_base::error::Error;
use fmi_boundary::model::short_number;

/// Communication steps in one run: 10 million (three days of 0.05 s steps, 500 hours of
/// trials of 10 s).
pub const MAX_STEPS: u64 = 10_000_000;

/// Values a run may record (steps x recorded signals): 200 million, 1.6 GB.
pub const MAX_RECORDED_VALUES: u64 = 200_000_000;

/// Configurations in one sweep.
pub const MAX_CONFIGURATIONS: u64 = 10_000_000;

/// Worker threads of a sweep.
pub const MAX_THREADS: usize = 1024;

/// Check a communication step: positive and finite.
pub fn check_step(what: &str, step: f64) -> Result<(), Error> {
    if !(step > 0.0 && step.is_finite()) {
        return Err(Error::Input(format!(
            "{what}: the step must be a positive finite number of seconds, got {}",
            short_number(step)
        )));
    }
    Ok(())
}

/// Check a run's start, stop and step (`what` names where they came from) and return
/// its number of steps, rounded: start and stop finite, stop after start, the step
/// positive and finite, and at most [`MAX_STEPS`] steps.
pub fn steps(what: &str, start: f64, stop: f64, step: f64) -> Result<u64, Error> {
    check_step(what, step)?;
    if !start.is_finite() {
        return Err(Error::Input(format!(
            "{what}: the start time {} is not a finite number",
            short_number(start)
        )));
    }
    if !stop.is_finite() {
        return Err(Error::Input(format!(
            "{what}: the stop time {} is not a finite number",
            short_number(stop)
        )));
    }
    if !(stop > start) {
        return Err(Error::Input(format!(
            "{what}: the stop time {} must be after the start time {}",
            short_number(stop),
            short_number(start)
        )));
    }
    let count = (stop - start) / step;
    if !(count <= MAX_STEPS as f64) {
        return Err(Error::Input(format!(
            "{what}: {} to {} s at a step of {} s is {count:.3e} steps; at most {MAX_STEPS} are allowed",
            short_number(start),
            short_number(stop),
            short_number(step)
        )));
    }
    Ok(count.round() as u64)
}

/// Check that `steps` points of `signals` recorded values fit [`MAX_RECORDED_VALUES`].
pub fn recorded(what: &str, steps: u64, signals: usize) -> Result<(), Error> {
    let values = (steps + 1).saturating_mul(signals as u64 + 1);
    if values > MAX_RECORDED_VALUES {
        return Err(Error::Input(format!(
            "{what}: {} points of {signals} signals is {values} values to record; at most {MAX_RECORDED_VALUES} are allowed \
             (record fewer signals or run fewer steps)",
            steps + 1
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_bad_timing_gets_its_own_message() {
        let m = |start, stop, step| steps("x", start, stop, step).unwrap_err().to_string();
        assert!(m(f64::NAN, 1.0, 0.1).contains("start time NaN is not a finite number"));
        assert!(m(0.0, f64::INFINITY, 0.1).contains("stop time inf is not a finite number"));
        assert!(m(10.0, 5.0, 0.1).contains("stop time 5 must be after the start time 10"));
        assert!(m(0.0, 10.0, -1.0).contains("positive finite number of seconds, got -1"));
        assert!(m(0.0, 1e300, 0.05).contains("at most 10000000 are allowed"));
        assert!(m(0.0, 1.0, 1e-300).contains("at most 10000000 are allowed"));
        assert_eq!(steps("x", 0.0, 10.0, 0.05).unwrap(), 200);
        assert!(recorded("x", 9_999_999, 30).is_err());
        assert!(recorded("x", 3216, 15).is_ok());
    }
}
