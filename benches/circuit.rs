//! Criterion benches of the batch kernels: forward and forward+VJP of the paper ansatz
//! (3 variational layers, CZ ring, Z⊗…⊗Z) from 4 to 20 qubits, and of the sensor policy's
//! circuit (8 qubits, one encode-first layer, Z0…Z7).
//!
//! Throughput is set to the state-vector flops the kernel executes per iteration
//! (`qgail_core::quantum::flops`), so criterion's "elem/s" reads as FLOP/s (Gelem/s = GFLOP/s);
//! samples/s is the batch size in the benchmark id divided by the time per iteration.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use qgail_core::quantum::batch::Kernel;
use qgail_core::quantum::{batch, flops, AnsatzConfig, Circuit, Convention};

fn bench_circuit(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    circ: &Circuit,
) {
    let n = circ.num_qubits();
    let p = circ.init_params(0);
    // Keep the work per iteration roughly constant across n.
    let b = (1usize << 16 >> n).max(2);
    let x: Vec<f64> = (0..b * n).map(|i| (i as f64 * 0.37).sin()).collect();
    let k = circ.num_outputs();
    let (mut out, cot) = (vec![0.0; b * k], vec![1.0; b * k]);
    let f = flops::per_sample(circ, Kernel::auto(circ));
    let id = format!("{name}/b{b}");
    g.throughput(Throughput::Elements(f.forward * b as u64));
    g.bench_with_input(BenchmarkId::new("forward_flop", &id), &n, |bch, _| {
        bch.iter(|| batch::forward(circ, &p, &x, b, &mut out).unwrap())
    });
    g.throughput(Throughput::Elements(f.vjp * b as u64));
    g.bench_with_input(BenchmarkId::new("forward_vjp_flop", &id), &n, |bch, _| {
        bch.iter(|| batch::vjp(circ, &p, &x, b, &cot).unwrap())
    });
}

fn kernels(c: &mut Criterion) {
    let mut g = c.benchmark_group("circuit");
    g.sample_size(10);
    for n in (4usize..=20).step_by(2) {
        let obs: Vec<String> = (0..n).map(|q| format!("Z{q}")).collect();
        let circ = AnsatzConfig::new(n, 3, &obs.join(" ")).build().unwrap();
        bench_circuit(&mut g, &format!("{n}q_L3"), &circ);
    }
    let mut cfg = AnsatzConfig::new(8, 1, "Z0");
    cfg.convention = Convention::EncodeFirst;
    cfg.observables = (0..8).map(|q| format!("Z{q}")).collect();
    cfg.freeze_lambda = true;
    bench_circuit(&mut g, "sensor_8q_L1", &cfg.build().unwrap());
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
