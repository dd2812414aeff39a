//! The paper's published numbers (Tables 2, 3 and 4), kept in the project
//! (`orchestrator/data/paper-tables.json`) and compiled into the binary, so that
//! `fes-ilc paper` compares against them from any directory.

use crate::Error;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The transcription shipped with the project.
pub const EMBEDDED: &str = include_str!("../data/paper-tables.json");

#[derive(Debug, Clone, Deserialize)]
pub struct PaperTables {
    /// the paper, for the report
    pub reference: String,
    pub table2_pd_only: PerTrial,
    pub table3_p_ilc: PerGain,
    pub table4_d_ilc_bea: Table4,
}

/// RMSE and NRMSE per trial, trial 1 first.
#[derive(Debug, Clone, Deserialize)]
pub struct PerTrial {
    pub rmse: Vec<f64>,
    pub nrmse: Vec<f64>,
}

/// RMSE and NRMSE per trial for each learning gain L (keys as printed: "0.1", ...).
#[derive(Debug, Clone, Deserialize)]
pub struct PerGain {
    pub rmse: BTreeMap<String, Vec<f64>>,
    pub nrmse: BTreeMap<String, Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Table4 {
    pub identification: Identification,
    pub trials: Vec<Table4Row>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Identification {
    pub pd_energy: f64,
    pub plant_specific_velocity: f64,
    pub next_constraint: f64,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Table4Row {
    pub trial: usize,
    pub pd_energy_with_pilc: f64,
    pub applied_constraint: f64,
    pub resulting_velocity: f64,
    pub next_constraint: f64,
}

impl PaperTables {
    /// The embedded tables, or those of `explicit`; a file that cannot be read or
    /// parsed is an error naming it, never a silent fallback.
    pub fn load(explicit: Option<&Path>) -> Result<PaperTables, Error> {
        match explicit {
            None => Self::parse(EMBEDDED, "the embedded orchestrator/data/paper-tables.json"),
            Some(path) => {
                let text = cosim::read_input_text(path)
                    .map_err(|e| Error::Input(format!("--tables {e}")))?;
                Self::parse(&text, &format!("--tables {}", path.display()))
            }
        }
    }

    fn parse(text: &str, origin: &str) -> Result<PaperTables, Error> {
        serde_json::from_str(text).map_err(|e| {
            Error::Input(format!(
                "{origin}: not the paper's tables: {e} (expected the layout of orchestrator/data/paper-tables.json)"
            ))
        })
    }

    /// Table 3's RMSE column for the gain L as printed ("0.1"), empty if absent.
    pub fn table3_rmse(&self, gain: &str) -> &[f64] {
        self.table3_p_ilc.rmse.get(gain).map_or(&[], Vec::as_slice)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_tables_parse_and_hold_the_printed_values() {
        let t = PaperTables::load(None).unwrap();
        assert_eq!(t.table2_pd_only.rmse.len(), 10);
        assert_eq!(t.table3_rmse("0.1").len(), 16);
        assert_eq!(t.table3_rmse("0.1")[15], 0.0066);
        assert_eq!(t.table3_rmse("0.9"), &[0.0168, 0.0060]);
        assert_eq!(t.table4_d_ilc_bea.trials.len(), 12);
        assert!(t.reference.contains("Faremi"));
    }

    #[test]
    fn unreadable_or_malformed_tables_are_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("missing.json");
        let e = PaperTables::load(Some(&missing)).unwrap_err();
        assert!(e.to_string().contains("missing.json"), "{e}");
        assert_eq!(e.exit_code(), 2);
        let bad = dir.path().join("bad.json");
        std::fs::write(&bad, "{\"table2_pd_only\": 3}").unwrap();
        let e = PaperTables::load(Some(&bad)).unwrap_err();
        assert!(
            e.to_string().contains("bad.json") && e.to_string().contains("not the paper's tables"),
            "{e}"
        );
    }
}
