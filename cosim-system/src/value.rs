//! A value given to a variable: a parameter in a system description, a `--set`, a
//! start value, as one of the FMI types.

use cosim_base::error::Error;
use cosim_fmu::description::{ScalarVariable, VariableType};
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Value {
    Boolean(bool),
    Integer(i64),
    Real(f64),
    /// a String parameter (a serial port's name)
    String(String),
}

impl Value {
    /// Whether this value can be given to a variable of type `kind` (a Real takes an
    /// integer too).
    pub fn fits(&self, kind: VariableType) -> bool {
        matches!(
            (kind, self),
            (VariableType::Real, Value::Real(_) | Value::Integer(_))
                | (
                    VariableType::Integer | VariableType::Enumeration,
                    Value::Integer(_)
                )
                | (VariableType::Boolean, Value::Boolean(_))
                | (VariableType::String, Value::String(_))
        )
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Boolean(b) => write!(f, "{b}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Real(r) => write!(f, "{}", fmi_boundary::model::short_number(*r)),
            Value::String(text) => write!(f, "{text:?}"),
        }
    }
}

/// `text` read as a value for `variable`, in its type (a Boolean as true/false or 1/0);
/// the error names `--set NAME=TEXT` and the type expected.
pub fn parse_value(variable: &ScalarVariable, text: &str) -> Result<Value, Error> {
    let bad = || {
        Error::Input(format!(
            "--set {}={text}: expected a {} value",
            variable.name,
            variable.kind.name()
        ))
    };
    Ok(match variable.kind {
        VariableType::Real => Value::Real(text.trim().parse().map_err(|_| bad())?),
        VariableType::Integer | VariableType::Enumeration => {
            Value::Integer(text.trim().parse().map_err(|_| bad())?)
        }
        VariableType::Boolean => Value::Boolean(match text.trim() {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad()),
        }),
        VariableType::String => Value::String(text.to_string()),
    })
}
