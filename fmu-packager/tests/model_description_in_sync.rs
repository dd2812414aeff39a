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
    }
}

#[test]
fn variable_tables_are_consistent() {
    assert_eq!(check_table::<fes_plant::FesPlant>(), Vec::<String>::new());
    assert_eq!(
        check_table::<fes_controller::FesController>(),
        Vec::<String>::new()
    );
}
