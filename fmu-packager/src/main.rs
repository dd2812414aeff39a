//! `fmu-packager [--library-dir DIR] [--out DIR] [--write-model-descriptions DIR]`
use anyhow::{Result, bail};
use std::path::PathBuf;

fn main() -> Result<()> {
    let mut library_dir = PathBuf::from("target/release");
    let mut out = PathBuf::from("target/fmu");
    let mut descriptions: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = |name: &str| {
            args.next()
                .ok_or_else(|| anyhow::anyhow!("{name} needs a value"))
        };
        match arg.as_str() {
            "--library-dir" => library_dir = value("--library-dir")?.into(),
            "--out" => out = value("--out")?.into(),
            "--write-model-descriptions" => {
                descriptions = Some(value("--write-model-descriptions")?.into())
            }
            other => bail!(
                "unknown argument {other}; usage: fmu-packager [--library-dir DIR] [--out DIR] [--write-model-descriptions DIR]"
            ),
        }
    }
    for spec in fmu_packager::fmus() {
        if let Some(dir) = &descriptions {
            let path = dir.join(format!("{}.xml", spec.model_identifier));
            std::fs::write(&path, (spec.model_description)())?;
            println!("wrote {}", path.display());
            continue;
        }
        let fmu = fmu_packager::package(&spec, &library_dir, &out)?;
        println!("packaged {}", fmu.display());
    }
    Ok(())
}
