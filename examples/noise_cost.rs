//! Cost of noisy evaluation: density matrix vs Monte-Carlo trajectories on the paper's
//! ansatz (3 variational layers, CZ ring, observable Z on every qubit), one input row.
//!
//!     RAYON_NUM_THREADS=1 cargo run --release --example noise_cost [-- REPS [QUBITS ...]]
//!     RAYON_NUM_THREADS=1 cargo run --release --example noise_cost -- once QUBITS METHOD [SHOTS]
//!
//! The first form prints a markdown table of median times at 4, 6 and 8 qubits (or those
//! given) and the trajectory count at which both methods cost the same. The second runs
//! one evaluation (METHOD = `density-matrix` or `trajectories:T`), for whole-process timers
//! and instruction counters.

use std::time::Instant;

use qgail_core::noise::{self, Method, NoiseModel, Simulation};
use qgail_core::quantum::{AnsatzConfig, Circuit};

const MODEL: &str = "depolarizing:0.001/0.01,amplitude-damping:0.002,readout:0.01";

/// The circuit, its parameters and one input row at `n` qubits.
fn setup(n: usize) -> (Circuit, Vec<f64>, Vec<f64>) {
    let c = AnsatzConfig::new(n, 3, &"Z".repeat(n))
        .build()
        .expect("ansatz");
    let p = c.init_params(0);
    let x = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
    (c, p, x)
}

/// Median wall seconds of `reps` calls of `f`.
fn median_secs(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn once(args: &[String]) {
    let usage = "usage: noise_cost once QUBITS METHOD [SHOTS]";
    let n: usize = args.first().and_then(|a| a.parse().ok()).expect(usage);
    let method = Method::parse(args.get(1).expect(usage)).expect("METHOD");
    let mut sim = Simulation::density_matrix()
        .with_method(method)
        .expect("METHOD");
    if let Some(s) = args.get(2) {
        sim = sim.with_shots(s.parse().expect(usage)).expect("SHOTS");
    }
    let (c, p, x) = setup(n);
    let model = NoiseModel::parse(MODEL).expect("model");
    let e = noise::estimate(&c, &p, &x, 1, &model, &sim).expect("estimate");
    println!("{} ± {}", e.values[0], e.std_err[0]);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("once") {
        return once(&args[1..]);
    }
    let nums: Vec<usize> = args
        .iter()
        .map(|a| {
            a.parse()
                .expect("arguments: REPS [QUBITS ...] as whole numbers")
        })
        .collect();
    let reps = nums.first().copied().unwrap_or(7).max(1);
    let sizes = if nums.len() > 1 {
        nums[1..].to_vec()
    } else {
        vec![4, 6, 8]
    };
    let model = NoiseModel::parse(MODEL).expect("model");
    let (trajectories, shots) = (1000u64, 1000u64);
    let threads = rayon::current_num_threads();
    println!("model `{model}`, {reps} repetitions, medians, one row, {threads} thread(s)\n");
    println!("| qubits | gates | density matrix | + {shots} shots | {trajectories} trajectories | per trajectory | break-even T | σ at break-even | {shots} traj × 1 shot |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for n in sizes {
        let (c, p, x) = setup(n);
        let run = |sim: &Simulation| noise::estimate(&c, &p, &x, 1, &model, sim).expect("estimate");
        let dm = Simulation::density_matrix();
        let traj = Simulation::trajectories(trajectories).expect("trajectories");
        let sims = [
            dm,
            dm.with_shots(shots).expect("shots"),
            traj,
            traj.with_shots(shots).expect("shots"),
        ];
        let t: Vec<f64> = sims
            .iter()
            .map(|s| {
                median_secs(reps, || {
                    run(s);
                })
            })
            .collect();
        let per = t[2] / trajectories as f64;
        let even = t[0] / per;
        // σ scales as 1/√T: the error bar trajectories reach for the density matrix's cost.
        let sigma = run(&traj).std_err[0] * (trajectories as f64 / even).sqrt();
        println!(
            "| {n} | {} | {:.3} ms | {:.3} ms | {:.3} ms | {:.2} µs | {even:.0} | {sigma:.1e} | {:.3} ms |",
            c.gates().len(),
            t[0] * 1e3,
            t[1] * 1e3,
            t[2] * 1e3,
            per * 1e6,
            t[3] * 1e3
        );
    }
}
