//! The checked-in modelDescription/*.xml must be what the variable tables generate.
//! After changing a table, refresh them with
//! `cargo run -p fmu-packager -- --write-model-descriptions modelDescription`.

use fmi_boundary::description::check_table;

#[test]
fn checked_in_model_descriptions_match_the_code() {
    for spec in fmu_packager::fmus() {
        let path = format!(
            "{}/../modelDescription/{}.xml",
            env!("CARGO_MANIFEST_DIR"),
            spec.model_identifier
        );
        let checked_in = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert!(
            checked_in == (spec.model_description)(),
            "{path} differs from the variable table; run cargo run -p fmu-packager -- --write-model-descriptions modelDescription"
        );
        let path = format!(
            "{}/../modelDescription/fmi3/{}.xml",
            env!("CARGO_MANIFEST_DIR"),
            spec.model_identifier
        );
        let checked_in = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert!(
            checked_in == (spec.model_description_fmi3)(),
            "{path} differs from the variable table; run cargo run -p fmu-packager -- --write-model-descriptions modelDescription"
        );
    }
}

#[test]
fn variable_tables_are_consistent() {
    assert_eq!(check_table::<fes_plant::FesPlant>(), Vec::<String>::new());
    assert_eq!(
        check_table::<fes_controller::FesController>(),
        Vec::<String>::new()
    );
    assert_eq!(
        check_table::<fes_stimulator::FesStimulator>(),
        Vec::<String>::new()
    );
    use fmi_boundary::description::fmi3::check_table as check_fmi3;
    assert_eq!(check_fmi3::<fes_plant::FesPlant>(), Vec::<String>::new());
    assert_eq!(
        check_fmi3::<fes_controller::FesController>(),
        Vec::<String>::new()
    );
    assert_eq!(
        check_fmi3::<fes_stimulator::FesStimulator>(),
        Vec::<String>::new()
    );
}

/// The FMI 2.0 modelDescription leaves out exactly the FMI 3.0-only rows, and the FMI
/// 3.0 one has every row (plus time): one table, two files.
#[test]
fn both_versions_come_from_one_table() {
    use fmi_boundary::model::Model;
    let table = fes_controller::FesController::variables();
    let fmi2 = (fmu_packager::fmus()[1].model_description)();
    let fmi3 = (fmu_packager::fmus()[1].model_description_fmi3)();
    for v in table {
        let in_fmi2 = fmi2.contains(&format!("name=\"{}\"", v.name));
        assert_eq!(in_fmi2, !v.fmi3_only(), "{} in the FMI 2.0 file", v.name);
        assert!(
            fmi3.contains(&format!("name=\"{}\"", v.name)),
            "{} in the FMI 3.0 file",
            v.name
        );
    }
    assert!(fmi3.contains(r#"<Dimension valueReference="30"/>"#));
    assert!(fmi3.contains(r#"name="time" valueReference="999999" causality="independent""#));
}
