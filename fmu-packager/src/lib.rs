//! Build the `.fmu` archives: modelDescription.xml from the variable table,
//! `binaries/linux64/<modelIdentifier>.so`, and `documentation/index.html`.
#![forbid(unsafe_code)]

use anyhow::{Context, Result};
use fmi_boundary::description::{model_description, start_text};
use fmi_boundary::model::{Causality, Model};
use std::io::Write;
use std::path::Path;

/// One FMU this workspace builds.
pub struct FmuSpec {
    pub model_identifier: &'static str,
    /// the cdylib's file name under target/<profile>/
    pub library: &'static str,
    pub model_description: fn() -> String,
    pub documentation: fn() -> String,
}

pub fn fmus() -> [FmuSpec; 2] {
    [
        FmuSpec {
            model_identifier: fes_plant::FesPlant::MODEL_IDENTIFIER,
            library: "libFesPlant.so",
            model_description: model_description::<fes_plant::FesPlant>,
            documentation: || documentation::<fes_plant::FesPlant>(fes_plant::DOCUMENTATION),
        },
        FmuSpec {
            model_identifier: fes_controller::FesController::MODEL_IDENTIFIER,
            library: "libFesController.so",
            model_description: model_description::<fes_controller::FesController>,
            documentation: || {
                documentation::<fes_controller::FesController>(fes_controller::DOCUMENTATION)
            },
        },
    ]
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// What every FMU of this workspace does on a refused call: the FMI layer is shared.
const ERRORS: &str = "<h2>Errors and the state machine</h2>\n<p>Every call is checked against the FMI 2.0 state machine. \
A call the state does not allow returns <code>fmi2Error</code> with a message naming the function and the state, and, as FMI 2.0 \
section 2.1.3 says of <code>fmi2Error</code> (\"the simulation cannot be continued with this FMU instance\"), the instance enters \
the error state: from there only the getters (for inspection), <code>fmi2SetFMUstate</code> of a state saved before, \
<code>fmi2Reset</code> and <code>fmi2FreeInstance</code> are accepted. The same holds for any other refused call: a value outside \
its declared <code>min</code>/<code>max</code> (checked by the setters, before the model sees it), a non-finite Real, an unknown \
value reference, a null array with a non-zero count, a bad step. A getter never returns a non-finite Real with \
<code>fmi2OK</code>: it returns <code>fmi2Error</code> naming the variable. Messages go through the logger callback only; the FMU \
writes nothing to the host's stderr, and no panic crosses the C boundary. The GUID is a hash of this modelDescription, and \
a serialized FMU state carries a format version: a state of another version is refused by name.</p>\n";

/// documentation/index.html: the model's own text, the shared error rules, then its
/// variables from the table.
pub fn documentation<M: Model>(body: &str) -> String {
    let defaults = M::default();
    let mut rows = String::new();
    for v in M::variables() {
        let causality = match v.causality {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculated parameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        };
        let start = if v.has_start() {
            start_text(v, &defaults)
        } else {
            String::new()
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name),
            v.value_reference,
            causality,
            start,
            v.unit.unwrap_or(""),
            escape(v.description)
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{name}</title>\
         <style>body{{font-family:sans-serif;max-width:60em;margin:auto}}td,th{{border:1px solid #ccc;padding:2px 6px}}table{{border-collapse:collapse}}</style>\
         </head><body>\n<h1>{name}</h1>\n<p>{description}</p>\n{body}\n{ERRORS}<h2>Variables</h2>\n\
         <table><tr><th>name</th><th>value reference</th><th>causality</th><th>start</th><th>unit</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n",
        name = M::MODEL_NAME,
        description = escape(M::DESCRIPTION),
    )
}

/// Write `<out>/<modelIdentifier>.fmu` from the library in `library_dir`.
pub fn package(spec: &FmuSpec, library_dir: &Path, out: &Path) -> Result<std::path::PathBuf> {
    let library_path = library_dir.join(spec.library);
    let library = std::fs::read(&library_path).with_context(|| {
        format!(
            "reading {} (build it first: cargo build --release)",
            library_path.display()
        )
    })?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let target = out.join(format!("{}.fmu", spec.model_identifier));
    // write to a temporary name and rename, so a failed run leaves no half-written FMU
    let partial = out.join(format!(".{}.fmu.partial", spec.model_identifier));
    {
        let file = std::fs::File::create(&partial)
            .with_context(|| format!("creating {}", partial.display()))?;
        let mut zip = zip::ZipWriter::new(file);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        zip.start_file("modelDescription.xml", options)?;
        zip.write_all((spec.model_description)().as_bytes())?;
        zip.add_directory("binaries/", options)?;
        zip.add_directory("binaries/linux64/", options)?;
        zip.start_file(
            format!("binaries/linux64/{}.so", spec.model_identifier),
            options.unix_permissions(0o755),
        )?;
        zip.write_all(&library)?;
        zip.add_directory("documentation/", options)?;
        zip.start_file("documentation/index.html", options)?;
        zip.write_all((spec.documentation)().as_bytes())?;
        zip.finish()?;
    }
    std::fs::rename(&partial, &target)
        .with_context(|| format!("renaming to {}", target.display()))?;
    Ok(target)
}
