//! Build the `.fmu` archives: modelDescription.xml from the variable table, one
//! binary per platform (`binaries/linux64/<modelIdentifier>.so`,
//! `binaries/win64/<modelIdentifier>.dll`, `binaries/aarch64-linux/<modelIdentifier>.so`),
//! and `documentation/index.html`.
#![forbid(unsafe_code)]

use anyhow::{Context, Result};
use fmi_boundary::description::{model_description, start_text};
use fmi_boundary::model::{Causality, Model};
use std::io::Write;
use std::path::Path;

/// One FMU this workspace builds.
pub struct FmuSpec {
    pub model_identifier: &'static str,
    pub model_description: fn() -> String,
    pub documentation: fn() -> String,
}

/// A platform the FMUs are built for: its folder under binaries/, the Rust target that
/// builds it, and what that target names a cdylib.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Platform {
    /// FMI 2.0's platform name, or FMI 3.0's platform tuple where 2.0 has none
    pub folder: &'static str,
    pub rust_target: &'static str,
    /// `lib` on Unix, nothing on Windows
    pub cdylib_prefix: &'static str,
    pub suffix: &'static str,
    /// what the binary's header must say: ELF e_machine or PE Machine
    machine: Machine,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Machine {
    Elf(u16),
    Pe(u16),
}

/// Every platform `scripts/build-fmus` builds by default.
pub const PLATFORMS: [Platform; 3] = [
    Platform {
        folder: "linux64",
        rust_target: "x86_64-unknown-linux-gnu",
        cdylib_prefix: "lib",
        suffix: ".so",
        machine: Machine::Elf(0x3e),
    },
    Platform {
        folder: "win64",
        rust_target: "x86_64-pc-windows-gnu",
        cdylib_prefix: "",
        suffix: ".dll",
        machine: Machine::Pe(0x8664),
    },
    Platform {
        folder: "aarch64-linux",
        rust_target: "aarch64-unknown-linux-gnu",
        cdylib_prefix: "lib",
        suffix: ".so",
        machine: Machine::Elf(0xb7),
    },
];

impl Platform {
    /// The platform whose binaries/ folder is `folder`.
    pub fn by_folder(folder: &str) -> Option<Platform> {
        PLATFORMS.iter().copied().find(|p| p.folder == folder)
    }

    /// The file cargo writes for the cdylib `name` on this platform.
    pub fn cdylib(&self, name: &str) -> String {
        format!("{}{name}{}", self.cdylib_prefix, self.suffix)
    }

    /// The binary's place in the FMU.
    pub fn entry(&self, model_identifier: &str) -> String {
        format!("binaries/{}/{model_identifier}{}", self.folder, self.suffix)
    }

    /// Whether `binary` is a shared library for this platform, from its header: an ELF
    /// of this machine, or a PE image of this machine that is a DLL.
    pub fn check_binary(&self, binary: &[u8]) -> Result<(), String> {
        let u16_at = |i: usize| {
            binary
                .get(i..i + 2)
                .map(|b| u16::from_le_bytes([b[0], b[1]]))
        };
        let u32_at = |i: usize| {
            binary
                .get(i..i + 4)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
        };
        let found = if binary.starts_with(b"\x7fELF") {
            // e_type 3 is a shared object
            match (u16_at(16), u16_at(18)) {
                (Some(3), Some(machine)) => Some(Machine::Elf(machine)),
                _ => None,
            }
        } else if binary.starts_with(b"MZ") {
            u32_at(0x3c).and_then(|pe| {
                let is_dll = u16_at(pe + 22).is_some_and(|c| c & 0x2000 != 0);
                (binary.get(pe..pe + 4) == Some(b"PE\0\0") && is_dll)
                    .then(|| u16_at(pe + 4).map(Machine::Pe))
                    .flatten()
            })
        } else {
            None
        };
        match found {
            Some(machine) if machine == self.machine => Ok(()),
            Some(machine) => Err(format!(
                "is a shared library for {machine:?}, not for {} ({:?})",
                self.folder, self.machine
            )),
            None => Err(format!(
                "is not a shared library ({} expects {:?})",
                self.folder, self.machine
            )),
        }
    }
}

pub fn fmus() -> [FmuSpec; 3] {
    [
        FmuSpec {
            model_identifier: fes_plant::FesPlant::MODEL_IDENTIFIER,
            model_description: model_description::<fes_plant::FesPlant>,
            documentation: || documentation::<fes_plant::FesPlant>(fes_plant::DOCUMENTATION),
        },
        FmuSpec {
            model_identifier: fes_controller::FesController::MODEL_IDENTIFIER,
            model_description: model_description::<fes_controller::FesController>,
            documentation: || {
                documentation::<fes_controller::FesController>(fes_controller::DOCUMENTATION)
            },
        },
        FmuSpec {
            model_identifier: fes_stimulator::FesStimulator::MODEL_IDENTIFIER,
            model_description: model_description::<fes_stimulator::FesStimulator>,
            documentation: || {
                documentation::<fes_stimulator::FesStimulator>(fes_stimulator::DOCUMENTATION)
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

/// Write `<out>/<modelIdentifier>.fmu` with one binary for each `(platform, folder
/// holding that platform's cdylib)`. Every binary is read and checked before anything
/// is written.
pub fn package(
    spec: &FmuSpec,
    binaries: &[(Platform, std::path::PathBuf)],
    out: &Path,
) -> Result<std::path::PathBuf> {
    anyhow::ensure!(
        !binaries.is_empty(),
        "no platform to package {}",
        spec.model_identifier
    );
    let mut libraries = Vec::with_capacity(binaries.len());
    for (platform, library_dir) in binaries {
        let library_path = library_dir.join(platform.cdylib(spec.model_identifier));
        let library = std::fs::read(&library_path).with_context(|| {
            format!(
                "reading {} (build it first: cargo build --release --target {})",
                library_path.display(),
                platform.rust_target
            )
        })?;
        platform
            .check_binary(&library)
            .map_err(|e| anyhow::anyhow!("{} {e}", library_path.display()))?;
        libraries.push((platform, library));
    }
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
        for (platform, library) in &libraries {
            zip.add_directory(format!("binaries/{}/", platform.folder), options)?;
            zip.start_file(
                platform.entry(spec.model_identifier),
                options.unix_permissions(0o755),
            )?;
            zip.write_all(library)?;
        }
        zip.add_directory("documentation/", options)?;
        zip.start_file("documentation/index.html", options)?;
        zip.write_all((spec.documentation)().as_bytes())?;
        zip.finish()?;
    }
    std::fs::rename(&partial, &target)
        .with_context(|| format!("renaming to {}", target.display()))?;
    Ok(target)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn elf(e_type: u16, machine: u16) -> Vec<u8> {
        let mut bytes = vec![0u8; 64];
        bytes[..4].copy_from_slice(b"\x7fELF");
        bytes[16..18].copy_from_slice(&e_type.to_le_bytes());
        bytes[18..20].copy_from_slice(&machine.to_le_bytes());
        bytes
    }

    fn pe(machine: u16, characteristics: u16) -> Vec<u8> {
        let mut bytes = vec![0u8; 0x80];
        bytes[..2].copy_from_slice(b"MZ");
        bytes[0x3c..0x40].copy_from_slice(&0x40u32.to_le_bytes());
        bytes[0x40..0x44].copy_from_slice(b"PE\0\0");
        bytes[0x44..0x46].copy_from_slice(&machine.to_le_bytes());
        bytes[0x56..0x58].copy_from_slice(&characteristics.to_le_bytes());
        bytes
    }

    #[test]
    fn a_binary_is_packaged_only_for_the_platform_it_was_built_for() {
        let [linux64, win64, aarch64] = PLATFORMS;
        // ELF machines 0x3e (x86-64) and 0xb7 (AArch64); PE machine 0x8664, DLL bit 0x2000
        assert_eq!(linux64.check_binary(&elf(3, 0x3e)), Ok(()));
        assert_eq!(aarch64.check_binary(&elf(3, 0xb7)), Ok(()));
        assert_eq!(win64.check_binary(&pe(0x8664, 0x2022)), Ok(()));
        assert!(
            linux64
                .check_binary(&elf(3, 0xb7))
                .unwrap_err()
                .contains("not for linux64")
        );
        assert!(aarch64.check_binary(&elf(3, 0x3e)).is_err());
        assert!(win64.check_binary(&elf(3, 0x3e)).is_err());
        assert!(linux64.check_binary(&pe(0x8664, 0x2022)).is_err());
        // an executable is not a shared library
        assert!(linux64.check_binary(&elf(2, 0x3e)).is_err());
        assert!(win64.check_binary(&pe(0x8664, 0x0022)).is_err());
        // nor is a truncated header or text
        assert!(win64.check_binary(b"MZ").is_err());
        assert!(linux64.check_binary(b"\x7fELF").is_err());
        assert!(linux64.check_binary(b"not a library").is_err());
    }

    #[test]
    fn each_platform_names_its_cdylib_and_its_place_in_the_fmu() {
        let [linux64, win64, aarch64] = PLATFORMS;
        assert_eq!(linux64.cdylib("FesPlant"), "libFesPlant.so");
        assert_eq!(win64.cdylib("FesPlant"), "FesPlant.dll");
        assert_eq!(win64.entry("FesPlant"), "binaries/win64/FesPlant.dll");
        assert_eq!(
            aarch64.entry("FesPlant"),
            "binaries/aarch64-linux/FesPlant.so"
        );
        assert_eq!(Platform::by_folder("aarch64-linux"), Some(aarch64));
        assert_eq!(Platform::by_folder("darwin64"), None);
    }
}
