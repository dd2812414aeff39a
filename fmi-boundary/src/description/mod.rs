//! modelDescription.xml generated from a model's variable table.
//!
//! The two versions side by side ([`fmi2`], [`fmi3`]) over the pieces they share
//! ([`text`]); this file holds what ties them: the GUID and the instantiationToken, each
//! a hash of its own version's text.

pub mod fmi2;
pub mod fmi3;
pub mod text;

pub use fmi2::check_table;
pub use text::{LOG_CATEGORIES, initial, start_text};

use crate::model::Model;

/// The GUID of a model: derived from its modelDescription (written with a placeholder
/// in the guid attribute), so that any change of the interface (a variable, a unit, a
/// default, a description) changes the GUID, and no GUID is typed by hand. 128 bits of
/// two FNV-1a hashes, written as {8-4-4-4-12} hexadecimal digits.
pub fn guid<M: Model>() -> String {
    cached_token::<M>(false, || fmi2::description_with_guid::<M>("{}"))
}

/// The FMI 3.0 instantiationToken: as [`guid`], from the FMI 3.0 modelDescription.
pub fn instantiation_token<M: Model>() -> String {
    cached_token::<M>(true, || fmi3::description_with_token::<M>("{}"))
}

fn cached_token<M: Model>(fmi3: bool, text: impl FnOnce() -> String) -> String {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<(&'static str, bool), String>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let mut cache = cache.lock().unwrap_or_else(|e| e.into_inner());
    cache
        .entry((M::MODEL_IDENTIFIER, fmi3))
        .or_insert_with(|| {
            let text = text();
            let (a, b) = (
                crate::model::fnv1a(crate::model::FNV_OFFSET, text.as_bytes()),
                crate::model::fnv1a(0x6c62_272e_07bb_0142, text.as_bytes()),
            );
            format!(
                "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
                a >> 32,
                (a >> 16) & 0xffff,
                a & 0xffff,
                b >> 48,
                b & 0xffff_ffff_ffff
            )
        })
        .clone()
}

/// Generate the complete modelDescription.xml.
pub fn model_description<M: Model>() -> String {
    fmi2::description_with_guid::<M>(&guid::<M>())
}

/// Generate the complete FMI 3.0 modelDescription.xml.
pub fn model_description3<M: Model>() -> String {
    fmi3::description_with_token::<M>(&instantiation_token::<M>())
}
