//! Arguments behind raw pointers, checked before they are read: a C string, and an array
//! of announced length (a null pointer with values announced is an error by name, none
//! announced is an empty slice whatever the pointer). Shared by both API versions.

use std::ffi::{CStr, c_char};

/// The text at `pointer`, None for a null pointer.
pub(crate) unsafe fn text(pointer: *const c_char) -> Option<String> {
    if pointer.is_null() {
        None
    } else {
        Some(
            unsafe { CStr::from_ptr(pointer) }
                .to_string_lossy()
                .into_owned(),
        )
    }
}

/// The message for a null array argument that was announced to hold values.
#[cold]
#[inline(never)]
fn null_array(what: &str, n: usize) -> String {
    format!("{what} is a null pointer but {n} values were announced")
}

/// The `n` values at `pointer` (none when `n` is 0, whatever the pointer).
#[inline]
pub(crate) unsafe fn slice<'a, T>(
    pointer: *const T,
    n: usize,
    what: &'static str,
) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if pointer.is_null() {
        Err(null_array(what, n))
    } else {
        Ok(unsafe { std::slice::from_raw_parts(pointer, n) })
    }
}

#[inline]
pub(crate) unsafe fn slice_mut<'a, T>(
    pointer: *mut T,
    n: usize,
    what: &'static str,
) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if pointer.is_null() {
        Err(null_array(what, n))
    } else {
        Ok(unsafe { std::slice::from_raw_parts_mut(pointer, n) })
    }
}
