//! SSP 1.0 systems: the paper system exported and run back gives the TOML run's series
//! exactly; bad archives and descriptions are refused with the element and its line,
//! exit status 2, and nothing written outside the private temporary folder.

mod common;
use common::{Table, fes_ilc, fmu, workspace};
use std::io::Write;
use std::path::{Path, PathBuf};

fn paper_toml() -> String {
    workspace()
        .join("orchestrator/systems/paper.toml")
        .to_string_lossy()
        .into_owned()
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let table = Table::read(path);
    let numbers = table.numbers();
    (table.header, numbers)
}

fn max_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len(), "the runs have different lengths");
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_paper_system_exported_and_run_back_gives_the_toml_runs_series_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let ssp = dir.path().join("paper.ssp");
    let ssp = ssp.to_str().unwrap();
    let export = fes_ilc(&["-q", "ssp", "export", &paper_toml(), "--out", ssp]);
    assert_eq!(export.code, 0, "{}", export.stderr);
    for jacobi in [false, true] {
        let toml_out = dir.path().join(format!("toml{jacobi}"));
        let ssp_out = dir.path().join(format!("ssp{jacobi}"));
        let mut args = vec!["-q", "run"];
        if jacobi {
            args.push("--jacobi");
        }
        let a = fes_ilc(
            &[
                &args[..],
                &[&paper_toml(), "--out", toml_out.to_str().unwrap()],
            ]
            .concat(),
        );
        assert_eq!(a.code, 0, "{}", a.stderr);
        let b = fes_ilc(&[&args[..], &[ssp, "--out", ssp_out.to_str().unwrap()]].concat());
        assert_eq!(b.code, 0, "{}", b.stderr);
        let (ha, ra) = read_csv(&toml_out.join("signals.csv"));
        let (hb, rb) = read_csv(&ssp_out.join("signals.csv"));
        assert_eq!(ha, hb, "the same signals are recorded");
        assert_eq!(ra.len(), 16 * 201 + 1);
        assert_eq!(max_difference(&ra, &rb), 0.0, "jacobi = {jacobi}");
        // the per-trial metrics travel in the archive's annotation too
        assert_eq!(
            std::fs::read_to_string(toml_out.join("trials.json")).unwrap(),
            std::fs::read_to_string(ssp_out.join("trials.json")).unwrap()
        );
    }
    // an override given to the export is in the archive's parameter set
    let tuned = dir.path().join("tuned.ssp");
    let tuned = tuned.to_str().unwrap();
    let o = fes_ilc(&[
        "-q",
        "ssp",
        "export",
        &paper_toml(),
        "--set",
        "controller.L=0.2",
        "--out",
        tuned,
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let out = dir.path().join("tuned");
    let o = fes_ilc(&["-q", "run", tuned, "--out", out.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let trials: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trials.json")).unwrap()).unwrap();
    // the paper's Table 3 at L = 0.2, trial 8 (0.0066; the L = 0.1 run has 0.0091 there)
    let tables: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(workspace().join("orchestrator/data/paper-tables.json")).unwrap(),
    )
    .unwrap();
    let paper = tables["table3_p_ilc"]["rmse"]["0.2"][7].as_f64().unwrap();
    let rmse = trials[7]["rmse"].as_f64().unwrap();
    assert!(
        (rmse - paper).abs() <= 0.0005,
        "trial 8 at L = 0.2: {rmse} vs the paper's {paper}"
    );
    let o = fes_ilc(&[
        "-q",
        "ssp",
        "export",
        &paper_toml(),
        "--set",
        "controller.nothing=1",
        "--out",
        tuned,
    ]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("has no variable nothing"), "{}", o.stderr);
}

const HEADER: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    version="1.0" name="test">
"#;

/// A plant-only system: the plant with its stimulation input declared, and whatever
/// `body` adds inside ssd:System.
fn description(component: &str, body: &str) -> String {
    format!(
        "{HEADER}  <ssd:System name=\"top\">\n    <ssd:Elements>\n{component}\n    </ssd:Elements>\n{body}\n  </ssd:System>\n  <ssd:DefaultExperiment startTime=\"0\" stopTime=\"1\"/>\n</ssd:SystemStructureDescription>\n"
    )
}

const PLANTS: &str = r#"      <ssd:Component name="plant" source="resources/FesPlant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="stimulation" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="position" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="other" source="resources/FesPlant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="stimulation" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="position" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>"#;

fn ssp(dir: &Path, name: &str, entries: &[(&str, Vec<u8>)]) -> PathBuf {
    let path = dir.join(name);
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    for (entry, bytes) in entries {
        zip.start_file(*entry, options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
    path
}

fn plant_bytes() -> Vec<u8> {
    std::fs::read(fmu("FesPlant")).unwrap()
}

/// The 1-based line of the first line of `text` holding `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{needle:?} not in the test's text"))
        + 1
}

/// `fes-ilc run` of an archive with `ssd` (and the plant FMU) must exit 2 naming
/// `expected`, the element and the line holding `needle`; nothing is written.
fn refused(ssd: &str, needle: &str, element: &str, expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    let archive = ssp(
        dir.path(),
        "bad.ssp",
        &[
            ("SystemStructure.ssd", ssd.as_bytes().to_vec()),
            ("resources/FesPlant.fmu", plant_bytes()),
        ],
    );
    let out = dir.path().join("out");
    let o = fes_ilc(&[
        "run",
        archive.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    let line = format!("line {}", line_of(ssd, needle));
    for part in [expected, element, &line, "bad.ssp (SystemStructure.ssd)"] {
        assert!(
            o.stderr.contains(part),
            "expected {part:?} in: {}",
            o.stderr
        );
    }
    assert!(!out.exists(), "nothing is written for a refused system");
}

#[test]
fn a_plant_only_archive_written_by_hand_runs() {
    // the same shape as the refused ones below, valid: it must run, else the refusals
    // would prove nothing
    let ssd = description(
        PLANTS,
        r#"    <ssd:Connections>
      <ssd:Connection startElement="plant" startConnector="position" endElement="other" endConnector="stimulation"/>
    </ssd:Connections>"#,
    )
    .replace("stopTime=\"1\"/>", "stopTime=\"1\">\n    <ssd:Annotations><ssc:Annotation type=\"com.opensimulationplatform\"><osp:Algorithm xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\"><osp:FixedStepAlgorithm baseStepSize=\"0.05\"/></osp:Algorithm></ssc:Annotation></ssd:Annotations>\n  </ssd:DefaultExperiment>");
    let dir = tempfile::tempdir().unwrap();
    let archive = ssp(
        dir.path(),
        "good.ssp",
        &[
            ("SystemStructure.ssd", ssd.into_bytes()),
            ("resources/FesPlant.fmu", plant_bytes()),
        ],
    );
    let out = dir.path().join("out");
    let o = fes_ilc(&[
        "-q",
        "run",
        archive.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = read_csv(&out.join("signals.csv"));
    // every output connector is recorded when the archive names no signals
    assert_eq!(header, ["time", "plant.position", "other.position"]);
    assert_eq!(rows.len(), 21, "1 s at the OSP annotation's step of 0.05 s");
}

#[test]
fn zip_slip_entries_are_refused_and_nothing_is_written_outside() {
    let dir = tempfile::tempdir().unwrap();
    let outside = dir.path().join("outside");
    std::fs::create_dir(&outside).unwrap();
    let archive = ssp(
        dir.path(),
        "slip.ssp",
        &[
            ("SystemStructure.ssd", description(PLANTS, "").into_bytes()),
            ("../outside/evil.txt", b"x".to_vec()),
        ],
    );
    let o = fes_ilc(&[
        "run",
        archive.to_str().unwrap(),
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr
            .contains("has an absolute path or a '..' component"),
        "{}",
        o.stderr
    );
    assert!(o.stderr.contains("slip.ssp"), "{}", o.stderr);
    assert_eq!(std::fs::read_dir(&outside).unwrap().count(), 0);
    assert!(!dir.path().join("out").exists());
}

#[test]
fn a_source_that_is_missing_or_outside_the_archive_is_refused_with_its_line() {
    let missing = description(
        &PLANTS.replacen("resources/FesPlant.fmu", "resources/Missing.fmu", 1),
        "",
    );
    refused(
        &missing,
        "Missing.fmu",
        "<ssd:Component>",
        "has no such file",
    );
    let outside = description(
        &PLANTS.replacen("resources/FesPlant.fmu", "../FesPlant.fmu", 1),
        "",
    );
    refused(
        &outside,
        "../FesPlant.fmu",
        "<ssd:Component>",
        "points outside the archive",
    );
    let absolute = description(
        &PLANTS.replacen("resources/FesPlant.fmu", "/tmp/FesPlant.fmu", 1),
        "",
    );
    refused(
        &absolute,
        "/tmp/FesPlant.fmu",
        "<ssd:Component>",
        "must be a path relative to the SSD",
    );
    let scheme = description(
        &PLANTS.replacen(
            "resources/FesPlant.fmu",
            "http://example.org/FesPlant.fmu",
            1,
        ),
        "",
    );
    refused(&scheme, "example.org", "<ssd:Component>", "no scheme");
}

#[test]
fn connections_to_unknown_connectors_or_of_the_wrong_kind_are_refused() {
    let connection = |a: &str, b: &str, c: &str, d: &str| {
        format!(
            "    <ssd:Connections>\n      <ssd:Connection startElement=\"{a}\" startConnector=\"{b}\" endElement=\"{c}\" endConnector=\"{d}\"/>\n    </ssd:Connections>"
        )
    };
    let unknown = description(
        PLANTS,
        &connection("plant", "angle", "other", "stimulation"),
    );
    refused(
        &unknown,
        "<ssd:Connection ",
        "<ssd:Connection>",
        "plant has no connector angle",
    );
    let element = description(
        PLANTS,
        &connection("nobody", "position", "other", "stimulation"),
    );
    refused(
        &element,
        "<ssd:Connection ",
        "<ssd:Connection>",
        "no element named nobody",
    );
    let outputs = description(
        PLANTS,
        &connection("plant", "position", "other", "position"),
    );
    refused(
        &outputs,
        "<ssd:Connection ",
        "<ssd:Connection>",
        "a connector of the wrong kind",
    );
    // a connector whose kind is not the FMU variable's causality
    let declared = description(
        &PLANTS.replacen(
            "name=\"position\" kind=\"output\"",
            "name=\"position\" kind=\"input\"",
            1,
        ),
        "",
    );
    refused(
        &declared,
        "name=\"position\" kind=\"input\"",
        "connector plant.position",
        "is of kind input but the FMU's variable has causality output",
    );
    let typed = description(
        &PLANTS.replacen(
            "name=\"stimulation\" kind=\"input\"><ssc:Real/>",
            "name=\"stimulation\" kind=\"input\"><ssc:Integer/>",
            1,
        ),
        "",
    );
    refused(
        &typed,
        "<ssc:Integer/>",
        "connector plant.stimulation",
        "is Integer but the FMU's variable is Real",
    );
    let twice = description(
        PLANTS,
        "    <ssd:Connections>\n      <ssd:Connection startElement=\"plant\" startConnector=\"position\" endElement=\"other\" endConnector=\"stimulation\"/>\n      <ssd:Connection startElement=\"other\" startConnector=\"position\" endElement=\"other\" endConnector=\"stimulation\"/>\n    </ssd:Connections>",
    );
    refused(
        &twice,
        "startElement=\"other\"",
        "<ssd:Connection>",
        "is fed twice",
    );
}

#[test]
fn what_cannot_be_run_as_written_is_refused_never_ignored() {
    let with = |body: &str| description(PLANTS, body);
    let cases: Vec<(String, &str, &str, &str)> = vec![
        (
            with("    <ssd:Connections>\n      <ssd:Connection startElement=\"plant\" startConnector=\"position\" endElement=\"other\" endConnector=\"stimulation\">\n        <ssc:IntegerMappingTransformation><ssc:MapEntry source=\"1\" target=\"2\"/></ssc:IntegerMappingTransformation>\n      </ssd:Connection>\n    </ssd:Connections>"),
            "IntegerMapping",
            "<ssc:IntegerMappingTransformation>",
            "is not supported",
        ),
        (
            with("    <ssd:SignalDictionaries>\n      <ssd:SignalDictionary name=\"bus\"/>\n    </ssd:SignalDictionaries>"),
            "<ssd:SignalDictionaries>",
            "<ssd:SignalDictionaries>",
            "signal dictionaries are not supported",
        ),
        (
            description(&format!("{PLANTS}\n      <ssd:Component name=\"nested\" type=\"application/x-ssp-package\" source=\"resources/FesPlant.fmu\"/>"), ""),
            "x-ssp-package",
            "<ssd:Component>",
            "only FMUs",
        ),
        (
            description(&PLANTS.replacen("<ssd:Component name=\"plant\"", "<ssd:Component name=\"plant\" implementation=\"ModelExchange\"", 1), ""),
            "ModelExchange",
            "<ssd:Component>",
            "only CoSimulation FMUs",
        ),
        (
            description(
                &PLANTS
                    .replacen("name=\"position\" kind=\"output\"><ssc:Real/>", "name=\"position\" kind=\"output\"><ssc:Real unit=\"m\"/>", 1)
                    .replacen("name=\"stimulation\" kind=\"input\"><ssc:Real/>", "name=\"stimulation\" kind=\"input\"><ssc:Real unit=\"N.m\"/>", 2),
                "    <ssd:Connections>\n      <ssd:Connection startElement=\"plant\" startConnector=\"position\" endElement=\"other\" endConnector=\"stimulation\"/>\n    </ssd:Connections>",
            ),
            "<ssd:Connection ",
            "<ssd:Connection>",
            "unit conversions are not supported",
        ),
        (
            description(&PLANTS.replacen("</ssd:Connectors>\n      </ssd:Component>", "</ssd:Connectors>\n        <ssd:ParameterBindings><ssd:ParameterBinding source=\"resources/p.ssm\"><ssd:ParameterMapping/></ssd:ParameterBinding></ssd:ParameterBindings>\n      </ssd:Component>", 1), ""),
            "<ssd:ParameterMapping/>",
            "<ssd:ParameterMapping>",
            "parameter mappings are not supported",
        ),
        (
            with("").replace("version=\"1.0\" name=\"test\"", "version=\"2.0\" name=\"test\""),
            "<ssd:SystemStructureDescription",
            "<ssd:SystemStructureDescription>",
            "only SSP 1.0 is supported",
        ),
        (
            with("").replace("<ssd:Elements>", "<ssd:Elements>\n      <ssd:Stranger name=\"x\"/>"),
            "<ssd:Stranger",
            "<ssd:Stranger>",
            "unexpected in ssd:Elements",
        ),
    ];
    for (ssd, needle, element, expected) in cases {
        refused(&ssd, needle, element, expected);
    }
}

#[test]
fn a_malformed_description_is_refused_with_its_line() {
    let broken = description(PLANTS, "").replacen("</ssd:Connectors>", "", 1);
    let dir = tempfile::tempdir().unwrap();
    let archive = ssp(
        dir.path(),
        "broken.ssp",
        &[
            ("SystemStructure.ssd", broken.clone().into_bytes()),
            ("resources/FesPlant.fmu", plant_bytes()),
        ],
    );
    let o = fes_ilc(&[
        "run",
        archive.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("malformed XML"), "{}", o.stderr);
    // the reader stops where the first component's end tag does not match
    let line = line_of(&broken, "</ssd:Component>");
    assert!(
        o.stderr.contains(&format!("line {line}")),
        "line {line}: {}",
        o.stderr
    );
    // no SystemStructure.ssd at all
    let empty = ssp(
        dir.path(),
        "empty.ssp",
        &[("resources/FesPlant.fmu", plant_bytes())],
    );
    let o = fes_ilc(&["run", empty.to_str().unwrap()]);
    assert_eq!(o.code, 2);
    assert!(
        o.stderr
            .contains("no SystemStructure.ssd at the root of the archive"),
        "{}",
        o.stderr
    );
    // a parameter set with a value of the wrong type names the .ssv file and its line
    let ssv = "<?xml version=\"1.0\"?>\n<ssv:ParameterSet xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" version=\"1.0\" name=\"p\">\n  <ssv:Parameters>\n    <ssv:Parameter name=\"K_B2\"><ssv:Real value=\"four\"/></ssv:Parameter>\n  </ssv:Parameters>\n</ssv:ParameterSet>\n";
    let bound = description(
        &PLANTS.replacen("</ssd:Connectors>\n      </ssd:Component>", "</ssd:Connectors>\n        <ssd:ParameterBindings><ssd:ParameterBinding source=\"resources/plant.ssv\"/></ssd:ParameterBindings>\n      </ssd:Component>", 1),
        "",
    );
    let archive = ssp(
        dir.path(),
        "ssv.ssp",
        &[
            ("SystemStructure.ssd", bound.into_bytes()),
            ("resources/FesPlant.fmu", plant_bytes()),
            ("resources/plant.ssv", ssv.as_bytes().to_vec()),
        ],
    );
    let o = fes_ilc(&[
        "run",
        archive.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    for part in [
        "ssv.ssp (resources/plant.ssv), line 4",
        "<ssv:Real>",
        "value=\"four\" is not a number",
    ] {
        assert!(
            o.stderr.contains(part),
            "expected {part:?} in: {}",
            o.stderr
        );
    }
}

#[test]
fn bindings_apply_with_the_standards_precedence_and_inline_values() {
    // K_B2 of the plant: 4.0 in its own (component) ssv, 5.0 inline on the system
    // with a prefix: the system's binding wins (SSP 1.0, ParameterBinding)
    let ssv = "<?xml version=\"1.0\"?>\n<ssv:ParameterSet xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" version=\"1.0\" name=\"p\">\n  <ssv:Parameters>\n    <ssv:Parameter name=\"K_B2\"><ssv:Real value=\"4.0\"/></ssv:Parameter>\n    <ssv:Parameter name=\"stimulation\"><ssv:Real value=\"0.5\"/></ssv:Parameter>\n  </ssv:Parameters>\n</ssv:ParameterSet>\n";
    let bound = |system_level: bool| {
        let component = PLANTS.replacen(
            "</ssd:Connectors>\n      </ssd:Component>",
            "</ssd:Connectors>\n        <ssd:ParameterBindings><ssd:ParameterBinding source=\"resources/plant.ssv\"/></ssd:ParameterBindings>\n      </ssd:Component>",
            1,
        );
        let system = if system_level {
            "    <ssd:ParameterBindings>\n      <ssd:ParameterBinding prefix=\"plant.\">\n        <ssd:ParameterValues>\n          <ssv:ParameterSet version=\"1.0\" name=\"inline\"><ssv:Parameters><ssv:Parameter name=\"K_B2\"><ssv:Real value=\"5.0\"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>\n        </ssd:ParameterValues>\n      </ssd:ParameterBinding>\n    </ssd:ParameterBindings>\n"
        } else {
            ""
        };
        description(&component, "").replacen(
            "    <ssd:Elements>",
            &format!("{system}    <ssd:Elements>"),
            1,
        )
    };
    let dir = tempfile::tempdir().unwrap();
    let mut finals = Vec::new();
    for system_level in [false, true] {
        let name = format!("bound{system_level}.ssp");
        let archive = ssp(
            dir.path(),
            &name,
            &[
                ("SystemStructure.ssd", bound(system_level).into_bytes()),
                ("resources/FesPlant.fmu", plant_bytes()),
                ("resources/plant.ssv", ssv.as_bytes().to_vec()),
            ],
        );
        let out = dir.path().join(format!("o{system_level}"));
        let o = fes_ilc(&[
            "-q",
            "run",
            archive.to_str().unwrap(),
            "--step",
            "0.05",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        finals.push(out);
    }
    // the same run through TOML with K_B2 = 4.0 and 5.0
    let toml = |k: f64| {
        format!(
            "step = 0.05\nstop_time = 1.0\nrecord = [\"plant.position\", \"other.position\"]\n[[fmu]]\nname = \"plant\"\npath = {:?}\nparameters = {{ K_B2 = {k:?}, stimulation = 0.5 }}\n[[fmu]]\nname = \"other\"\npath = {:?}\n",
            fmu("FesPlant"),
            fmu("FesPlant")
        )
    };
    for (k, ssp_out) in [4.0, 5.0].into_iter().zip(&finals) {
        let file = dir.path().join(format!("k{k}.toml"));
        std::fs::write(&file, toml(k)).unwrap();
        let out = dir.path().join(format!("t{k}"));
        let o = fes_ilc(&[
            "-q",
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        let (_, a) = read_csv(&out.join("signals.csv"));
        let (_, b) = read_csv(&ssp_out.join("signals.csv"));
        assert_eq!(max_difference(&a, &b), 0.0, "K_B2 = {k}");
    }
    let (_, a) = read_csv(&finals[0].join("signals.csv"));
    let (_, b) = read_csv(&finals[1].join("signals.csv"));
    assert!(
        max_difference(&a, &b) > 1e-6,
        "K_B2 changes the plant's response"
    );
}

#[test]
fn an_fmi_3_model_exchange_component_is_refused_naming_the_component_and_its_line() {
    // an FMU whose modelDescription says FMI 3.0 and declares no co-simulation
    let dir = tempfile::tempdir().unwrap();
    let fmu3 = {
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        zip.start_file(
            "modelDescription.xml",
            zip::write::SimpleFileOptions::default(),
        )
        .unwrap();
        zip.write_all(b"<?xml version=\"1.0\"?>\n<fmiModelDescription fmiVersion=\"3.0\" modelName=\"x\" instantiationToken=\"t\"/>\n")
            .unwrap();
        zip.finish().unwrap().into_inner()
    };
    let ssd = description(
        &PLANTS.replacen("resources/FesPlant.fmu", "resources/Three.fmu", 1),
        "",
    );
    let archive = ssp(
        dir.path(),
        "three.ssp",
        &[
            ("SystemStructure.ssd", ssd.clone().into_bytes()),
            ("resources/FesPlant.fmu", plant_bytes()),
            ("resources/Three.fmu", fmu3),
        ],
    );
    let o = fes_ilc(&[
        "run",
        archive.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    let line = format!("line {}", line_of(&ssd, "Three.fmu"));
    for part in [
        "three.ssp (SystemStructure.ssd)",
        line.as_str(),
        "component plant",
        "resources/Three.fmu",
        "no <CoSimulation> element",
    ] {
        assert!(
            o.stderr.contains(part),
            "expected {part:?} in: {}",
            o.stderr
        );
    }
    assert!(
        !o.stderr.contains("fes-ilc-fmu-"),
        "no temporary path in the message: {}",
        o.stderr
    );
}
