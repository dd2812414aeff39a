//! fmi2Get* and fmi2Set*: the values, checked (finite outputs, settable variables,
//! declared ranges).

use super::*;

macro_rules! getter {
    ($name:ident, $c_type:ty, $base:expr, $variant:ident, $convert:expr) => {
        /// # Safety
        /// FMI 2.0 pointers; lengths are checked against null.
        pub unsafe fn $name<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *mut $c_type,
        ) -> fmi2Status {
            enter::<M>(c, Function::GetVariable, |instance| {
                let references = unsafe { slice(vr, nvr, "vr") }?;
                let values = unsafe { slice_mut(value, nvr, "value") }?;
                // outputs computed once after the last change, then only read
                instance.model.read();
                for (r, out) in references.iter().zip(values.iter_mut()) {
                    let variable = instance.variable($base, *r)?;
                    if let Access::$variant { get, .. } = variable.access {
                        let value = get(instance.model.state());
                        check_output(variable, &value)?;
                        *out = $convert(value);
                    }
                }
                Ok(OK)
            })
        }
    };
}

/// A value leaves the FMU only if it is a number: a non-finite Real is an error named
/// after its variable, never an fmi2OK.
pub(crate) trait CheckedValue {
    fn non_finite(&self) -> bool;
}

impl CheckedValue for f64 {
    fn non_finite(&self) -> bool {
        !self.is_finite()
    }
}

impl CheckedValue for i32 {
    fn non_finite(&self) -> bool {
        false
    }
}

impl CheckedValue for bool {
    fn non_finite(&self) -> bool {
        false
    }
}

#[inline]
pub(crate) fn check_output<M, T: CheckedValue + std::fmt::Display>(
    variable: &Variable<M>,
    value: &T,
) -> Result<(), String> {
    if value.non_finite() {
        Err(not_finite(variable, value))
    } else {
        Ok(())
    }
}

#[cold]
#[inline(never)]
fn not_finite<M>(variable: &Variable<M>, value: &dyn std::fmt::Display) -> String {
    format!(
        "fmi2GetReal: {} is {value}, not a finite number",
        variable.name
    )
}

/// A value a setter would store must lie within the variable's declared min and max
/// (modelDescription), so that no model sees a value outside its documented range.
#[inline]
pub(crate) fn check_range<M>(
    function: &str,
    variable: &Variable<M>,
    value: f64,
) -> Result<(), String> {
    let below = variable.min.is_some_and(|min| value < min);
    let above = variable.max.is_some_and(|max| value > max);
    if below || above {
        Err(out_of_range(function, variable, value))
    } else {
        Ok(())
    }
}

#[cold]
#[inline(never)]
fn out_of_range<M>(function: &str, variable: &Variable<M>, value: f64) -> String {
    match (variable.min, variable.max) {
        (Some(min), _) if value < min => format!(
            "{function}: {} = {} is below its minimum {}",
            variable.name,
            short_number(value),
            short_number(min)
        ),
        (_, max) => format!(
            "{function}: {} = {} is above its maximum {}",
            variable.name,
            short_number(value),
            short_number(max.unwrap_or(f64::INFINITY))
        ),
    }
}

getter!(get_real, fmi2Real, VariableType::Real, Real, |v: f64| v);
getter!(
    get_integer,
    fmi2Integer,
    VariableType::Integer,
    Integer,
    |v: i32| v
);
getter!(
    get_boolean,
    fmi2Boolean,
    VariableType::Boolean,
    Boolean,
    |v: bool| v as fmi2Boolean
);

macro_rules! setter {
    ($name:ident, $function:literal, $c_type:ty, $base:expr, $variant:ident, $convert:expr) => {
        /// # Safety
        /// FMI 2.0 pointers; lengths are checked against null.
        pub unsafe fn $name<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *const $c_type,
        ) -> fmi2Status {
            enter::<M>(c, Function::SetVariable, |instance| {
                let references = unsafe { slice(vr, nvr, "vr") }?;
                let values = unsafe { slice(value, nvr, "value") }?;
                let mut parameter = false;
                for (r, v) in references.iter().zip(values) {
                    let variable = instance.variable($base, *r)?;
                    instance.check_settable(variable)?;
                    let value = $convert(*v);
                    check_value($function, variable, value)?;
                    if let Access::$variant { set: Some(set), .. } = variable.access {
                        instance.model.change(|m| set(m, value));
                    }
                    parameter |= variable.causality == Causality::Parameter;
                }
                instance.after_set(parameter);
                Ok(OK)
            })
        }
    };
}

/// The value checks of each type (Booleans have none).
trait CheckValue<M: Model> {
    fn check_value(self, function: &str, variable: &Variable<M>) -> Result<(), String>;
}

impl<M: Model> CheckValue<M> for f64 {
    fn check_value(self, function: &str, variable: &Variable<M>) -> Result<(), String> {
        if !self.is_finite() {
            return Err(format!(
                "{function}: {} = {self} is not a finite number",
                variable.name
            ));
        }
        check_range(function, variable, self)
    }
}

impl<M: Model> CheckValue<M> for i32 {
    fn check_value(self, function: &str, variable: &Variable<M>) -> Result<(), String> {
        check_range(function, variable, self as f64)
    }
}

impl<M: Model> CheckValue<M> for bool {
    fn check_value(self, _function: &str, _variable: &Variable<M>) -> Result<(), String> {
        Ok(())
    }
}

fn check_value<M: Model, T: CheckValue<M>>(
    function: &str,
    variable: &Variable<M>,
    value: T,
) -> Result<(), String> {
    value.check_value(function, variable)
}

setter!(
    set_real,
    "fmi2SetReal",
    fmi2Real,
    VariableType::Real,
    Real,
    |v: f64| v
);
setter!(
    set_integer,
    "fmi2SetInteger",
    fmi2Integer,
    VariableType::Integer,
    Integer,
    |v: i32| v
);
setter!(
    set_boolean,
    "fmi2SetBoolean",
    fmi2Boolean,
    VariableType::Boolean,
    Boolean,
    |v: fmi2Boolean| v != 0
);

/// # Safety
/// FMI 2.0 pointers. This model has no String variables.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::GetVariable, |_| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        match references.first() {
            Some(r) => Err(format!(
                "unknown String value reference {r}: {} has no String variables",
                M::MODEL_NAME
            )),
            None => Ok(OK),
        }
    })
}

/// # Safety
/// FMI 2.0 pointers. This model has no String variables.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::SetVariable, |_| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        match references.first() {
            Some(r) => Err(format!(
                "unknown String value reference {r}: {} has no String variables",
                M::MODEL_NAME
            )),
            None => Ok(OK),
        }
    })
}
