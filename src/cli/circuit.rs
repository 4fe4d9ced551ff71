//! `qgail circuit eval` and `qgail bench circuit`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use rand_distr::{Distribution, StandardNormal};
use serde_json::json;

use crate::quantum::spec::CircuitSpec;
use crate::quantum::{batch, qasm, AnsatzConfig, Circuit, GradMethod};

#[derive(Debug, Subcommand)]
pub enum CircuitCmd {
    /// Evaluate a circuit spec (JSON or TOML, see docs/circuit-spec.md): prints JSON with the
    /// expectation values and the gradient with respect to every parameter and input.
    Eval(EvalArgs),
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The circuit spec file (`.json`, otherwise read as TOML).
    pub spec: PathBuf,
    /// Gradient method: `adjoint`, `param-shift`, or `shots:N[:SEED]` (N shots per
    /// expectation, parameter-shift gradient from shots).
    #[arg(long, default_value = "adjoint", value_parser = GradMethod::parse)]
    pub method: GradMethod,
    /// Also write the circuit bound to one input as OpenQASM 2.0 to this file.
    #[arg(long)]
    pub qasm: Option<PathBuf>,
    /// Which input row `--qasm` binds.
    #[arg(long, default_value_t = 0)]
    pub qasm_input: usize,
    /// Pretty-print the JSON.
    #[arg(long)]
    pub pretty: bool,
}

pub fn run(cmd: CircuitCmd) -> anyhow::Result<()> {
    match cmd {
        CircuitCmd::Eval(args) => eval(args),
    }
}

/// Expectations and per-sample Jacobians for one input row, by `method` (one VJP per
/// observable with a one-hot cotangent).
pub fn jacobian(c: &Circuit, params: &[f64], x: &[f64], method: &GradMethod) -> anyhow::Result<(Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>)> {
    let k = c.num_outputs();
    let mut h = vec![0.0; k];
    method.forward(c, params, x, 1, &mut h)?;
    let (mut jp, mut ji) = (Vec::new(), Vec::new());
    for o in 0..k {
        let mut cot = vec![0.0; k];
        cot[o] = 1.0;
        let (mut out, mut dp, mut dx) = (vec![0.0; k], vec![0.0; c.num_params()], vec![0.0; x.len()]);
        method.vjp(c, params, x, 1, &cot, &mut out, &mut dp, &mut dx)?;
        jp.push(dp);
        ji.push(dx);
    }
    Ok((h, jp, ji))
}

fn eval(args: EvalArgs) -> anyhow::Result<()> {
    let spec = CircuitSpec::load(&args.spec)?;
    let l = spec.build().map_err(|e| anyhow::anyhow!("{}: {e}", args.spec.display()))?;
    let c = &l.circuit;
    let ni = c.num_inputs();
    let mut samples = Vec::new();
    for i in 0..l.batch {
        let x = &l.inputs[i * ni..(i + 1) * ni];
        // Shot runs of different rows get different seeds.
        let method = match &args.method {
            GradMethod::Shots { shots, seed } => GradMethod::Shots { shots: *shots, seed: seed.wrapping_add(2 * i as u64) },
            m => m.clone(),
        };
        let (h, jp, ji) = jacobian(c, &l.params, x, &method)?;
        samples.push(json!({ "input": x, "expectations": h, "grad_params": jp, "grad_inputs": ji }));
    }
    if let Some(path) = &args.qasm {
        anyhow::ensure!(args.qasm_input < l.batch, "--qasm-input {} but the spec has {} input rows", args.qasm_input, l.batch);
        let x = &l.inputs[args.qasm_input * ni..(args.qasm_input + 1) * ni];
        let text = qasm::to_qasm(c, &l.params, x)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    let n = c.num_qubits();
    let groups: serde_json::Map<String, serde_json::Value> =
        c.groups().iter().map(|g| (g.name.clone(), json!([g.range.start, g.range.end]))).collect();
    let method = match &args.method {
        GradMethod::Adjoint => "adjoint".to_string(),
        GradMethod::ParamShift => "param-shift".to_string(),
        GradMethod::Shots { shots, seed } => format!("shots:{shots}:{seed}"),
    };
    let out = json!({
        "qubits": n,
        "num_params": c.num_params(),
        "num_inputs": ni,
        "groups": groups,
        "observables": c.observables().iter().map(|o| o.to_text(n)).collect::<Vec<_>>(),
        "method": method,
        "params": l.params,
        "samples": samples,
    });
    println!("{}", if args.pretty { serde_json::to_string_pretty(&out)? } else { out.to_string() });
    Ok(())
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Qubits n (the observable is Z⊗…⊗Z on all of them).
    #[arg(long, default_value_t = 4)]
    pub qubits: usize,
    /// Variational layers L in the paper's convention (L−1 encoding layers between them).
    #[arg(long, default_value_t = 3)]
    pub layers: usize,
    /// Samples per batch.
    #[arg(long, default_value_t = 4096)]
    pub batch: usize,
    /// Rayon threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Timed repetitions of each measurement; the median is reported.
    #[arg(long, default_value_t = 15)]
    pub reps: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The peer benchmark circuit (`shared/peers/README.md`): CZ ring, Z on every qubit.
pub fn peer_circuit(qubits: usize, layers: usize) -> anyhow::Result<Circuit> {
    let obs: Vec<String> = (0..qubits).map(|q| format!("Z{q}")).collect();
    Ok(AnsatzConfig::new(qubits, layers, &obs.join(" ")).build()?)
}

pub fn bench(args: BenchArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.batch > 0 && args.reps > 0, "--batch and --reps must be at least 1");
    let c = peer_circuit(args.qubits, args.layers)?;
    let params = c.init_params(0);
    let mut rng = crate::rng::rng(1);
    let inputs: Vec<f64> = (0..args.batch * c.num_inputs()).map(|_| StandardNormal.sample(&mut rng)).collect();
    let b = args.batch;
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = args.threads {
        anyhow::ensure!(t > 0, "--threads must be at least 1");
        pool = pool.num_threads(t);
    }
    let pool = pool.build()?;
    let threads = pool.current_num_threads();
    let (fwd, vjp, checksum) = pool.install(|| -> anyhow::Result<(f64, f64, f64)> {
        let mut out = vec![0.0; b];
        let cot = vec![1.0; b];
        let (mut dp, mut dx) = (vec![0.0; c.num_params()], vec![0.0; inputs.len()]);
        // Each timed rep runs whole batches for at least ~50 ms.
        let time = |f: &mut dyn FnMut() -> anyhow::Result<()>| -> anyhow::Result<f64> {
            f()?;
            let mut rates = Vec::new();
            for _ in 0..args.reps {
                let (t0, mut done) = (Instant::now(), 0usize);
                while done == 0 || t0.elapsed().as_secs_f64() < 0.05 {
                    f()?;
                    done += b;
                }
                rates.push(done as f64 / t0.elapsed().as_secs_f64());
            }
            Ok(median(rates))
        };
        let fwd = time(&mut || Ok(batch::forward(&c, &params, &inputs, b, &mut out)?))?;
        let vjp = time(&mut || Ok(batch::vjp(&c, &params, &inputs, b, &cot, &mut out, &mut dp, &mut dx)?))?;
        Ok((fwd, vjp, dp.iter().sum::<f64>()))
    })?;
    if args.json {
        let o = json!({
            "qubits": args.qubits, "layers": args.layers, "encoding_layers": args.layers.saturating_sub(1),
            "batch": b, "threads": threads, "reps": args.reps, "num_params": c.num_params(),
            "forward_samples_per_s": fwd, "forward_vjp_samples_per_s": vjp, "grad_checksum": checksum,
        });
        println!("{o}");
    } else {
        println!(
            "circuit: {} qubits, {} variational + {} encoding layers, CZ ring, {} parameters; batch {b}, {threads} thread(s), median of {}",
            args.qubits,
            args.layers,
            args.layers.saturating_sub(1),
            c.num_params(),
            args.reps
        );
        println!("forward:      {fwd:>14.0} samples/s");
        println!("forward+VJP:  {vjp:>14.0} samples/s");
    }
    Ok(())
}
