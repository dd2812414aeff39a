//! Every FMU we ship carries one binary per platform, each a shared library of that
//! platform's format and machine that exports every function FMI 2.0 requires of a
//! co-simulation FMU; the Windows DLLs need nothing that Windows 10 does not ship.
//! Reads target/fmu/*.fmu as scripts/build-fmus packages them (all platforms).

use object::{Architecture, BinaryFormat, Object};
use std::collections::BTreeSet;
use std::io::Read;

/// FMI 2.0 section 2.1 (fmi2Functions.h): the functions common to both interfaces and
/// those of co-simulation (section 4.2); a co-simulation-only FMU exports these.
const FMI2_COSIMULATION_FUNCTIONS: [&str; 34] = [
    // 2.1.4 inquire platform and version
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    // 2.1.5 creation, destruction and logging
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    // 2.1.6 initialization, termination, resetting
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    // 2.1.7 getting and setting variable values
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    // 2.1.8 getting and setting the complete FMU state
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    // 2.1.9 partial derivatives
    "fmi2GetDirectionalDerivative",
    // 4.2.1 transfer of input / output values and parameters
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    // 4.2.2 computation
    "fmi2DoStep",
    "fmi2CancelStep",
    // 4.2.3 retrieving status information from the slave
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// FMI 3.0 (fmi3Functions.h): every function, those of every interface type; an FMU
/// exports all of them whatever interfaces it declares (fmpy binds them all), and ours
/// refuse what they do not provide.
const FMI3_FUNCTIONS: [&str; 75] = [
    "fmi3ActivateModelPartition",
    "fmi3CompletedIntegratorStep",
    "fmi3DeserializeFMUState",
    "fmi3DoStep",
    "fmi3EnterConfigurationMode",
    "fmi3EnterContinuousTimeMode",
    "fmi3EnterEventMode",
    "fmi3EnterInitializationMode",
    "fmi3EnterStepMode",
    "fmi3EvaluateDiscreteStates",
    "fmi3ExitConfigurationMode",
    "fmi3ExitInitializationMode",
    "fmi3FreeFMUState",
    "fmi3FreeInstance",
    "fmi3GetAdjointDerivative",
    "fmi3GetBinary",
    "fmi3GetBoolean",
    "fmi3GetClock",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetContinuousStates",
    "fmi3GetDirectionalDerivative",
    "fmi3GetEventIndicators",
    "fmi3GetFMUState",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt16",
    "fmi3GetInt32",
    "fmi3GetInt64",
    "fmi3GetInt8",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetOutputDerivatives",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3GetString",
    "fmi3GetUInt16",
    "fmi3GetUInt32",
    "fmi3GetUInt64",
    "fmi3GetUInt8",
    "fmi3GetVariableDependencies",
    "fmi3GetVersion",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateScheduledExecution",
    "fmi3Reset",
    "fmi3SerializeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SetBinary",
    "fmi3SetBoolean",
    "fmi3SetClock",
    "fmi3SetContinuousStates",
    "fmi3SetDebugLogging",
    "fmi3SetFMUState",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt16",
    "fmi3SetInt32",
    "fmi3SetInt64",
    "fmi3SetInt8",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3SetString",
    "fmi3SetTime",
    "fmi3SetUInt16",
    "fmi3SetUInt32",
    "fmi3SetUInt64",
    "fmi3SetUInt8",
    "fmi3Terminate",
    "fmi3UpdateDiscreteStates",
];

/// The system DLLs that every Windows 10 (and 11) x64 installation has, and that the
/// Rust standard library for x86_64-pc-windows-gnu may import.
fn is_windows_10_system_dll(name: &str) -> bool {
    let name = name.to_ascii_lowercase();
    matches!(
        name.as_str(),
        "kernel32.dll"
            | "ntdll.dll"
            | "msvcrt.dll"
            | "userenv.dll"
            | "ws2_32.dll"
            | "advapi32.dll"
            | "bcrypt.dll"
            | "bcryptprimitives.dll"
            | "shell32.dll"
            | "ole32.dll"
            // the serial port's device enumeration (FesStimulator, through serialport):
            // both in System32 of every Windows since 2000
            | "setupapi.dll"
            | "cfgmgr32.dll"
    ) || name.starts_with("api-ms-win-core-")
}

struct Platform {
    folder: &'static str,
    suffix: &'static str,
    format: BinaryFormat,
    architecture: Architecture,
}

const PLATFORMS: [Platform; 3] = [
    Platform {
        folder: "linux64",
        suffix: ".so",
        format: BinaryFormat::Elf,
        architecture: Architecture::X86_64,
    },
    Platform {
        folder: "win64",
        suffix: ".dll",
        format: BinaryFormat::Pe,
        architecture: Architecture::X86_64,
    },
    Platform {
        folder: "aarch64-linux",
        suffix: ".so",
        format: BinaryFormat::Elf,
        architecture: Architecture::Aarch64,
    },
];

/// The functions of `required` that the binary `file` does not export.
fn not_exported<'a>(file: &object::File, required: &[&'a str]) -> Vec<&'a str> {
    let exports: BTreeSet<String> = file
        .exports()
        .unwrap()
        .iter()
        .map(|e| String::from_utf8_lossy(e.name()).into_owned())
        .collect();
    required
        .iter()
        .copied()
        .filter(|f| !exports.contains(*f))
        .collect()
}

fn archive_entries(model: &str) -> Vec<(String, Vec<u8>)> {
    let path = integration_tests::workspace()
        .join("target/fmu")
        .join(format!("{model}.fmu"));
    let file = std::fs::File::open(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; build the FMUs with scripts/build-fmus",
            path.display()
        )
    });
    let mut zip = zip::ZipArchive::new(file).unwrap();
    (0..zip.len())
        .map(|i| {
            let mut entry = zip.by_index(i).unwrap();
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).unwrap();
            (entry.name().unwrap().into_owned(), bytes)
        })
        .collect()
}

#[test]
fn every_fmu_has_one_binary_per_platform_exporting_every_fmi2_function() {
    for model in ["FesPlant", "FesController", "FesStimulator"] {
        let entries = archive_entries(model);
        let binaries: BTreeSet<&str> = entries
            .iter()
            .map(|(name, _)| name.as_str())
            .filter(|name| name.starts_with("binaries/") && !name.ends_with('/'))
            .collect();
        let expected: BTreeSet<String> = PLATFORMS
            .iter()
            .map(|p| format!("binaries/{}/{model}{}", p.folder, p.suffix))
            .collect();
        assert_eq!(
            binaries,
            expected.iter().map(String::as_str).collect(),
            "{model}.fmu: the binaries are not one per platform"
        );
        for platform in &PLATFORMS {
            let name = format!("binaries/{}/{model}{}", platform.folder, platform.suffix);
            let bytes = &entries.iter().find(|(n, _)| *n == name).unwrap().1;
            let file = object::File::parse(bytes.as_slice())
                .unwrap_or_else(|e| panic!("{model}.fmu {name}: not an object file: {e}"));
            assert_eq!(file.format(), platform.format, "{model}.fmu {name}: format");
            assert_eq!(
                file.architecture(),
                platform.architecture,
                "{model}.fmu {name}: machine"
            );
            let missing = not_exported(&file, &FMI2_COSIMULATION_FUNCTIONS);
            assert!(
                missing.is_empty(),
                "{model}.fmu {name} does not export {missing:?}"
            );
            if platform.format == BinaryFormat::Pe {
                let libraries: BTreeSet<String> = file
                    .imports()
                    .unwrap()
                    .iter()
                    .map(|i| String::from_utf8_lossy(i.library()).into_owned())
                    .collect();
                let foreign: Vec<&String> = libraries
                    .iter()
                    .filter(|l| !is_windows_10_system_dll(l))
                    .collect();
                assert!(
                    foreign.is_empty(),
                    "{model}.fmu {name} needs DLLs that Windows does not ship: {foreign:?} (all: {libraries:?})"
                );
            }
        }
    }
}

/// FMI 3.0's platform tuple of each platform's binaries/ folder.
fn fmi3_folder(fmi2_folder: &str) -> &'static str {
    match fmi2_folder {
        "linux64" => "x86_64-linux",
        "win64" => "x86_64-windows",
        _ => "aarch64-linux",
    }
}

#[test]
fn every_fmi3_archive_has_the_same_binaries_under_platform_tuples_exporting_every_fmi3_function() {
    for model in ["FesPlant", "FesController", "FesStimulator"] {
        let fmi2 = archive_entries(model);
        let fmi3 = archive_entries(&format!("fmi3/{model}"));
        for platform in &PLATFORMS {
            let name2 = format!("binaries/{}/{model}{}", platform.folder, platform.suffix);
            let name3 = format!(
                "binaries/{}/{model}{}",
                fmi3_folder(platform.folder),
                platform.suffix
            );
            let bytes = &fmi3
                .iter()
                .find(|(n, _)| *n == name3)
                .unwrap_or_else(|| panic!("fmi3/{model}.fmu has no {name3}"))
                .1;
            let same = &fmi2.iter().find(|(n, _)| *n == name2).unwrap().1;
            assert!(
                bytes == same,
                "fmi3/{model}.fmu {name3} is not the binary of {model}.fmu"
            );
            let file = object::File::parse(bytes.as_slice()).unwrap();
            let missing = not_exported(&file, &FMI3_FUNCTIONS);
            assert!(
                missing.is_empty(),
                "fmi3/{model}.fmu {name3} does not export {missing:?}"
            );
        }
        let names: BTreeSet<&str> = fmi3.iter().map(|(n, _)| n.as_str()).collect();
        for required in [
            "documentation/index.html",
            "documentation/diagram.svg",
            "documentation/licenses/license.txt",
        ] {
            assert!(
                names.contains(required),
                "fmi3/{model}.fmu has no {required}"
            );
        }
    }
    for (model, generated) in [
        (
            "FesPlant",
            fmi_boundary::description::model_description3::<fes_plant::FesPlant>(),
        ),
        (
            "FesController",
            fmi_boundary::description::model_description3::<fes_controller::FesController>(),
        ),
        (
            "FesStimulator",
            fmi_boundary::description::model_description3::<fes_stimulator::FesStimulator>(),
        ),
    ] {
        let entries = archive_entries(&format!("fmi3/{model}"));
        let description = &entries
            .iter()
            .find(|(n, _)| n == "modelDescription.xml")
            .unwrap()
            .1;
        assert_eq!(
            String::from_utf8_lossy(description),
            generated,
            "fmi3/{model}.fmu: modelDescription.xml"
        );
    }
}

#[test]
fn every_binary_carries_the_same_model_description() {
    // one modelDescription.xml per archive, so one GUID for all its binaries; and it is
    // the one the code generates
    for (model, generated) in [
        (
            "FesPlant",
            fmi_boundary::description::model_description::<fes_plant::FesPlant>(),
        ),
        (
            "FesController",
            fmi_boundary::description::model_description::<fes_controller::FesController>(),
        ),
        (
            "FesStimulator",
            fmi_boundary::description::model_description::<fes_stimulator::FesStimulator>(),
        ),
    ] {
        let entries = archive_entries(model);
        let descriptions: Vec<&Vec<u8>> = entries
            .iter()
            .filter(|(n, _)| n.ends_with("modelDescription.xml"))
            .map(|(_, b)| b)
            .collect();
        assert_eq!(
            descriptions.len(),
            1,
            "{model}.fmu: modelDescription.xml count"
        );
        assert_eq!(
            String::from_utf8_lossy(descriptions[0]),
            generated,
            "{model}.fmu: modelDescription.xml is not the generated one"
        );
    }
}
