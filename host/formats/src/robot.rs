//! Robot files: the controller's parameters (`knack_core::ControlParams`) as TOML, the fields
//! named as in the core, every one optional (a missing field keeps the default robot's
//! value), an unknown one refused. Read into `ControlParams` and checked by the core's own
//! `validate`, including the RK4 stiffness check. The shipped presets are in `robots/`.
//!
//! ```toml
//! rate_hz = 1000          # ticks per second
//! lookahead = 0.05        # m
//! kp_linear = 200.0       # N/m
//! [body]
//! mass = 5.0              # kg
//! linear_damping = 20.0   # N·s/m
//! ```

use crate::FileError;
use knack_core::ControlParams;
use std::path::Path;

/// Reads and validates a robot file.
pub fn read_robot(file: &Path) -> Result<ControlParams, FileError> {
    let bytes = crate::text::read_regular(file)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|_| FileError::unusable(file, "not UTF-8 text (a robot file is TOML)"))?;
    let params: ControlParams = toml::from_str(text).map_err(|e| {
        let what = crate::json::cut(e.message().trim_end());
        match e.span() {
            Some(span) => FileError::invalid(file, line_at(text, span.start), what),
            None => FileError::unusable(file, what),
        }
    })?;
    params
        .validate()
        .map_err(|e| FileError::unusable(file, format!("{e}")))?;
    Ok(params)
}

/// The robot's parameters as a robot file's text (every field).
pub fn robot_to_toml(params: &ControlParams) -> String {
    toml::to_string(params).unwrap_or_default()
}

/// One line for the user: the rate and the nominal speed that follow from the parameters.
pub fn describe_robot(params: &ControlParams) -> String {
    format!(
        "{} Hz, nominal speed {:.3} m/s (kp_linear {} N/m × lookahead {} m / damping {} N·s/m), mass {} kg",
        params.rate_hz,
        params.nominal_speed(),
        params.kp_linear,
        params.lookahead,
        params.body.linear_damping + params.kd_linear,
        params.body.mass
    )
}

/// The 1-based line of byte `at` of `text`.
fn line_at(text: &str, at: usize) -> u64 {
    let before = text.get(..at.min(text.len())).unwrap_or(text);
    before.bytes().filter(|&b| b == b'\n').count() as u64 + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<ControlParams, FileError> {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("robot.toml");
        std::fs::write(&file, text).unwrap();
        read_robot(&file)
    }

    #[test]
    fn an_empty_file_is_the_default_robot_and_fields_override_it() {
        assert_eq!(read("").unwrap(), ControlParams::default());
        let p = read("lookahead = 0.05\n[body]\nmass = 8.0\n").unwrap();
        assert_eq!(p.lookahead, 0.05);
        assert_eq!(p.body.mass, 8.0);
        assert_eq!(p.kp_linear, ControlParams::default().kp_linear);
    }

    #[test]
    fn errors_name_the_field_and_the_line() {
        // Invariant: a typo, a wrong type and an invalid value are each refused by name.
        let typo = read("rate_hz = 1000\nkp_lineer = 3.0\n")
            .unwrap_err()
            .to_string();
        assert!(typo.contains(":2:") && typo.contains("kp_lineer"), "{typo}");
        let wrong = read("[body]\nmass = \"heavy\"\n").unwrap_err().to_string();
        assert!(wrong.contains(":2:"), "{wrong}");
        let negative = read("[body]\nmass = -1.0\n").unwrap_err().to_string();
        assert!(negative.contains("body.mass"), "{negative}");
        let stiff = read("rate_hz = 10\nkp_linear = 4000.0\n")
            .unwrap_err()
            .to_string();
        assert!(stiff.contains("too stiff"), "{stiff}");
    }

    #[test]
    fn a_huge_offending_key_is_not_echoed_whole() {
        // Invariant: whatever the file holds, the error message stays short (the toml
        // crate quotes an unknown key whole).
        let key = "k".repeat(1_000_000);
        let e = read(&format!("{key} = 1.0\n")).unwrap_err().to_string();
        assert!(e.len() < 400, "{} characters", e.len());
    }

    #[test]
    fn a_robot_written_out_reads_back_the_same() {
        let p = ControlParams {
            lookahead: 0.037,
            ..ControlParams::default()
        };
        assert_eq!(read(&robot_to_toml(&p)).unwrap(), p);
    }

    #[test]
    fn the_shipped_presets_are_valid_and_the_paint_line_robot_paints_at_paint_speed() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
        let default = read_robot(&dir.join("default.toml")).unwrap();
        assert_eq!(default, ControlParams::default());
        let paint = read_robot(&dir.join("paint-line.toml")).unwrap();
        assert_eq!(paint.rate_hz, 1000);
        let v = paint.nominal_speed();
        assert!((0.3..=0.6).contains(&v), "paint-line nominal speed {v}");
    }
}
