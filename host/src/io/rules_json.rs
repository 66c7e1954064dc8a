//! Rules JSON: `{"rules":[{"kind":"velocity_scale","target":"straight","value":1.8}, ...]}`.

use super::IoError;
use knack_core::{Rule, RuleSet};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RulesFile {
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
pub fn read_rules_json(file: &Path) -> Result<RuleSet, IoError> {
    let parsed: RulesFile = read_json(file)?;
    let rules: Vec<Rule> = parsed.rules.into_iter().map(|r| r.rule).collect();
    RuleSet::new(&rules).map_err(|e| IoError::Unusable {
        file: file.to_path_buf(),
        what: e.to_string(),
    })
}

/// The rules file text for `rules`, with a confidence per rule when given.
pub fn rules_to_json(rules: &[Rule], confidence: Option<&[f32]>) -> String {
    let rules = rules
        .iter()
        .enumerate()
        .map(|(i, r)| RuleEntry {
            rule: *r,
            confidence: confidence.and_then(|c| c.get(i).copied()),
        })
        .collect();
    serde_json::to_string_pretty(&RulesFile { rules }).unwrap_or_default()
}

/// Reads a JSON file into `T`; a parse error names the file, line and column.
pub fn read_json<T: serde::de::DeserializeOwned>(file: &Path) -> Result<T, IoError> {
    let text = std::fs::read_to_string(file).map_err(|source| IoError::Io {
        file: file.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| IoError::Invalid {
        file: file.to_path_buf(),
        line: e.line() as u64,
        what: format!("column {}: {e}", e.column()),
    })
}
