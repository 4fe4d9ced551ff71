//! `qgail sensor`: the GRAPE benchmark and the QFI of a control sequence (eq 25–37), on
//! the paper's qubit or on n = 2..4 qubits (`--qubits`, [`qgail_core::sensor::multi`]).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, Subcommand};

use qgail_core::sensor::controls::{read_controls, write_controls};
use qgail_core::sensor::grape::grape_with_progress;
use qgail_core::sensor::mp::{MpSensor, Params};
use qgail_core::sensor::qfi::qcrb;
use qgail_core::sensor::{
    final_qfi, no_control_qfi, ControlTask as _, GrapeOptions, GrapeResult, MultiQubitConfig,
    MultiQubitSensor, Noise, Probe, SensorConfig,
};

#[derive(Debug, Subcommand)]
pub enum SensorCmd {
    /// GRAPE: maximise the final QFI over piecewise-constant controls (exact adjoint
    /// gradient, L-BFGS, seeded restarts in parallel) and write the optimal controls.
    /// With `--qubits n` > 1 it also runs the one-qubit GRAPE (same task and options) for
    /// the reference lines: the standard quantum limit n·F1 and the Heisenberg scaling n²·F1
    /// of that one-qubit optimum F1.
    Grape(GrapeArgs),
    /// QFI reached by a control sequence read from a CSV file.
    Qfi(QfiArgs),
    /// QFI against the number of qubits n = 1..=max (GRAPE from the product and the GHZ
    /// probe, no control, the standard quantum limit n·F1 and the Heisenberg scaling n²·F1):
    /// a PNG figure with its CSV beside it.
    Scaling(super::sensor_scaling::ScalingArgs),
}

/// The one-qubit task (every qubit's, for n qubits).
#[derive(Debug, Args)]
pub struct QubitArgs {
    /// Noise channel: dephasing (eq 34, controls σ1 σ2 σ3) or emission (eq 37, controls σ1 σ2).
    #[arg(long, value_parser = ["dephasing", "emission"])]
    pub noise: String,
    /// Total evolution time T (a whole number of steps).
    #[arg(long, default_value_t = 5.0)]
    pub time: f64,
    /// Control step Δt.
    #[arg(long, default_value_t = 0.1)]
    pub dt: f64,
    /// Amplitude bound |μ| ≤ bound, or `none`.
    #[arg(long, default_value = "4")]
    pub bound: String,
}

impl QubitArgs {
    pub(super) fn config(&self) -> anyhow::Result<SensorConfig> {
        let bound = match self.bound.as_str() {
            "none" => None,
            s => Some(
                s.parse::<f64>()
                    .ok()
                    .filter(|b| b.is_finite() && *b > 0.0)
                    .ok_or_else(|| {
                        usage!("--bound: `{s}` is neither a positive number nor `none`")
                    })?,
            ),
        };
        let cfg = SensorConfig {
            noise: Noise::from_name(&self.noise)?,
            time: self.time,
            dt: self.dt,
            bound,
            ..SensorConfig::default()
        };
        cfg.validate()?;
        Ok(cfg)
    }
}

/// The sensor task shared by `grape` and `qfi`.
#[derive(Debug, Args)]
pub struct TaskArgs {
    #[command(flatten)]
    pub qubit: QubitArgs,
    /// Number of qubits (1 to 4): the one-qubit sensor (its controls and noise) on every
    /// qubit, plus one σz⊗σz coupling amplitude per neighbour pair. 1 is the paper's sensor.
    #[arg(long, default_value_t = 1)]
    pub qubits: usize,
    /// Probe state of n qubits: `product` (|+⟩ on every qubit) or `ghz`
    /// ((|0…0⟩ + |1…1⟩)/√2).
    #[arg(long, default_value = "product", value_parser = super::named(&Probe::ALL, Probe::name))]
    pub probe: Probe,
    /// Estimated parameters: `omega` (the paper's QFI) or `omega,eta` (ω and the noise rate
    /// η — eq 34's η, eq 37's γ+ — jointly: GRAPE minimises Tr(W F⁻¹), `qfi` reports the QFI
    /// matrix, the bound and the classical Fisher information of fixed measurements).
    #[arg(long, default_value = "omega")]
    pub params: String,
    /// Diagonal of W in Tr(W F⁻¹), one positive weight per parameter (with `--params
    /// omega,eta`; default 1,1).
    #[arg(long, value_delimiter = ',')]
    pub weights: Option<Vec<f64>>,
}

impl TaskArgs {
    /// The n-qubit sensor of `--qubits` and `--probe` on the one-qubit task.
    fn sensor(&self) -> anyhow::Result<MultiQubitSensor> {
        Ok(MultiQubitSensor::new(MultiQubitConfig {
            base: self.qubit.config()?,
            qubits: self.qubits,
            probe: self.probe,
            params: Params::parse(&self.params)?,
        })?)
    }

    /// The multi-parameter task of `--params` and `--weights` (None for `--params omega`).
    fn mp(&self, sensor: &MultiQubitSensor) -> anyhow::Result<Option<MpSensor>> {
        let params = sensor.config().params;
        match (params, &self.weights) {
            (Params::Omega, None) => Ok(None),
            (Params::Omega, Some(_)) => Err(usage!(
                "--weights: weights apply to several parameters; add `--params omega,eta`"
            )),
            (_, w) => {
                let w = w.clone().unwrap_or_else(|| params.default_weights());
                Ok(Some(MpSensor::new(sensor.clone(), w)?))
            }
        }
    }
}

/// GRAPE's settings.
#[derive(Debug, Args)]
pub struct OptimiserArgs {
    /// Number of random restarts (run in parallel; the best is kept).
    #[arg(long, default_value_t = GrapeOptions::default().restarts)]
    pub restarts: usize,
    /// Seed of the restarts' initial controls.
    #[arg(long, default_value_t = 0, value_parser = super::parse_seed)]
    pub seed: u64,
    /// Initial amplitudes: the drift-cancelling controls (μ3 = −ω0/2 for dephasing) plus
    /// uniform noise in [-init-scale, init-scale].
    #[arg(long, default_value_t = GrapeOptions::default().init_scale)]
    pub init_scale: f64,
    /// Start from zero controls plus noise instead of the drift-cancelling controls.
    #[arg(long)]
    pub no_cancel_drift: bool,
    /// Maximum L-BFGS iterations per restart.
    #[arg(long, default_value_t = GrapeOptions::default().lbfgs.max_iter)]
    pub max_iter: usize,
}

impl OptimiserArgs {
    pub(super) fn options(&self) -> GrapeOptions {
        let mut opts = GrapeOptions {
            restarts: self.restarts,
            seed: self.seed,
            init_scale: self.init_scale,
            cancel_drift: !self.no_cancel_drift,
            ..GrapeOptions::default()
        };
        opts.lbfgs.max_iter = self.max_iter;
        opts
    }
}

#[derive(Debug, Args)]
pub struct GrapeArgs {
    #[command(flatten)]
    pub task: TaskArgs,
    #[command(flatten)]
    pub optimiser: OptimiserArgs,
    /// Output CSV: one row per step, one column per control.
    #[arg(long)]
    pub out: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct QfiArgs {
    #[command(flatten)]
    pub task: TaskArgs,
    /// Controls CSV (optional header, one row per step, one column per control).
    /// Amplitudes beyond the bound are clipped, exactly as the environment does.
    #[arg(long)]
    pub controls: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: SensorCmd) -> anyhow::Result<()> {
    match cmd {
        SensorCmd::Grape(args) => grape_cmd(args),
        SensorCmd::Qfi(args) => qfi_cmd(args),
        SensorCmd::Scaling(args) => super::sensor_scaling::run(args),
    }
}

fn grape_cmd(args: GrapeArgs) -> anyhow::Result<()> {
    let sensor = args.task.sensor()?;
    if let Some(task) = args.task.mp(&sensor)? {
        return super::sensor_mp::grape(&task, &args.optimiser.options(), &args.out, args.json);
    }
    let cfg = sensor.config().base.clone();
    let n = sensor.qubits();
    qgail_core::output::check("--out", &args.out, None)?;
    let opts = args.optimiser.options();
    // n > 1: the one-qubit optimum (same task and options) is run after, for the references.
    let runs = opts.restarts * if n > 1 { 2 } else { 1 };
    let bar = indicatif::ProgressBar::new(runs as u64).with_message("GRAPE restarts");
    if args.json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let start = Instant::now();
    let result = grape_with_progress(&sensor, &opts, &|_| bar.inc(1))?;
    let seconds = start.elapsed().as_secs_f64();
    let one = if n > 1 {
        bar.set_message("GRAPE restarts (one-qubit reference)");
        let start = Instant::now();
        let r = grape_with_progress(&cfg, &opts, &|_| bar.inc(1))?;
        Some((References::new(n, r.qfi), start.elapsed().as_secs_f64()))
    } else {
        None
    };
    bar.finish_and_clear();
    let names = sensor.control_names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    write_controls(&args.out, &names, &result.controls)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let max_abs = result
        .controls
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let iterations: usize = result.restarts.iter().map(|r| r.iterations).sum();
    if args.json {
        let restarts: Vec<f64> = result.restarts.iter().map(|r| r.qfi).collect();
        let mut out = serde_json::json!({
            "noise": cfg.noise.name(), "time": cfg.time, "dt": cfg.dt, "bound": cfg.bound,
            "qfi": result.qfi, "no_control_qfi": result.no_control_qfi,
            "noiseless_limit": result.noiseless_limit, "qcrb": qcrb(result.qfi, 1),
            "max_abs_control": max_abs, "restart_qfi": restarts, "best_restart": result.best_restart,
            "iterations": iterations, "seconds": seconds, "out": args.out.display().to_string(),
        });
        if let Some((r, one_seconds)) = &one {
            let extra = serde_json::json!({
                "qubits": n, "probe": sensor.config().probe.name(),
                "max_abs_coupling": max_coupling(&result, n),
                "one_qubit_qfi": r.one_qubit, "sql": r.sql, "heisenberg": r.heisenberg,
                "one_qubit_seconds": one_seconds,
            });
            out.as_object_mut()
                .expect("an object")
                .extend(extra.as_object().expect("an object").clone());
        }
        out!("{out}")?;
    } else {
        match &one {
            None => out!(
                "GRAPE, {} noise, T = {}, dt = {}, bound = {}",
                cfg.noise.name(),
                cfg.time,
                cfg.dt,
                bound_str(cfg.bound)
            )?,
            Some(_) => out!(
                "GRAPE, {} noise, {n} qubits ({} probe), T = {}, dt = {}, bound = {}",
                cfg.noise.name(),
                sensor.config().probe.name(),
                cfg.time,
                cfg.dt,
                bound_str(cfg.bound)
            )?,
        }
        out!("QFI reached         {:.6}", result.qfi)?;
        out!("no-control QFI      {:.6}", result.no_control_qfi)?;
        match &one {
            None => out!("noiseless limit T²  {:.6}", result.noiseless_limit)?,
            Some((r, _)) => {
                out!("one-qubit GRAPE F1  {:.6}", r.one_qubit)?;
                out!("SQL n·F1            {:.6}", r.sql)?;
                out!("Heisenberg n²·F1    {:.6}", r.heisenberg)?;
                out!("noiseless (nT)²     {:.6}", result.noiseless_limit)?;
            }
        }
        out!("QCRB (M = 1)        {:.6}", qcrb(result.qfi, 1))?;
        out!("max |mu|            {max_abs:.4}")?;
        if one.is_some() {
            out!("max |zz coupling|   {:.4}", max_coupling(&result, n))?;
        }
        let per: Vec<String> = result
            .restarts
            .iter()
            .map(|r| format!("{:.4}", r.qfi))
            .collect();
        out!(
            "restarts            {} (best #{}): {}",
            result.restarts.len(),
            result.best_restart,
            per.join(" ")
        )?;
        out!("L-BFGS iterations   {iterations}")?;
        out!("seconds             {seconds:.3}")?;
        if let Some((_, one_seconds)) = &one {
            out!("one-qubit seconds   {one_seconds:.3}")?;
        }
        out!("controls written to {}", args.out.display())?;
    }
    Ok(())
}

/// The reference levels of an n-qubit result, from the one-qubit GRAPE optimum `F1` at the
/// same T, noise and options: the standard quantum limit `n·F1` (n independent optimally
/// controlled qubits) and the Heisenberg scaling `n²·F1` of that optimum.
pub(super) struct References {
    pub one_qubit: f64,
    pub sql: f64,
    pub heisenberg: f64,
}

impl References {
    pub(super) fn new(n: usize, one_qubit: f64) -> Self {
        let n = n as f64;
        Self {
            one_qubit,
            sql: n * one_qubit,
            heisenberg: n * n * one_qubit,
        }
    }
}

/// Largest |amplitude| of the σz⊗σz couplings (the last n − 1 columns).
pub(super) fn max_coupling(r: &GrapeResult, n: usize) -> f64 {
    r.controls
        .iter()
        .flat_map(|row| row[row.len() + 1 - n..].iter())
        .fold(0.0f64, |m, v| m.max(v.abs()))
}

fn bound_str(b: Option<f64>) -> String {
    b.map_or("none".to_string(), |b| b.to_string())
}

fn qfi_cmd(args: QfiArgs) -> anyhow::Result<()> {
    let sensor = args.task.sensor()?;
    let cfg = sensor.config().base.clone();
    let n = sensor.qubits();
    let steps = cfg.steps()?;
    let names = sensor.control_names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let raw = read_controls(&args.controls, &names, steps)?;
    let mut clipped = 0usize;
    let controls: Vec<Vec<f64>> = raw
        .iter()
        .map(|row| {
            row.iter()
                .map(|&u| {
                    let c = cfg.clip(u);
                    clipped += usize::from(c != u);
                    c
                })
                .collect()
        })
        .collect();
    if let Some(task) = args.task.mp(&sensor)? {
        return super::sensor_mp::qfi(&task, &controls, clipped, &args.controls, args.json);
    }
    let f = final_qfi(&sensor, &controls)?;
    let f_nc = *no_control_qfi(&sensor)?.last().expect("at least one step");
    let limit = sensor.noiseless_limit();
    if args.json {
        let mut out = serde_json::json!({
            "noise": cfg.noise.name(), "time": cfg.time, "dt": cfg.dt, "bound": cfg.bound,
            "qfi": f, "no_control_qfi": f_nc, "noiseless_limit": limit,
            "qcrb": qcrb(f, 1), "clipped": clipped, "controls": args.controls.display().to_string(),
        });
        if n > 1 {
            out["qubits"] = n.into();
            out["probe"] = sensor.config().probe.name().into();
        }
        out!("{out}")?;
    } else {
        if n > 1 {
            out!(
                "{} noise, {n} qubits ({} probe), T = {}, dt = {}, bound = {}",
                cfg.noise.name(),
                sensor.config().probe.name(),
                cfg.time,
                cfg.dt,
                bound_str(cfg.bound)
            )?;
        } else {
            out!(
                "{} noise, T = {}, dt = {}, bound = {}",
                cfg.noise.name(),
                cfg.time,
                cfg.dt,
                bound_str(cfg.bound)
            )?;
        }
        out!("QFI                 {f:.6}")?;
        out!("no-control QFI      {f_nc:.6}")?;
        if n > 1 {
            out!("noiseless (nT)²     {limit:.6}")?;
        } else {
            out!("noiseless limit T²  {limit:.6}")?;
        }
        out!("QCRB (M = 1)        {:.6}", qcrb(f, 1))?;
        out!("clipped amplitudes  {clipped}")?;
    }
    Ok(())
}
