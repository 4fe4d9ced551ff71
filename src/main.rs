use clap::Parser;

fn main() {
    let cli = qgail::cli::Cli::parse();
    if let Err(err) = qgail::cli::run(cli) {
        // One clear line (with its causes) instead of a panic or a backtrace.
        let mut msg = format!("error: {err}");
        for cause in err.chain().skip(1) {
            msg.push_str(&format!(": {cause}"));
        }
        eprintln!("{msg}");
        std::process::exit(2);
    }
}
