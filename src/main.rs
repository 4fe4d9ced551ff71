use clap::Parser;

// mimalloc instead of glibc's malloc: candle allocates every op's output tensor, and on
// these small networks the allocator took about 17 % of a QGAIL run (1.07–1.20× faster per
// preset, the same results bit for bit; docs/results/speed.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    restore_sigpipe();
    // Usage errors of the command line itself exit 2 here (clap's own code).
    let cli = qgail::cli::Cli::parse();
    if let Err(err) = qgail::cli::run(cli) {
        // One clear line (with its causes) instead of a panic or a backtrace.
        let mut msg = format!("error: {err}");
        for cause in err.chain().skip(1) {
            msg.push_str(&format!(": {cause}"));
        }
        eprintln!("{msg}");
        std::process::exit(qgail::cli::exit_code(&err));
    }
}

/// Rust ignores SIGPIPE, so a write to a closed pipe is an error; restore the default action
/// so that `qgail … | head -1` ends quietly when `head` has read enough, as `cat` does.
fn restore_sigpipe() {
    #[cfg(target_os = "linux")]
    // SAFETY: setting a signal's disposition to its default before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
