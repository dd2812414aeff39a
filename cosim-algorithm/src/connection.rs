//! The connections of a system as the algorithm runs them: from an output to an input,
//! resolved once to value references, with SSP 1.0's transformation on the way; and a
//! slave's direct feedthrough, from which the exchange order follows.

use crate::slave::VariableRef;

/// What a connection does to the value on its way (SSP 1.0's transformations).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Transformation {
    /// the value as it is
    #[default]
    Identity,
    /// `factor * value + offset` (ssc:LinearTransformation; Real connections)
    Linear { factor: f64, offset: f64 },
    /// a table from the source's value to the destination's
    /// (ssc:BooleanMappingTransformation; Boolean connections)
    BooleanMapping { when_false: bool, when_true: bool },
}

impl Transformation {
    pub fn apply(self, value: f64) -> f64 {
        match self {
            Transformation::Identity => value,
            Transformation::Linear { factor, offset } => factor * value + offset,
            Transformation::BooleanMapping {
                when_false,
                when_true,
            } => {
                let mapped = if value != 0.0 { when_true } else { when_false };
                if mapped { 1.0 } else { 0.0 }
            }
        }
    }

    /// The transformation that applies `self` first, then `then`.
    pub fn and_then(self, then: Transformation) -> Transformation {
        use Transformation::*;
        match (self, then) {
            (Identity, t) | (t, Identity) => t,
            (
                Linear {
                    factor: a,
                    offset: b,
                },
                Linear {
                    factor: c,
                    offset: d,
                },
            ) => Linear {
                factor: c * a,
                offset: c * b + d,
            },
            (
                BooleanMapping {
                    when_false: f1,
                    when_true: t1,
                },
                BooleanMapping {
                    when_false: f2,
                    when_true: t2,
                },
            ) => {
                let second = |v: bool| if v { t2 } else { f2 };
                BooleanMapping {
                    when_false: second(f1),
                    when_true: second(t1),
                }
            }
            // mixed kinds cannot meet: a connection chain has one type
            (first, _) => first,
        }
    }
}

/// A connection from an output to an input, with a label for messages.
#[derive(Debug, Clone)]
pub struct Connection {
    pub from: VariableRef,
    pub to: VariableRef,
    pub label: String,
    pub transformation: Transformation,
}

/// Direct feedthrough inside a slave: `output` depends on `input` at the same point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Feedthrough {
    pub input: VariableRef,
    pub output: VariableRef,
}
