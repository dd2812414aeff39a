//! `fmu-packager [--binaries PLATFORM=DIR]... [--out DIR] [--write-model-descriptions DIR]`
use anyhow::{Result, anyhow};
use clap::Parser;
use fmu_packager::{FmiVersion, PLATFORMS, Platform};
use std::path::PathBuf;

/// Package FesPlant.fmu, FesController.fmu and FesStimulator.fmu from the built cdylibs (FMI 2.0 in
/// --out, FMI 3.0 in --out/fmi3), or write their generated modelDescription files (FMI 3.0 in DIR/fmi3)
#[derive(Parser)]
#[command(name = "fmu-packager", version)]
struct Arguments {
    /// A platform's binaries: its folder under binaries/ (linux64, win64, aarch64-linux)
    /// and the cargo output folder holding its cdylibs, e.g.
    /// win64=target/x86_64-pc-windows-gnu/release; repeat for each platform
    /// (default: linux64=target/release)
    #[arg(long = "binaries", value_name = "PLATFORM=DIR")]
    binaries: Vec<String>,
    /// Where to write the .fmu archives
    #[arg(long, default_value = "target/fmu")]
    out: PathBuf,
    /// Write the generated modelDescription XML files here instead of packaging
    #[arg(long)]
    write_model_descriptions: Option<PathBuf>,
}

fn parse_binaries(arguments: &[String]) -> Result<Vec<(Platform, PathBuf)>> {
    if arguments.is_empty() {
        return Ok(vec![(PLATFORMS[0], PathBuf::from("target/release"))]);
    }
    let mut binaries: Vec<(Platform, PathBuf)> = Vec::new();
    for argument in arguments {
        let (folder, dir) = argument
            .split_once('=')
            .ok_or_else(|| anyhow!("--binaries {argument:?}: expected PLATFORM=DIR"))?;
        let platform = Platform::by_folder(folder).ok_or_else(|| {
            let known: Vec<&str> = PLATFORMS.iter().map(|p| p.folder).collect();
            anyhow!(
                "--binaries {argument:?}: unknown platform {folder:?} (expected one of {})",
                known.join(", ")
            )
        })?;
        if binaries.iter().any(|(p, _)| *p == platform) {
            return Err(anyhow!("--binaries: platform {folder} is given twice"));
        }
        binaries.push((platform, PathBuf::from(dir)));
    }
    Ok(binaries)
}

fn main() -> Result<()> {
    let arguments = Arguments::parse();
    let binaries = parse_binaries(&arguments.binaries)?;
    for spec in fmu_packager::fmus() {
        if let Some(dir) = &arguments.write_model_descriptions {
            let path = dir.join(format!("{}.xml", spec.model_identifier));
            std::fs::write(&path, (spec.model_description)())?;
            println!("wrote {}", path.display());
            std::fs::create_dir_all(dir.join("fmi3"))?;
            let path = dir
                .join("fmi3")
                .join(format!("{}.xml", spec.model_identifier));
            std::fs::write(&path, (spec.model_description_fmi3)())?;
            println!("wrote {}", path.display());
            continue;
        }
        for (version, out) in [
            (FmiVersion::V2, arguments.out.clone()),
            (FmiVersion::V3, arguments.out.join("fmi3")),
        ] {
            let fmu = fmu_packager::package_version(&spec, version, &binaries, &out)?;
            let platforms: Vec<&str> = binaries
                .iter()
                .map(|(p, _)| p.folder_for(version))
                .collect();
            println!("packaged {} ({})", fmu.display(), platforms.join(", "));
        }
    }
    Ok(())
}
