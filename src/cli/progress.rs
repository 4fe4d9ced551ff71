//! Progress of the long commands on stderr: an indicatif bar on a terminal, one line per
//! step where stderr is not a terminal (Slurm, nohup, CI logs: a bar would print nothing
//! until the end), nothing with `--quiet`.

use std::io::IsTerminal as _;

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps counted in `unit` (see the module docs).
pub struct Progress {
    bar: ProgressBar,
    /// Print a line per message instead of drawing (stderr is not a terminal).
    lines: bool,
    /// The last line printed (a poll that changes nothing prints nothing).
    last: std::sync::Mutex<String>,
}

/// A bar of `len` steps counted in `unit`, hidden when `quiet`.
pub fn bar(quiet: bool, len: u64, unit: &str, prefix: &str) -> Progress {
    let tty = std::io::stderr().is_terminal();
    let bar = if quiet || !tty {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    bar.set_length(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit}  {{msg}}  [{{elapsed_precise}} < {{eta}}]"
        ))
        .expect("static template")
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_string());
    Progress {
        bar,
        lines: !quiet && !tty,
        last: Default::default(),
    }
}

impl Progress {
    pub fn set_prefix(&self, prefix: String) {
        self.bar.set_prefix(prefix);
    }
    pub fn set_length(&self, len: u64) {
        self.bar.set_length(len);
    }
    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
    }
    /// The step's message; without a terminal, also one line `prefix pos/len message`
    /// (unless it repeats the last one).
    pub fn set_message(&self, msg: String) {
        if self.lines {
            let len = self.bar.length().map_or("?".into(), |l| l.to_string());
            let line = format!("{} {}/{len} {msg}", self.bar.prefix(), self.bar.position());
            let mut last = self.last.lock().unwrap_or_else(|p| p.into_inner());
            if *last != line {
                eprintln!("{line}");
                *last = line;
            }
        }
        self.bar.set_message(msg);
    }
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
    }
}

/// A callback for library code that reports `(position, length, message)`.
pub fn reporter(bar: &Progress) -> impl FnMut(u64, u64, &str) + '_ {
    move |pos, len, msg| {
        bar.set_length(len);
        bar.set_position(pos);
        bar.set_message(msg.to_string());
    }
}
