//! `qgail circuit eval` and `qgail bench circuit`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use rand_distr::{Distribution, StandardNormal};
use serde_json::json;

use super::scaling::median;
use qgail_core::quantum::batch::Kernel;
use qgail_core::quantum::spec::CircuitSpec;
use qgail_core::quantum::{
    batch, flops, jacobian, lanes, qasm, AnsatzConfig, Circuit, Convention, GradMethod,
};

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

fn eval(args: EvalArgs) -> anyhow::Result<()> {
    if let Some(path) = &args.qasm {
        qgail_core::output::check("--qasm", path, None)?;
    }
    // Read here rather than with `CircuitSpec::load`, so that a file that cannot be read
    // (exit 1) stays apart from a spec that is wrong (exit 2).
    let shown = args.spec.display();
    let text = qgail_core::limits::read_text(&args.spec).with_context(|| shown.to_string())?;
    let json = args
        .spec
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let spec = CircuitSpec::parse(&text, json).map_err(|e| usage!("{shown}: {e}"))?;
    let l = spec.build().with_context(|| shown.to_string())?;
    let c = &l.circuit;
    let ni = c.num_inputs();
    let mut samples = Vec::new();
    for i in 0..l.batch {
        let x = &l.inputs[i * ni..(i + 1) * ni];
        // Shot runs of different rows get different seeds.
        let method = match &args.method {
            GradMethod::Shots { shots, seed } => GradMethod::Shots {
                shots: *shots,
                seed: seed.wrapping_add(2 * i as u64),
            },
            m => m.clone(),
        };
        let j = jacobian(c, &l.params, x, &method)?;
        samples.push(json!({ "input": x, "expectations": j.expectations, "grad_params": j.d_params, "grad_inputs": j.d_inputs }));
    }
    if let Some(path) = &args.qasm {
        if args.qasm_input >= l.batch {
            return Err(usage!(
                "--qasm-input {} but the spec has {} input rows",
                args.qasm_input,
                l.batch
            ));
        }
        let x = &l.inputs[args.qasm_input * ni..(args.qasm_input + 1) * ni];
        let text = qasm::to_qasm(c, &l.params, x)?;
        qgail_core::output::write_file(path, text.as_bytes())?;
    }
    let n = c.num_qubits();
    let groups: serde_json::Map<String, serde_json::Value> = c
        .groups()
        .iter()
        .map(|g| (g.name.clone(), json!([g.range.start, g.range.end])))
        .collect();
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
    let text = if args.pretty {
        serde_json::to_string_pretty(&out)?
    } else {
        out.to_string()
    };
    print_line(&text)
}

/// Print a line to stdout (see [`out!`]).
fn print_line(text: &str) -> anyhow::Result<()> {
    out!("{text}")
}

/// Which observables the bench circuit reads out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchObs {
    /// One observable, Z⊗…⊗Z on every qubit (the peer scripts' circuit).
    Parity,
    /// One observable per qubit, Z0 … Z(n−1) (the sensor policy's read-out).
    Each,
}

/// Ready-made bench circuits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchPreset {
    /// The sensor policy of `configs/sensor_dephasing_qgail.toml`: 8 qubits, one layer,
    /// encode-first, CZ ring, Z0 … Z7, frozen λ.
    Sensor,
}

/// Which kernel the bench runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchKernel {
    /// The library's default for the circuit.
    Auto,
    Scalar,
    Lanes,
    Product,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Qubits n (default 4; 8 with `--preset sensor`).
    #[arg(long)]
    pub qubits: Option<usize>,
    /// Variational layers L (default 3; 1 with `--preset sensor`).
    #[arg(long)]
    pub layers: Option<usize>,
    /// Placement of the encoding layers (`paper`: L−1 between the variational layers;
    /// `encode-first`: one before each). Default paper; encode-first with `--preset sensor`.
    #[arg(long, value_parser = super::named(&Convention::ALL, |c| c.name()))]
    pub convention: Option<Convention>,
    /// Read-out observables (default parity; each with `--preset sensor`).
    #[arg(long, value_enum)]
    pub observables: Option<BenchObs>,
    /// A ready-made circuit; the flags above override its parts.
    #[arg(long, value_enum)]
    pub preset: Option<BenchPreset>,
    /// Kernel to time.
    #[arg(long, value_enum, default_value = "auto")]
    pub kernel: BenchKernel,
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
    /// Measure thread scaling instead: forward + VJP with one thread pinned to each CPU and
    /// with `--threads` (default: all CPUs) pinned one per CPU, interleaved in `--reps`
    /// rounds of ~50 ms slices in one process (Linux; see `cli::scaling`).
    #[arg(long)]
    pub scaling: bool,
}

const MAX_REPS: usize = 10_000;

/// Process CPU time (user + system) in seconds, from `/proc/self/stat` (Linux only).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// The circuit of the side-by-side benchmarks with PennyLane and tensorcircuit: the
/// paper's ansatz at [`AnsatzConfig::new`]'s defaults (CZ ring), Z read out on every qubit.
pub fn peer_circuit(qubits: usize, layers: usize) -> anyhow::Result<Circuit> {
    let obs: Vec<String> = (0..qubits).map(|q| format!("Z{q}")).collect();
    Ok(AnsatzConfig::new(qubits, layers, &obs.join(" ")).build()?)
}

/// The circuit the bench arguments describe.
fn bench_config(args: &BenchArgs) -> AnsatzConfig {
    let sensor = args.preset == Some(BenchPreset::Sensor);
    let n = args.qubits.unwrap_or(if sensor { 8 } else { 4 });
    let mut cfg = AnsatzConfig::new(n, args.layers.unwrap_or(if sensor { 1 } else { 3 }), "Z0");
    cfg.convention = args.convention.unwrap_or(if sensor {
        Convention::EncodeFirst
    } else {
        Convention::Paper
    });
    let z: Vec<String> = (0..n).map(|q| format!("Z{q}")).collect();
    let each = if sensor {
        BenchObs::Each
    } else {
        BenchObs::Parity
    };
    cfg.observables = match args.observables.unwrap_or(each) {
        BenchObs::Parity => vec![z.join(" ")],
        BenchObs::Each => z,
    };
    cfg.freeze_lambda = sensor;
    cfg
}

fn check_bench_args(args: &BenchArgs, c: &Circuit) -> anyhow::Result<()> {
    if args.batch == 0 {
        return Err(usage!("--batch must be at least 1"));
    }
    // The largest per-sample buffer is the inputs (or their gradients) or the outputs.
    let each = 8 * c.num_inputs().max(c.num_outputs()).max(1);
    qgail_core::limits::check_alloc("--batch", args.batch as f64, each)?;
    if !(1..=MAX_REPS).contains(&args.reps) {
        return Err(usage!(
            "--reps {}: must be between 1 and {MAX_REPS} (each rep runs for about 50 ms); pass fewer",
            args.reps
        ));
    }
    if let Some(t) = args.threads {
        if t == 0 {
            return Err(usage!("--threads must be at least 1"));
        }
        qgail_core::limits::check_threads("--threads", t)?;
    }
    Ok(())
}

pub fn bench(args: BenchArgs) -> anyhow::Result<()> {
    let cfg = bench_config(&args);
    let c = cfg.build()?;
    check_bench_args(&args, &c)?;
    let kernel = match args.kernel {
        BenchKernel::Auto => Kernel::auto(&c),
        BenchKernel::Scalar => Kernel::Scalar,
        BenchKernel::Lanes => Kernel::Lanes,
        BenchKernel::Product => Kernel::Product,
    };
    let params = c.init_params(0);
    let mut rng = qgail_core::rng::rng(1);
    let inputs: Vec<f64> = (0..args.batch * c.num_inputs())
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    let (b, k) = (args.batch, c.num_outputs());
    let kernel_name = format!("{kernel:?}").to_lowercase();
    if args.scaling {
        let cot = vec![1.0; b * k];
        let work = || -> anyhow::Result<usize> {
            batch::vjp_with(kernel, &c, &params, &inputs, b, &cot)?;
            Ok(b)
        };
        let s = super::scaling::measure(args.threads, args.reps, &work)?;
        if args.json {
            let mut o = s.json();
            o["qubits"] = json!(cfg.qubits);
            o["layers"] = json!(cfg.layers);
            o["batch"] = json!(b);
            o["kernel"] = json!(kernel_name);
            out!("{o}")?;
        } else {
            out!(
                "thread scaling of forward + VJP: {} qubits, {} layers, batch {b}, {kernel_name} kernel",
                cfg.qubits, cfg.layers
            )?;
            s.print()?;
        }
        return Ok(());
    }
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = args.threads {
        pool = pool.num_threads(t);
    }
    let pool = pool.build()?;
    let threads = pool.current_num_threads();
    let (fwd, vjp, checksum, cpu) =
        pool.install(|| -> anyhow::Result<(f64, f64, f64, [Option<f64>; 2])> {
            let mut out = vec![0.0; b * k];
            let cot = vec![1.0; b * k];
            let mut dp = Vec::new();
            // Each timed rep runs whole batches for at least ~50 ms.
            // Also samples per CPU-second over all reps: robust to other load on a shared machine.
            let time =
                |f: &mut dyn FnMut() -> anyhow::Result<()>| -> anyhow::Result<(f64, Option<f64>)> {
                    f()?;
                    let mut rates = Vec::new();
                    let (cpu0, mut total) = (cpu_seconds(), 0usize);
                    for _ in 0..args.reps {
                        let (t0, mut done) = (Instant::now(), 0usize);
                        while done == 0 || t0.elapsed().as_secs_f64() < 0.05 {
                            f()?;
                            done += b;
                        }
                        rates.push(done as f64 / t0.elapsed().as_secs_f64());
                        total += done;
                    }
                    let cpu = cpu0
                        .zip(cpu_seconds())
                        .map(|(a, b)| b - a)
                        .filter(|&d| d > 0.0)
                        .map(|d| total as f64 / d);
                    Ok((median(rates), cpu))
                };
            let (fwd, cf) = time(&mut || {
                Ok(batch::forward_with(
                    kernel, &c, &params, &inputs, b, &mut out,
                )?)
            })?;
            let (vjp, cv) = time(&mut || {
                dp = batch::vjp_with(kernel, &c, &params, &inputs, b, &cot)?.dparams;
                Ok(())
            })?;
            Ok((fwd, vjp, dp.iter().sum::<f64>(), [cf, cv]))
        })?;
    let fl = flops::per_sample(&c, kernel);
    let (gf, gv) = (fwd * fl.forward as f64 * 1e-9, vjp * fl.vjp as f64 * 1e-9);
    let conv = cfg.convention.name();
    if args.json {
        let o = json!({
            "qubits": cfg.qubits, "layers": cfg.layers, "encoding_layers": cfg.encoding_layers(),
            "convention": conv, "observables": cfg.observables, "freeze_lambda": cfg.freeze_lambda,
            "kernel": kernel_name, "simd": format!("{:?}", lanes::simd_level()).to_lowercase(),
            "batch": b, "threads": threads, "reps": args.reps, "num_params": c.num_params(),
            "forward_samples_per_s": fwd, "forward_vjp_samples_per_s": vjp, "grad_checksum": checksum,
            "forward_samples_per_cpu_s": cpu[0], "forward_vjp_samples_per_cpu_s": cpu[1],
            "forward_flops_per_sample": fl.forward, "forward_vjp_flops_per_sample": fl.vjp,
            "forward_gflops": gf, "forward_vjp_gflops": gv,
        });
        out!("{o}")?;
    } else {
        let obs = if cfg.observables.len() == 1 {
            "Z⊗…⊗Z".to_string()
        } else {
            format!("Z0…Z{}", cfg.qubits - 1)
        };
        out!(
            "circuit: {} qubits, {} variational + {} encoding layers ({conv}), CZ ring, {obs}, {} parameters; {kernel_name} kernel; batch {b}, {threads} thread(s), median of {}",
            cfg.qubits,
            cfg.layers,
            cfg.encoding_layers(),
            c.num_params(),
            args.reps
        )?;
        let per_cpu =
            |v: Option<f64>| v.map_or(String::new(), |v| format!("   ({v:.0} per CPU-second)"));
        out!(
            "forward:      {fwd:>14.0} samples/s {gf:>7.2} GFLOP/s{}",
            per_cpu(cpu[0])
        )?;
        out!(
            "forward+VJP:  {vjp:>14.0} samples/s {gv:>7.2} GFLOP/s{}",
            per_cpu(cpu[1])
        )?;
        out!("(GFLOP/s: state-vector arithmetic the kernel executes, {} + {} flops per sample; see quantum::flops)", fl.forward, fl.vjp - fl.forward)?;
    }
    Ok(())
}
