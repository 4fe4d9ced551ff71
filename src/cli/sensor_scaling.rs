//! `qgail sensor scaling`: the final QFI at time T against the number of qubits n = 1..=N,
//! with GRAPE from the product and the GHZ probe, the uncontrolled QFI, the standard
//! quantum limit `n·F1` and the Heisenberg scaling `n²·F1` of the one-qubit GRAPE optimum
//! `F1` (same T, noise and options). Writes a PNG ([`crate::plot::sensing`]) and its table
//! as CSV beside it.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;

use qgail_core::sensor::grape::grape_with_progress;
use qgail_core::sensor::multi::MAX_QUBITS;
use qgail_core::sensor::{ControlTask as _, MultiQubitConfig, MultiQubitSensor, Probe};

use super::sensor::{max_coupling, OptimiserArgs, QubitArgs, References};
use crate::plot::charts::{Line, PALETTE};

#[derive(Debug, Args)]
pub struct ScalingArgs {
    #[command(flatten)]
    pub qubit: QubitArgs,
    /// Largest number of qubits: the study runs n = 1..=max-qubits (at most 4).
    #[arg(long, default_value_t = 3)]
    pub max_qubits: usize,
    /// Leave out GRAPE from the GHZ probe (it doubles the run time).
    #[arg(long)]
    pub no_ghz: bool,
    #[command(flatten)]
    pub optimiser: OptimiserArgs,
    /// Output PNG; the table goes beside it as CSV (same name, `.csv`).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the table as one JSON array instead of text (the progress bar is hidden).
    #[arg(long)]
    pub json: bool,
}

/// One row of the study: every QFI at time T for n qubits.
#[derive(Clone, Debug, serde::Serialize)]
struct Row {
    n: usize,
    grape_product: f64,
    /// GRAPE from the GHZ probe (None with `--no-ghz`; for n = 1 GHZ is |+⟩).
    grape_ghz: Option<f64>,
    no_control_product: f64,
    no_control_ghz: f64,
    /// `n·F1`, `n²·F1`, `(nT)²`.
    sql: f64,
    heisenberg: f64,
    noiseless: f64,
    max_abs_coupling: f64,
    seconds_product: f64,
    seconds_ghz: Option<f64>,
}

const HEADER: &str = "n,grape_product,grape_ghz,no_control_product,no_control_ghz,sql,heisenberg,noiseless,max_abs_coupling,seconds_product,seconds_ghz";

fn csv_line(r: &Row) -> String {
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    format!(
        "{},{},{},{},{},{},{},{},{},{},{}",
        r.n,
        r.grape_product,
        opt(r.grape_ghz),
        r.no_control_product,
        r.no_control_ghz,
        r.sql,
        r.heisenberg,
        r.noiseless,
        r.max_abs_coupling,
        r.seconds_product,
        opt(r.seconds_ghz)
    )
}

pub fn run(args: ScalingArgs) -> anyhow::Result<()> {
    let max = args.max_qubits;
    if !(1..=MAX_QUBITS).contains(&max) {
        return Err(usage!(
            "--max-qubits: must be between 1 and {MAX_QUBITS}, is {max}"
        ));
    }
    let base = args.qubit.config()?;
    let opts = args.optimiser.options();
    let csv = args.out.with_extension("csv");
    qgail_core::output::check("--out", &args.out, Some("png"))?;
    let sensor = |n: usize, probe: Probe| {
        MultiQubitSensor::new(MultiQubitConfig {
            base: base.clone(),
            qubits: n,
            probe,
            ..MultiQubitConfig::default()
        })
    };
    // Check every task (sizes, memory) before the first run.
    for n in 1..=max {
        sensor(n, Probe::Ghz)?;
    }
    let ghz_runs = if args.no_ghz { 0 } else { max - 1 };
    let bar = indicatif::ProgressBar::new(((max + ghz_runs) * opts.restarts) as u64);
    if args.json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut rows: Vec<Row> = Vec::with_capacity(max);
    let mut f1 = f64::NAN;
    for n in 1..=max {
        let product = sensor(n, Probe::Product)?;
        bar.set_message(format!("GRAPE, {n} qubits, product probe"));
        let start = Instant::now();
        let r = grape_with_progress(&product, &opts, &|_| bar.inc(1))?;
        let seconds_product = start.elapsed().as_secs_f64();
        if n == 1 {
            f1 = r.qfi;
        }
        let refs = References::new(n, f1);
        let ghz = sensor(n, Probe::Ghz)?;
        let no_control_ghz = *qgail_core::sensor::no_control_qfi(&ghz)?
            .last()
            .expect("at least one step");
        let (grape_ghz, seconds_ghz) = match (args.no_ghz, n) {
            (true, _) => (None, None),
            // One qubit: GHZ is |+⟩, the product run.
            (false, 1) => (Some(r.qfi), Some(0.0)),
            (false, _) => {
                bar.set_message(format!("GRAPE, {n} qubits, GHZ probe"));
                let start = Instant::now();
                let g = grape_with_progress(&ghz, &opts, &|_| bar.inc(1))?;
                (Some(g.qfi), Some(start.elapsed().as_secs_f64()))
            }
        };
        rows.push(Row {
            n,
            grape_product: r.qfi,
            grape_ghz,
            no_control_product: r.no_control_qfi,
            no_control_ghz,
            sql: refs.sql,
            heisenberg: refs.heisenberg,
            noiseless: product.noiseless_limit(),
            max_abs_coupling: max_coupling(&r, n),
            seconds_product,
            seconds_ghz,
        });
    }
    bar.finish_and_clear();
    let mut text = format!("{HEADER}\n");
    for r in &rows {
        text.push_str(&csv_line(r));
        text.push('\n');
    }
    qgail_core::output::write(&csv, text.as_bytes())
        .with_context(|| format!("cannot write {}", csv.display()))?;
    let title = format!(
        "QFI at T = {} against the number of qubits ({} noise on every qubit)",
        base.time,
        base.noise.name()
    );
    let mut note = vec![
        "product probe: |+> on every qubit".to_string(),
        "GHZ probe: (|0…0> + |1…1>)/√2".to_string(),
        format!(
            "dt = {}, |amplitudes| ≤ {}",
            base.dt,
            base.bound.map_or("∞".to_string(), |b| b.to_string())
        ),
        format!(
            "GRAPE: {} restarts (seed {}), ≤ {} L-BFGS iterations",
            opts.restarts, opts.seed, opts.lbfgs.max_iter
        ),
    ];
    if let qgail_core::sensor::Noise::Dephasing { eta, theta, .. } = base.noise {
        note.push(format!(
            "dephasing η = {eta} along ϑ = {:.0}° on every qubit",
            theta.to_degrees()
        ));
    }
    let labelled: Vec<usize> = (0..1 + usize::from(!args.no_ghz)).collect();
    crate::plot::sensing::draw_vs_qubits(&args.out, &title, &lines(&rows), &labelled, &note)?;
    if args.json {
        out!("{}", serde_json::to_string(&rows)?)?;
        return Ok(());
    }
    out!(
        "QFI at T = {}, {} noise, dt = {}, bound = {}; GRAPE: {} restarts, seed {}, ≤ {} L-BFGS iterations",
        base.time,
        base.noise.name(),
        base.dt,
        base.bound.map_or("none".to_string(), |b| b.to_string()),
        opts.restarts,
        opts.seed,
        opts.lbfgs.max_iter
    )?;
    out!(
        "{:>2} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>9} {:>8} {:>9}",
        "n",
        "GRAPE |+>",
        "GRAPE GHZ",
        "no ctl |+>",
        "no ctl GHZ",
        "SQL n·F1",
        "n²·F1",
        "(nT)²",
        "max|zz|",
        "seconds"
    )?;
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    for r in &rows {
        out!(
            "{:>2} {:>11.4} {:>11} {:>11.4} {:>11.4} {:>11.4} {:>11.4} {:>9.1} {:>8.3} {:>9.2}",
            r.n,
            r.grape_product,
            opt(r.grape_ghz),
            r.no_control_product,
            r.no_control_ghz,
            r.sql,
            r.heisenberg,
            r.noiseless,
            r.max_abs_coupling,
            r.seconds_product + r.seconds_ghz.unwrap_or(0.0)
        )?;
    }
    out!(
        "figure written to {}, table to {}",
        args.out.display(),
        csv.display()
    )?;
    Ok(())
}

/// The figure's series: GRAPE (solid, markers), no control (thin, markers), the two
/// reference scalings (dashed).
fn lines(rows: &[Row]) -> Vec<Line> {
    let pts = |f: &dyn Fn(&Row) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| f(r).map(|y| (r.n as f64, y)))
            .collect()
    };
    let solid = |name: &str, color, points| {
        let mut l = Line::new(name, color, points);
        l.markers = true;
        l
    };
    let dashed = |name: &str, color, points| {
        let mut l = Line::new(name, color, points);
        l.dashed = true;
        l
    };
    let mut out = vec![solid(
        "GRAPE, product probe",
        PALETTE[0],
        pts(&|r| Some(r.grape_product)),
    )];
    if rows.iter().any(|r| r.grape_ghz.is_some()) {
        out.push(solid("GRAPE, GHZ probe", PALETTE[1], pts(&|r| r.grape_ghz)));
    }
    out.push(solid(
        "no control, product probe",
        PALETTE[7],
        pts(&|r| Some(r.no_control_product)),
    ));
    out.push(solid(
        "no control, GHZ probe",
        PALETTE[5],
        pts(&|r| Some(r.no_control_ghz)),
    ));
    out.push(dashed(
        "SQL n·F1 (F1: one-qubit GRAPE)",
        PALETTE[2],
        pts(&|r| Some(r.sql)),
    ));
    out.push(dashed(
        "Heisenberg scaling n²·F1",
        PALETTE[3],
        pts(&|r| Some(r.heisenberg)),
    ));
    out
}
