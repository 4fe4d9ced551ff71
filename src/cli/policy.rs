//! `qgail policy qasm`: a trained QC/CQC policy bound to observations as OpenQASM 2.0;
//! `qgail noise-study`: its robustness against noise strength and shots, as a PNG and a CSV
//! (temporary home of the study until `qgail reproduce noise`). The work is in
//! `policy::export` and `device`; this file parses and prints.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, Subcommand};

use crate::device::{plot_robustness, robustness, NoiseFamily, QuantumRun, StudyOptions};
use qgail_core::noise::Method;

#[derive(Debug, Subcommand)]
pub enum PolicyCmd {
    /// The policy circuit bound to one observation (or one per CSV row) as OpenQASM 2.0,
    /// with the observables, read-out, head and action rule in the comment header.
    Qasm(QasmArgs),
}

#[derive(Debug, Args)]
pub struct QasmArgs {
    /// Run directory of a QC or CQC run.
    #[arg(long = "run", value_name = "DIR")]
    pub run: PathBuf,
    /// One observation, comma-separated, e.g. `0.01,-0.02,0.03,0.0`.
    #[arg(
        long,
        value_name = "X1,X2,…",
        allow_hyphen_values = true,
        conflicts_with = "batch",
        required_unless_present = "batch"
    )]
    pub obs: Option<String>,
    /// A CSV of observations, one per row (an optional header row is skipped); writes one
    /// file per row, `row_0000.qasm`, … into the directory `--out`.
    #[arg(long, value_name = "OBS.csv")]
    pub batch: Option<PathBuf>,
    /// Output file (`--obs`; default: standard output) or directory (`--batch`, required).
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
}

pub fn run(cmd: PolicyCmd) -> Result<()> {
    match cmd {
        PolicyCmd::Qasm(args) => qasm(args),
    }
}

/// Comma-separated finite numbers; `what` names the source in an error.
fn parse_row(text: &str, what: &str) -> Result<Vec<f64>> {
    text.split(',')
        .enumerate()
        .map(|(i, s)| {
            let s = s.trim();
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| usage!("{what}: entry {} `{s}` is not a finite number", i + 1))
        })
        .collect()
}

/// The observation rows of a CSV: blank lines are skipped, a first row that is not all
/// numbers is a header.
fn read_rows(path: &Path) -> Result<Vec<Vec<f64>>> {
    let text = qgail_core::limits::read_text(path)
        .with_context(|| format!("--batch {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let what = format!("{} line {}", path.display(), i + 1);
        match parse_row(line, &what) {
            Ok(r) => rows.push(r),
            Err(_) if rows.is_empty() && i == 0 => {}
            Err(e) => return Err(e),
        }
    }
    if rows.is_empty() {
        return Err(usage!("--batch {}: no observation rows", path.display()));
    }
    Ok(rows)
}

fn qasm(args: QasmArgs) -> Result<()> {
    // The output is checked before the run is opened.
    match (&args.batch, &args.out) {
        (Some(_), None) => {
            return Err(usage!(
                "--out: --batch writes one file per row into a directory; name it"
            ))
        }
        (Some(_), Some(dir)) => check_out_dir(dir)?,
        (None, Some(file)) => qgail_core::output::check("--out", file, None)?,
        (None, None) => {}
    }
    let qr = QuantumRun::open(&args.run)?;
    // The header names the policy exported: the selected one and its iteration, or the
    // last one.
    let export = |obs: &[f64], what: &str| qr.qasm(obs, what);
    match (&args.obs, &args.batch) {
        (Some(text), _) => {
            let q = export(&parse_row(text, "--obs")?, "--obs")?;
            match &args.out {
                Some(p) => write(p, &q)?,
                None => {
                    use std::io::Write as _;
                    let mut stdout = std::io::stdout().lock();
                    stdout
                        .write_all(q.as_bytes())
                        .and_then(|_| stdout.flush())
                        .map_err(|e| anyhow::anyhow!("cannot write to stdout: {e}"))?;
                }
            }
        }
        (None, Some(csv)) => {
            let dir = args.out.as_ref().expect("checked above");
            let rows = read_rows(csv)?;
            std::fs::create_dir_all(dir).with_context(|| format!("--out {}", dir.display()))?;
            for (i, r) in rows.iter().enumerate() {
                let q = export(r, &format!("{} row {}", csv.display(), i + 1))?;
                write(&dir.join(format!("row_{i:04}.qasm")), &q)?;
            }
            out!("wrote {} files to {}", rows.len(), dir.display())?;
        }
        (None, None) => unreachable!("clap requires --obs or --batch"),
    }
    Ok(())
}

fn write(path: &Path, text: &str) -> Result<()> {
    qgail_core::output::write_file(path, text.as_bytes())
}

/// `--out` of `--batch`: a directory, or a path where one can be made (its parent exists).
fn check_out_dir(dir: &Path) -> Result<()> {
    let shown = dir.display();
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {
            qgail_core::output::check_writable_dir(dir).with_context(|| format!("--out {shown}"))
        }
        Ok(_) => Err(usage!(
            "--out {shown}: --batch writes one file per row into a directory, and this is a file"
        )),
        Err(_) => {
            let parent = dir
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            if parent.is_dir() {
                Ok(())
            } else {
                Err(usage!(
                    "--out {shown}: the directory {} does not exist",
                    parent.display()
                ))
            }
        }
    }
}

/// Robustness of a trained QC/CQC run's policy against noise strength and shots.
#[derive(Debug, Args)]
pub struct NoiseStudyArgs {
    /// Run directory of a QC or CQC run.
    #[arg(long = "run", value_name = "DIR")]
    pub run: PathBuf,
    /// The plot (PNG); the table is written beside it as `.csv`.
    #[arg(long, value_name = "PNG")]
    pub out: PathBuf,
    /// Noise strengths p, comma-separated (exact expectations).
    #[arg(long, value_delimiter = ',', default_values_t = StudyOptions::default().strengths)]
    pub strengths: Vec<f64>,
    /// Shot counts, comma-separated (noiseless gates).
    #[arg(long, value_delimiter = ',', default_values_t = StudyOptions::default().shots)]
    pub shots: Vec<u64>,
    /// Channel the strength sets: depolarizing, amplitude-damping or readout.
    #[arg(long, default_value = "depolarizing", value_parser = NoiseFamily::parse)]
    pub family: NoiseFamily,
    /// Episodes per point (default: the run's `final_eval_episodes`).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Seed of the episodes (default: the run's final-evaluation seed).
    #[arg(long, value_parser = super::parse_seed)]
    pub seed: Option<u64>,
    /// `density-matrix` (exact) or `trajectories:T` for the strength sweep.
    #[arg(long, default_value = "density-matrix", value_parser = Method::parse)]
    pub noise_method: Method,
    /// Seed of trajectories and shots.
    #[arg(long, default_value_t = 0)]
    pub noise_seed: u64,
}

pub fn noise_study(args: NoiseStudyArgs) -> Result<()> {
    // The outputs are checked before the study runs, so a bad path loses no work.
    qgail_core::output::check("--out", &args.out, Some("png"))?;
    let csv = args.out.with_extension("csv");
    qgail_core::output::check("--out (its table)", &csv, None)?;
    let opts = StudyOptions {
        strengths: args.strengths,
        shots: args.shots,
        episodes: args.episodes,
        seed: args.seed,
        family: args.family,
        method: args.noise_method,
        noise_seed: args.noise_seed,
    };
    let mut show = |name: &str, l: &crate::device::Level| {
        eprintln!("{name}: {:.4} ± {:.4}", l.mean, l.std_err);
    };
    let table = robustness(&args.run, &opts, &mut show)?;
    plot_robustness(&table, &args.out)?;
    write(&csv, &table.to_csv())?;
    out!("wrote {} and {}", args.out.display(), csv.display())?;
    Ok(())
}
