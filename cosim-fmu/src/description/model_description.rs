//! A model description as the master uses it, of either FMI version: its variables
//! (an FMI 3.0 array as one variable per element), the co-simulation capabilities, the
//! default experiment, the outputs' dependencies, and for FMI 3.0 the place of each
//! variable in the calls ([`Fmi3Layout`]).

use std::collections::HashMap;

/// The variable type, causality and variability: the project's one enum each.
pub use fmi_boundary::model::{Causality, Variability, VariableType};

#[derive(Debug, Clone)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<String>,
    pub kind: VariableType,
    pub start: Option<String>,
    pub unit: Option<String>,
    /// the declared min and max of the type element, where given
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: Option<String>,
    pub line: usize,
}

#[derive(Debug, Clone, Default)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub can_handle_variable_communication_step_size: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub can_interpolate_inputs: bool,
    pub provides_directional_derivative: bool,
    pub can_be_instantiated_only_once_per_process: bool,
}

#[derive(Debug, Clone, Default)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step_size: Option<f64>,
}

/// An output in ModelStructure/Outputs: its variable (0-based) and the variables it
/// depends on directly (None: the attribute is absent, so it depends on all inputs).
#[derive(Debug, Clone)]
pub struct OutputDependencies {
    pub variable: usize,
    pub dependencies: Option<Vec<usize>>,
}

#[derive(Debug, Clone)]
pub struct ModelDescription {
    pub fmi_version: String,
    pub model_name: String,
    pub guid: String,
    pub description: Option<String>,
    pub generation_tool: Option<String>,
    pub co_simulation: CoSimulation,
    pub default_experiment: DefaultExperiment,
    pub variables: Vec<ScalarVariable>,
    pub outputs: Vec<OutputDependencies>,
    /// FMI 3.0: each variable's value reference, type and array element
    pub fmi3: Option<Fmi3Layout>,
}

impl ModelDescription {
    /// An FMI 3.0 FMU.
    pub fn is_fmi3(&self) -> bool {
        self.fmi3.is_some()
    }

    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The inputs (variable indices) each output depends on directly.
    pub fn feedthrough(&self) -> Vec<(usize, Vec<usize>)> {
        let inputs: Vec<usize> = (0..self.variables.len())
            .filter(|i| self.variables[*i].causality == Causality::Input)
            .collect();
        self.outputs
            .iter()
            .map(|o| {
                let deps = match &o.dependencies {
                    Some(list) => list
                        .iter()
                        .copied()
                        .filter(|d| inputs.contains(d))
                        .collect(),
                    None => inputs.clone(),
                };
                (o.variable, deps)
            })
            .collect()
    }
}

/// A problem with modelDescription.xml.
#[derive(Debug, Clone, PartialEq)]
pub struct DescriptionError {
    pub line: usize,
    pub message: String,
}

impl std::fmt::Display for DescriptionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "modelDescription.xml, line {}: {}",
            self.line, self.message
        )
    }
}

/// An FMI 3.0 variable type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fmi3Type {
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Boolean,
    String,
    /// an Enumeration, read and written as an Int64
    Enumeration,
}

impl Fmi3Type {
    pub(crate) fn parse(tag: &str) -> Option<Fmi3Type> {
        use Fmi3Type::*;
        Some(match tag {
            "Float32" => Float32,
            "Float64" => Float64,
            "Int8" => Int8,
            "UInt8" => UInt8,
            "Int16" => Int16,
            "UInt16" => UInt16,
            "Int32" => Int32,
            "UInt32" => UInt32,
            "Int64" => Int64,
            "UInt64" => UInt64,
            "Boolean" => Boolean,
            "String" => String,
            "Enumeration" => Enumeration,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        use Fmi3Type::*;
        match self {
            Float32 => "Float32",
            Float64 => "Float64",
            Int8 => "Int8",
            UInt8 => "UInt8",
            Int16 => "Int16",
            UInt16 => "UInt16",
            Int32 => "Int32",
            UInt32 => "UInt32",
            Int64 => "Int64",
            UInt64 => "UInt64",
            Boolean => "Boolean",
            String => "String",
            Enumeration => "Enumeration",
        }
    }

    /// The type its values are exchanged as.
    pub fn exchanged(self) -> VariableType {
        use Fmi3Type::*;
        match self {
            Float32 | Float64 => VariableType::Real,
            Int8 | UInt8 | Int16 | UInt16 | Int32 | UInt32 | Int64 | UInt64 => {
                VariableType::Integer
            }
            Boolean => VariableType::Boolean,
            String => VariableType::String,
            Enumeration => VariableType::Enumeration,
        }
    }

    /// The smallest and largest value of an integer type (None for the others).
    pub fn integer_range(self) -> Option<(f64, f64)> {
        use Fmi3Type::*;
        Some(match self {
            Int8 => (i8::MIN as f64, i8::MAX as f64),
            UInt8 => (0.0, u8::MAX as f64),
            Int16 => (i16::MIN as f64, i16::MAX as f64),
            UInt16 => (0.0, u16::MAX as f64),
            Int32 => (i32::MIN as f64, i32::MAX as f64),
            UInt32 => (0.0, u32::MAX as f64),
            Int64 | Enumeration => (i64::MIN as f64, i64::MAX as f64),
            UInt64 => (0.0, u64::MAX as f64),
            _ => return None,
        })
    }
}

/// Where a variable of an FMI 3.0 FMU sits: its value reference and type, and for an
/// element of an array, its index (0-based, flat) and the array's number of values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fmi3Place {
    pub vr: u32,
    pub kind: Fmi3Type,
    pub element: Option<(usize, usize)>,
}

/// An array variable as declared (for `fes-ilc info`).
#[derive(Debug, Clone)]
pub struct ArrayVariable {
    pub name: String,
    pub value_reference: u32,
    pub kind: Fmi3Type,
    pub causality: Causality,
    pub dimensions: Vec<usize>,
    /// what each dimension's size comes from: a number or a structural parameter's name
    pub sizes_from: Vec<String>,
}

/// What an FMI 3.0 description adds to [`ModelDescription`]: each variable's place (by
/// the index of the variable), the arrays as declared, the Binary variables' names.
#[derive(Debug, Clone, Default)]
pub struct Fmi3Layout {
    pub places: Vec<Fmi3Place>,
    pub arrays: Vec<ArrayVariable>,
    pub binaries: Vec<String>,
    /// exchange id (the variable's `value_reference`) -> variable index
    pub by_id: HashMap<u32, usize>,
}

impl Fmi3Layout {
    pub(crate) fn new(
        variables: &[ScalarVariable],
        places: Vec<Fmi3Place>,
        arrays: Vec<ArrayVariable>,
        binaries: Vec<String>,
    ) -> Fmi3Layout {
        let by_id = variables
            .iter()
            .enumerate()
            .map(|(i, v)| (v.value_reference, i))
            .collect();
        Fmi3Layout {
            places,
            arrays,
            binaries,
            by_id,
        }
    }

    /// The variable exchanged under `id`.
    pub fn variable_of(&self, id: u32) -> Option<usize> {
        self.by_id.get(&id).copied()
    }

    /// Whether every id is a scalar Float64 (exchanged under its own value reference,
    /// so that one fmi3GetFloat64 reads them all).
    pub fn all_scalar_float64(&self, ids: &[u32]) -> bool {
        ids.iter().all(|id| {
            self.variable_of(*id).is_some_and(|i| {
                let p = self.places[i];
                p.kind == Fmi3Type::Float64 && p.element.is_none()
            })
        })
    }
}
