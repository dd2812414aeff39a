//! `fmu-packager [--library-dir DIR] [--out DIR] [--write-model-descriptions DIR]`
use anyhow::Result;
use clap::Parser;
use std::path::PathBuf;

/// Package FesPlant.fmu and FesController.fmu from the built cdylibs, or write their
/// generated modelDescription files
#[derive(Parser)]
#[command(name = "fmu-packager", version)]
struct Arguments {
    /// Where the release cdylibs are (libFesPlant.so, libFesController.so)
    #[arg(long, default_value = "target/release")]
    library_dir: PathBuf,
    /// Where to write the .fmu archives
    #[arg(long, default_value = "target/fmu")]
    out: PathBuf,
    /// Write the generated modelDescription XML files here instead of packaging
    #[arg(long)]
    write_model_descriptions: Option<PathBuf>,
}

fn main() -> Result<()> {
    let arguments = Arguments::parse();
    for spec in fmu_packager::fmus() {
        if let Some(dir) = &arguments.write_model_descriptions {
            let path = dir.join(format!("{}.xml", spec.model_identifier));
            std::fs::write(&path, (spec.model_description)())?;
            println!("wrote {}", path.display());
            continue;
        }
        let fmu = fmu_packager::package(&spec, &arguments.library_dir, &arguments.out)?;
        println!("packaged {}", fmu.display());
    }
    Ok(())
}
