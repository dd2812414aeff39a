//! fmi2Get* and fmi2Set*: the values, checked (finite outputs, settable variables,
//! declared ranges).

use crate::model::{
    Access, Causality, Model, Variable, VariableType, non_finite_sign, short_number,
};
use crate::sys::*;
use std::ffi::CString;

use super::entry::enter;
use super::instance::{Getter, Index, Slot};
use super::pointers::{slice, slice_mut};
use super::state::Function;
use super::status::OK;

/// The values of one base type as the getters and setters check them.
pub(crate) trait Exchanged: Copy + std::fmt::Display {
    /// A value leaves the FMU only if it is a number: a non-finite Real is an error
    /// named after its variable, never an fmi2OK.
    fn non_finite(self) -> bool;
    /// Whether a value to be set is finite and within the declared range, so that no
    /// model sees a value outside its documented range.
    fn within(self, min: f64, max: f64) -> bool;
    fn number(self) -> f64;
}

impl Exchanged for f64 {
    #[inline]
    fn non_finite(self) -> bool {
        !self.is_finite()
    }
    /// `min` and `max` finite: false for infinities and NaN too.
    #[inline]
    fn within(self, min: f64, max: f64) -> bool {
        self >= min && self <= max
    }
    #[inline]
    fn number(self) -> f64 {
        self
    }
}

impl Exchanged for i32 {
    #[inline]
    fn non_finite(self) -> bool {
        false
    }
    #[inline]
    fn within(self, min: f64, max: f64) -> bool {
        let x = self as f64;
        x >= min && x <= max
    }
    fn number(self) -> f64 {
        self as f64
    }
}

impl Exchanged for bool {
    #[inline]
    fn non_finite(self) -> bool {
        false
    }
    #[inline]
    fn within(self, _min: f64, _max: f64) -> bool {
        true
    }
    fn number(self) -> f64 {
        self as i32 as f64
    }
}

/// What came of reading a batch from the model's fields.
pub(crate) enum FieldsRead {
    /// every value read, and every one a number
    All,
    /// every value read, but one is not a number
    NotFinite,
    /// a value reference of the batch is no field (or no variable): read it through
    /// the getters instead
    NotAll,
}

/// How fmi2Get* reads a base type: Reals from the model's fields where a whole batch
/// is fields (see [`Index::real_fields`]), everything else through the getters.
pub(crate) trait Delivered: Sized {
    fn read_fields<M: Model>(
        index: &Index<M>,
        references: &[fmi2ValueReference],
        values: &mut [Self],
        model: &M,
    ) -> FieldsRead;
}

impl Delivered for fmi2Real {
    #[inline(always)]
    fn read_fields<M: Model>(
        index: &Index<M>,
        references: &[fmi2ValueReference],
        values: &mut [f64],
        model: &M,
    ) -> FieldsRead {
        let fields = index.real_fields.as_slice();
        let mut not_finite = 0u64;
        for (r, out) in references.iter().zip(values.iter_mut()) {
            let field = match fields.get(*r as usize) {
                Some(field) if !field.is_none() => *field,
                _ => return FieldsRead::NotAll,
            };
            let value = field.read(model);
            not_finite |= non_finite_sign(value);
            *out = value;
        }
        if not_finite >> 63 != 0 {
            FieldsRead::NotFinite
        } else {
            FieldsRead::All
        }
    }
}

/// fmi2Integer and fmi2Boolean (both C ints): through the getters.
impl Delivered for i32 {
    #[inline(always)]
    fn read_fields<M: Model>(
        _index: &Index<M>,
        _references: &[fmi2ValueReference],
        _values: &mut [i32],
        _model: &M,
    ) -> FieldsRead {
        FieldsRead::NotAll
    }
}

/// The message for the first requested output that is not a number, naming its
/// variable (read again through its getter).
#[cold]
#[inline(never)]
fn first_non_finite<M, T: Exchanged>(
    table: &[Option<Slot<M, T>>],
    references: &[fmi2ValueReference],
    getters: &[Getter<M, T>],
    model: &M,
) -> String {
    for r in references {
        if let Some(Some(get)) = getters.get(*r as usize) {
            let value = get(model);
            if value.non_finite() {
                return not_finite(table, *r, value);
            }
        }
    }
    "fmi2GetReal: a value is not a finite number".into()
}

/// The message for an output that is not a number, naming its variable.
#[cold]
#[inline(never)]
fn not_finite<M, T: Exchanged>(
    table: &[Option<Slot<M, T>>],
    vr: fmi2ValueReference,
    value: T,
) -> String {
    let name = table
        .get(vr as usize)
        .and_then(|s| s.as_ref())
        .map_or("?", |s| s.variable.name);
    format!("fmi2GetReal: {name} is {value}, not a finite number")
}

/// Why a value may not be set: not a finite number, or outside the declared range.
#[cold]
#[inline(never)]
fn refused<M, T: Exchanged>(function: &str, variable: &Variable<M>, value: T) -> String {
    let x = value.number();
    if value.non_finite() {
        return format!(
            "{function}: {} = {value} is not a finite number",
            variable.name
        );
    }
    match (variable.min, variable.max) {
        (Some(min), _) if x < min => format!(
            "{function}: {} = {} is below its minimum {}",
            variable.name,
            short_number(x),
            short_number(min)
        ),
        (_, max) => format!(
            "{function}: {} = {} is above its maximum {}",
            variable.name,
            short_number(x),
            short_number(max.unwrap_or(f64::INFINITY))
        ),
    }
}

macro_rules! getter {
    ($name:ident, $c_type:ty, $table:ident, $getters:ident, $base:expr, $convert:expr) => {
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
                let index = &instance.index;
                let getters = index.$getters.as_slice();
                // outputs computed once after the last change, then only read
                let model = instance.model.read();
                match <$c_type as Delivered>::read_fields(index, references, values, model) {
                    FieldsRead::All => return Ok(OK),
                    FieldsRead::NotFinite => {
                        return Err(first_non_finite(&index.$table, references, getters, model));
                    }
                    FieldsRead::NotAll => {}
                }
                for (r, out) in references.iter().zip(values.iter_mut()) {
                    let Some(Some(get)) = getters.get(*r as usize) else {
                        return Err(index.unknown($base, *r));
                    };
                    let value = get(model);
                    if value.non_finite() {
                        return Err(not_finite(&index.$table, *r, value));
                    }
                    *out = $convert(value);
                }
                Ok(OK)
            })
        }
    };
}

getter!(
    get_real,
    fmi2Real,
    reals,
    real_getters,
    VariableType::Real,
    |v: f64| v
);
getter!(
    get_integer,
    fmi2Integer,
    integers,
    integer_getters,
    VariableType::Integer,
    |v: i32| v
);
getter!(
    get_boolean,
    fmi2Boolean,
    booleans,
    boolean_getters,
    VariableType::Boolean,
    |v: bool| v as fmi2Boolean
);

macro_rules! setter {
    ($name:ident, $function:literal, $c_type:ty, $table:ident, $base:expr, $convert:expr) => {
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
                    let Some(Some(slot)) = instance.index.$table.get(*r as usize) else {
                        return Err(instance.index.unknown($base, *r));
                    };
                    if !slot.input {
                        instance.check_settable(slot.variable)?;
                        parameter |= slot.variable.causality == Causality::Parameter;
                    }
                    let value = $convert(*v);
                    if !value.within(slot.min, slot.max) {
                        return Err(refused($function, slot.variable, value));
                    }
                    if let Some(set) = slot.set {
                        instance.model.change(|m| set(m, value));
                    }
                }
                instance.after_set(parameter);
                Ok(OK)
            })
        }
    };
}

setter!(
    set_real,
    "fmi2SetReal",
    fmi2Real,
    reals,
    VariableType::Real,
    |v: f64| v
);
setter!(
    set_integer,
    "fmi2SetInteger",
    fmi2Integer,
    integers,
    VariableType::Integer,
    |v: i32| v
);
setter!(
    set_boolean,
    "fmi2SetBoolean",
    fmi2Boolean,
    booleans,
    VariableType::Boolean,
    |v: fmi2Boolean| v != 0
);

/// # Safety
/// FMI 2.0 pointers; lengths are checked against null. The strings handed out stay
/// valid until the instance's next fmi2GetString (FMI 2.0, 2.1.7), or its freeing.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::GetVariable, |instance| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        let values = unsafe { slice_mut(value, nvr, "value") }?;
        let mut out = Vec::with_capacity(references.len());
        {
            let model = instance.model.read();
            for r in references {
                let Some(Some(variable)) = instance.index.strings.get(*r as usize) else {
                    return Err(instance.index.unknown(VariableType::String, *r));
                };
                let Access::String { get, .. } = variable.access else {
                    return Err(instance.index.unknown(VariableType::String, *r));
                };
                // a NUL inside cannot cross the C boundary: cut there
                let text = get(model);
                let text = text.split('\0').next().unwrap_or("");
                out.push(CString::new(text).unwrap_or_default());
            }
        }
        for (v, s) in values.iter_mut().zip(&out) {
            *v = s.as_ptr();
        }
        instance.strings_out = out;
        Ok(OK)
    })
}

/// # Safety
/// FMI 2.0 pointers; lengths are checked against null, and every string against null
/// and for UTF-8.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    enter::<M>(c, Function::SetVariable, |instance| {
        let references = unsafe { slice(vr, nvr, "vr") }?;
        let values = unsafe { slice(value, nvr, "value") }?;
        let mut parameter = false;
        for (r, v) in references.iter().zip(values) {
            let Some(Some(variable)) = instance.index.strings.get(*r as usize) else {
                return Err(instance.index.unknown(VariableType::String, *r));
            };
            let variable: &'static Variable<M> = variable;
            if variable.causality != Causality::Input {
                instance.check_settable(variable)?;
                parameter |= variable.causality == Causality::Parameter;
            }
            if v.is_null() {
                return Err(format!(
                    "fmi2SetString: {} is a null pointer",
                    variable.name
                ));
            }
            // SAFETY: a non-null fmi2String is a NUL-terminated C string (FMI 2.0)
            let text = unsafe { std::ffi::CStr::from_ptr(*v) };
            let Ok(text) = text.to_str() else {
                return Err(format!("fmi2SetString: {} is not UTF-8", variable.name));
            };
            if let Access::String { set: Some(set), .. } = variable.access {
                instance.model.change(|m| set(m, text));
            }
        }
        instance.after_set(parameter);
        Ok(OK)
    })
}
