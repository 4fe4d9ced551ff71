//! Progress bars (indicatif) for the long commands; hidden with `--quiet`.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps counted in `unit`, hidden when `quiet`.
pub fn bar(quiet: bool, len: u64, unit: &str, prefix: &str) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit}  {{msg}}  [{{elapsed_precise}} < {{eta}}]"
        ))
        .expect("static template")
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_string());
    bar
}

/// A callback for library code that reports `(position, length, message)`.
pub fn reporter(bar: &ProgressBar) -> impl FnMut(u64, u64, &str) + '_ {
    move |pos, len, msg| {
        bar.set_length(len);
        bar.set_position(pos);
        bar.set_message(msg.to_string());
    }
}
