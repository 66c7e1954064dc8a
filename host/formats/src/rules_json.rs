//! Rules JSON: `{"rules":[{"kind":"velocity_scale","target":"straight","value":1.8}, ...]}`,
//! with a `confidence` per rule in inference output.

use crate::json::read_json;
use crate::FileError;
use knack_core::{Rule, RuleKind, RuleSet, Target};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A rules file's contents (serialise it to embed rules in a larger JSON document).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RulesFile {
    rules: Vec<RuleEntry>,
}

/// One rule as written: its three fields and, from inference, a confidence; nothing else (a
/// misspelt key is refused rather than ignored).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleEntry {
    kind: RuleKind,
    target: Target,
    value: f32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    confidence: Option<f32>,
}

impl RuleEntry {
    fn rule(&self) -> Rule {
        Rule {
            kind: self.kind,
            target: self.target,
            value: self.value,
        }
    }
}

/// Reads and validates a rules file; an invalid rule is named by its position and kind.
pub fn read_rules_json(file: &Path) -> Result<RuleSet, FileError> {
    let parsed: RulesFile = read_json(file)?;
    let rules: Vec<Rule> = parsed.rules.iter().map(RuleEntry::rule).collect();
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
                kind: r.kind,
                target: r.target,
                value: r.value,
                confidence: confidence.and_then(|c| c.get(i).copied()),
            })
            .collect();
        Self { rules }
    }
}
