//! The one progress bar of the command line: on stderr when it is a
//! terminal, hidden otherwise (or with `--quiet`).

use std::io::IsTerminal;

/// A bar of `len` units named `unit` (e.g. "sweeps").
pub fn bar(len: u64, unit: &str, quiet: bool) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{eta}} left) {{msg}}"
        ))
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar
}
