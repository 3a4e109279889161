//! Progress bars of the batch commands (`simulate`, `frames`, `replay`): on a terminal only,
//! so pipes and logs stay clean.

use std::io::IsTerminal;

/// A bar of `len` units (`unit` follows the count, e.g. "s simulated"), or `None` when stderr
/// is not a terminal.
pub fn bar(len: u64, unit: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{spinner}} {{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{msg}}"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    Some(bar)
}
