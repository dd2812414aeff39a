//! The pieces both versions' modelDescription.xml are written with: the log categories,
//! ranges, escaping, causality and variability words, the `initial` attribute, start
//! values, and the units, log categories and default experiment.

use crate::model::{Access, Causality, Model, Variability, Variable};
use std::fmt::Write;

/// Log categories every FMU of this layer declares.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    (
        "logEvents",
        "Trial boundaries, learning updates and other model events",
    ),
    ("logStatusWarning", "Warnings (always logged)"),
    ("logStatusError", "Errors (always logged)"),
];

/// A variable's ` min="..." max="..."` attributes, where it has them: integers without a
/// fraction, reals as Rust prints them exactly.
pub(crate) fn write_range<M: Model>(
    attributes: &mut String,
    variable: &Variable<M>,
    integer: bool,
) {
    let number = |v: f64| {
        if integer {
            format!("{}", v as i64)
        } else {
            format!("{v:?}")
        }
    };
    if let Some(min) = variable.min {
        let _ = write!(attributes, r#" min="{}""#, number(min));
    }
    if let Some(max) = variable.max {
        let _ = write!(attributes, r#" max="{}""#, number(max));
    }
}

/// Text for XML or HTML: `&`, `<`, `>` and `"` as their entities.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

pub(crate) fn causality(c: Causality) -> &'static str {
    c.name()
}

pub(crate) fn variability(v: Variability) -> &'static str {
    v.name()
}

/// The `initial` attribute this layer writes (FMI 2.0 table of legal combinations).
pub fn initial<M>(variable: &Variable<M>) -> Option<&'static str> {
    match variable.causality {
        Causality::Parameter => Some("exact"),
        Causality::CalculatedParameter | Causality::Output => Some("calculated"),
        Causality::StructuralParameter => Some("exact"),
        Causality::Input | Causality::Local | Causality::Independent => None,
    }
}

/// Start value of a variable as text, read from the model's default instance.
pub fn start_text<M: Model>(variable: &Variable<M>, defaults: &M) -> String {
    match variable.access {
        Access::Real { get, .. } => format!("{:?}", get(defaults)),
        Access::Integer { get, .. } => get(defaults).to_string(),
        Access::Boolean { get, .. } => get(defaults).to_string(),
        Access::String { get, .. } => get(defaults).to_string(),
        Access::UInt64 { get, .. } => get(defaults).to_string(),
        Access::RealArray { get, .. } => {
            let values: Vec<String> = get(defaults).iter().map(|v| format!("{v:?}")).collect();
            values.join(" ")
        }
    }
}

/// UnitDefinitions (with display units when `display_units`: FMI 3.0), LogCategories and
/// DefaultExperiment: the same in both versions' modelDescriptions.
pub(crate) fn write_units_categories_experiment<M: Model>(w: &mut String, display_units: bool) {
    let experiment = M::default_experiment();
    let _ = writeln!(w, "  <UnitDefinitions>");
    for unit in M::units() {
        let mut base: String = unit
            .exponents
            .iter()
            .filter(|(_, e)| *e != 0)
            .map(|(name, e)| format!(r#" {name}="{e}""#))
            .collect();
        if unit.factor != 1.0 {
            let _ = write!(base, r#" factor="{:?}""#, unit.factor);
        }
        let _ = writeln!(w, r#"    <Unit name="{}">"#, escape(unit.name));
        let _ = writeln!(w, "      <BaseUnit{base}/>");
        if let (true, Some((name, factor))) = (display_units, unit.display) {
            let _ = writeln!(
                w,
                r#"      <DisplayUnit name="{}" factor="{factor:?}"/>"#,
                escape(name)
            );
        }
        let _ = writeln!(w, "    </Unit>");
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    let _ = writeln!(w, "  <LogCategories>");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            w,
            r#"    <Category name="{name}" description="{}"/>"#,
            escape(description)
        );
    }
    let _ = writeln!(w, "  </LogCategories>");
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="{:?}" stopTime="{:?}" stepSize="{:?}"/>"#,
        experiment.start_time, experiment.stop_time, experiment.step_size
    );
}
