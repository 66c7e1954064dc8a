//! Rules JSON: `{"rules":[{"kind":"velocity_scale","target":"straight","value":1.8}, ...]}`,
//! a `threshold` (metres) on each `proximity_scale` rule, and a `confidence` per rule in
//! inference output.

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

/// One rule as written: its three fields, a proximity rule's threshold and, from inference, a
/// confidence; nothing else (a misspelt key is refused rather than ignored).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleEntry {
    kind: RuleKind,
    target: Target,
    value: f32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    threshold: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    confidence: Option<f32>,
}

impl RuleEntry {
    /// The rule; an active proximity rule must say how near it acts.
    fn rule(&self, index: usize) -> Result<Rule, String> {
        if self.kind == RuleKind::ProximityScale
            && self.target != Target::None
            && self.threshold.is_none()
        {
            return Err(format!(
                "rule {index} (proximity_scale): no threshold (the distance in metres within which it acts)"
            ));
        }
        Ok(Rule {
            kind: self.kind,
            target: self.target,
            value: self.value,
            threshold: self.threshold.unwrap_or(0.0),
        })
    }
}

/// Reads and validates a rules file; an invalid rule is named by its position and kind.
pub fn read_rules_json(file: &Path) -> Result<RuleSet, FileError> {
    let parsed: RulesFile = read_json(file)?;
    let rules = parsed
        .rules
        .iter()
        .enumerate()
        .map(|(i, r)| r.rule(i))
        .collect::<Result<Vec<Rule>, String>>()
        .map_err(|e| FileError::unusable(file, e))?;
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
                threshold: (r.kind == RuleKind::ProximityScale).then_some(r.threshold),
                confidence: confidence.and_then(|c| c.get(i).copied()),
            })
            .collect();
        Self { rules }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<RuleSet, String> {
        let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
        let file = dir.path().join("rules.json");
        std::fs::write(&file, text).map_err(|e| e.to_string())?;
        read_rules_json(&file).map_err(|e| e.to_string())
    }

    #[test]
    fn proximity_rules_round_trip_with_their_threshold() {
        let rules = [
            Rule::new(RuleKind::VelocityScale, Target::Straight, 1.8),
            Rule::proximity(Target::Edge, 0.7, 0.05),
            Rule::proximity(Target::None, 1.0, 0.0),
        ];
        let text = rules_to_json(&rules, None);
        assert!(text.contains("\"threshold\": 0.05"), "{text}");
        assert_eq!(
            text.matches("threshold").count(),
            2,
            "only on proximity rules"
        );
        assert_eq!(read(&text).unwrap().rules(), rules);
    }

    #[test]
    fn bad_proximity_rules_are_named() {
        let one = |rule: &str| read(&format!("{{\"rules\":[{rule}]}}")).unwrap_err();
        let e = one(r#"{"kind":"proximity_scale","target":"edge","value":0.7}"#);
        assert!(e.ends_with("rule 0 (proximity_scale): no threshold (the distance in metres within which it acts)"), "{e}");
        let e =
            one(r#"{"kind":"proximity_scale","target":"crossing","value":0.7,"threshold":-0.1}"#);
        assert!(
            e.ends_with("rule 0 (proximity_scale): threshold -0.1 m is outside 0..=1 m"),
            "{e}"
        );
        let e =
            one(r#"{"kind":"proximity_scale","target":"straight","value":0.7,"threshold":0.1}"#);
        assert!(
            e.ends_with("target straight is not one of edge, crossing, none"),
            "{e}"
        );
        let e = one(r#"{"kind":"proximity_scale","target":"edge","value":4,"threshold":0.1}"#);
        assert!(
            e.ends_with("rule 0 (proximity_scale): value 4 is outside 0.1..=3"),
            "{e}"
        );
        let e = one(r#"{"kind":"velocity_scale","target":"corner","value":0.5,"threshold":0.1}"#);
        assert!(e.ends_with("only proximity_scale rules take one"), "{e}");
        let e = one(r#"{"kind":"proximity_scale","target":"crossing","value":0.7,"reach":0.1}"#);
        assert!(e.contains("unknown field `reach`"), "{e}");
    }
}
