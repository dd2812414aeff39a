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
    /// the FMI 3.0 modelDescription.xml, from the same variable table
    pub model_description_fmi3: fn() -> String,
    /// documentation/diagram.svg of the FMI 3.0 archive: the inputs and outputs
    pub diagram: fn() -> String,
}

/// Which FMI version an archive is packaged for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    V2,
    V3,
}

/// A platform the FMUs are built for: its folder under binaries/, the Rust target that
/// builds it, and what that target names a cdylib.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Platform {
    /// FMI 2.0's platform name, or FMI 3.0's platform tuple where 2.0 has none
    pub folder: &'static str,
    /// FMI 3.0's platform tuple (`x86_64-linux`, `x86_64-windows`, `aarch64-linux`)
    pub fmi3_folder: &'static str,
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
        fmi3_folder: "x86_64-linux",
        rust_target: "x86_64-unknown-linux-gnu",
        cdylib_prefix: "lib",
        suffix: ".so",
        machine: Machine::Elf(0x3e),
    },
    Platform {
        folder: "win64",
        fmi3_folder: "x86_64-windows",
        rust_target: "x86_64-pc-windows-gnu",
        cdylib_prefix: "",
        suffix: ".dll",
        machine: Machine::Pe(0x8664),
    },
    Platform {
        folder: "aarch64-linux",
        fmi3_folder: "aarch64-linux",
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
        self.entry_for(FmiVersion::V2, model_identifier)
    }

    /// The binary's place in an FMU of `version`.
    pub fn entry_for(&self, version: FmiVersion, model_identifier: &str) -> String {
        format!(
            "binaries/{}/{model_identifier}{}",
            self.folder_for(version),
            self.suffix
        )
    }

    /// The folder under binaries/ in an FMU of `version`.
    pub fn folder_for(&self, version: FmiVersion) -> &'static str {
        match version {
            FmiVersion::V2 => self.folder,
            FmiVersion::V3 => self.fmi3_folder,
        }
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
            model_description_fmi3: fmi_boundary::description::model_description3::<
                fes_plant::FesPlant,
            >,
            diagram: diagram::<fes_plant::FesPlant>,
        },
        FmuSpec {
            model_identifier: fes_controller::FesController::MODEL_IDENTIFIER,
            model_description: model_description::<fes_controller::FesController>,
            documentation: || {
                documentation::<fes_controller::FesController>(fes_controller::DOCUMENTATION)
            },
            model_description_fmi3: fmi_boundary::description::model_description3::<
                fes_controller::FesController,
            >,
            diagram: diagram::<fes_controller::FesController>,
        },
        FmuSpec {
            model_identifier: fes_stimulator::FesStimulator::MODEL_IDENTIFIER,
            model_description: model_description::<fes_stimulator::FesStimulator>,
            documentation: || {
                documentation::<fes_stimulator::FesStimulator>(fes_stimulator::DOCUMENTATION)
            },
            model_description_fmi3: fmi_boundary::description::model_description3::<
                fes_stimulator::FesStimulator,
            >,
            diagram: diagram::<fes_stimulator::FesStimulator>,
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
            Causality::StructuralParameter => "structural parameter (FMI 3.0 only)",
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
    package_version(spec, FmiVersion::V2, binaries, out)
}

/// The licence of the FMUs (FMI 3.0's documentation/licenses/).
const LICENSE: &str = "This FMU is part of fes-ilc and is licensed under the MIT license or the Apache License 2.0, at your option (SPDX: MIT OR Apache-2.0).\n";

/// documentation/diagram.svg: the model as a block, its inputs on the left and its
/// outputs on the right, from the variable table.
pub fn diagram<M: Model>() -> String {
    let inputs: Vec<&str> = M::variables()
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| v.name)
        .collect();
    let outputs: Vec<&str> = M::variables()
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| v.name)
        .collect();
    let rows = inputs.len().max(outputs.len()).max(1);
    let height = 40 + rows * 22;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"640\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"13\">\n<rect x=\"200\" y=\"10\" width=\"240\" height=\"{}\" fill=\"#eef\" stroke=\"#335\"/>\n<text x=\"320\" y=\"30\" text-anchor=\"middle\" font-weight=\"bold\">{}</text>\n",
        height - 20,
        escape(M::MODEL_NAME)
    );
    for (i, name) in inputs.iter().enumerate() {
        let y = 52 + i * 22;
        svg.push_str(&format!(
            "<line x1=\"130\" y1=\"{y}\" x2=\"200\" y2=\"{y}\" stroke=\"#335\"/><text x=\"125\" y=\"{}\" text-anchor=\"end\">{}</text>\n",
            y + 4,
            escape(name)
        ));
    }
    for (i, name) in outputs.iter().enumerate() {
        let y = 52 + i * 22;
        svg.push_str(&format!(
            "<line x1=\"440\" y1=\"{y}\" x2=\"510\" y2=\"{y}\" stroke=\"#335\"/><text x=\"515\" y=\"{}\">{}</text>\n",
            y + 4,
            escape(name)
        ));
    }
    svg.push_str("</svg>\n");
    svg
}

/// Write `<out>/<modelIdentifier>.fmu` for FMI `version` with one binary for each
/// `(platform, folder holding that platform's cdylib)`: binaries/ under FMI 2.0's
/// platform names or FMI 3.0's platform tuples, the version's modelDescription.xml,
/// and documentation/ (FMI 3.0: index.html, diagram.svg and licenses/license.txt).
/// Every binary is read and checked before anything is written.
pub fn package_version(
    spec: &FmuSpec,
    version: FmiVersion,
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
        // every entry at the zip format's first date (1980-01-01 00:00), not at the build's
        // time: the same sources give the same archive, byte for byte
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default());
        zip.start_file("modelDescription.xml", options)?;
        let description = match version {
            FmiVersion::V2 => (spec.model_description)(),
            FmiVersion::V3 => (spec.model_description_fmi3)(),
        };
        zip.write_all(description.as_bytes())?;
        zip.add_directory("binaries/", options)?;
        for (platform, library) in &libraries {
            zip.add_directory(
                format!("binaries/{}/", platform.folder_for(version)),
                options,
            )?;
            zip.start_file(
                platform.entry_for(version, spec.model_identifier),
                options.unix_permissions(0o755),
            )?;
            zip.write_all(library)?;
        }
        zip.add_directory("documentation/", options)?;
        zip.start_file("documentation/index.html", options)?;
        zip.write_all((spec.documentation)().as_bytes())?;
        if version == FmiVersion::V3 {
            zip.start_file("documentation/diagram.svg", options)?;
            zip.write_all((spec.diagram)().as_bytes())?;
            zip.add_directory("documentation/licenses/", options)?;
            zip.start_file("documentation/licenses/license.txt", options)?;
            zip.write_all(LICENSE.as_bytes())?;
        }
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
