//! Rules JSON: `{"rules":[{"kind":"velocity_scale","target":"straight","value":1.8}, ...]}`,
//! with a `confidence` per rule in inference output.

use crate::json::read_json;
use crate::FileError;
use knack_core::{Rule, RuleSet};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A rules file's contents (serialise it to embed rules in a larger JSON document).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RulesFile {
    rules: Vec<RuleEntry>,
}

#[derive(Serialize, Deserialize)]
struct RuleEntry {
    #[serde(flatten)]
    rule: Rule,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    confidence: Option<f32>,
}

/// Reads and validates a rules file; an invalid rule is named by its position and kind.
pub fn read_rules_json(file: &Path) -> Result<RuleSet, FileError> {
    let parsed: RulesFile = read_json(file)?;
    let rules: Vec<Rule> = parsed.rules.into_iter().map(|r| r.rule).collect();
    RuleSet::new(&rules).map_err(|e| FileError::unusable(file, e.to_string()))
}

/// The rules file text for `rules`, with a confidence per rule when given.
pub fn rules_to_json(rules: &[Rule], confidence: Option<&[f32]>) -> String {
    serde_json::to_string_pretty(&RulesFile::new(rules, confidence)).unwrap_or_default()
}

impl RulesFile {
    /// `rules`, with a confidence per rule when given.
    pub fn new(rules: &[Rule], confidence: Option<&[f32]>) -> Self {
        let rules = rules
            .iter()
            .enumerate()
            .map(|(i, r)| RuleEntry {
                rule: *r,
                confidence: confidence.and_then(|c| c.get(i).copied()),
            })
            .collect();
        Self { rules }
    }
}
