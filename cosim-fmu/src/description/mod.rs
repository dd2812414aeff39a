//! modelDescription.xml of an FMI 2.0 or FMI 3.0 FMU, read with quick-xml into one
//! [`ModelDescription`]: the two readers side by side ([`fmi2`], [`fmi3`]) over the
//! shared element reader ([`xml`]). Every error names the element or attribute and its
//! line.

pub mod fmi2;
pub mod fmi3;
pub mod model_description;
pub mod xml;

pub use model_description::{
    ArrayVariable, Causality, CoSimulation, DefaultExperiment, DescriptionError, Fmi3Layout,
    Fmi3Place, Fmi3Type, ModelDescription, OutputDependencies, ScalarVariable, Variability,
    VariableType,
};

/// Parse and check modelDescription.xml text, of FMI 2.0 or 3.0 (by the root's
/// fmiVersion).
pub fn parse(text: &str) -> Result<ModelDescription, DescriptionError> {
    match xml::root_version(text) {
        Some(v) if v.starts_with("3.") => fmi3::parse(text),
        _ => fmi2::parse(text),
    }
}
