//! Progress bars on standard error for the commands that take more than a few seconds; they
//! draw only on a terminal, so a piped or logged run stays quiet.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar counting to `len` `unit`s.
pub fn bar(len: u64, unit: &str) -> ProgressBar {
    let template =
        format!("{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{eta}} left)");
    let style =
        ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::new(len).with_style(style)
}
