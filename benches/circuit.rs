//! Criterion benches of the batch kernels: forward and forward+VJP of the paper ansatz
//! (3 variational layers, CZ ring, Z on every qubit) from 4 to 20 qubits.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use qgail::quantum::{batch, AnsatzConfig};

fn kernels(c: &mut Criterion) {
    let mut g = c.benchmark_group("circuit");
    g.sample_size(10);
    for n in [4usize, 8, 12, 16, 20] {
        let obs: Vec<String> = (0..n).map(|q| format!("Z{q}")).collect();
        let circ = AnsatzConfig::new(n, 3, &obs.join(" ")).build().unwrap();
        let p = circ.init_params(0);
        // Keep the work per iteration roughly constant across n.
        let b = (1usize << 16 >> n).max(2);
        let x: Vec<f64> = (0..b * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let (mut out, cot) = (vec![0.0; b], vec![1.0; b]);
        g.throughput(Throughput::Elements(b as u64));
        g.bench_with_input(BenchmarkId::new("forward", n), &n, |bch, _| {
            bch.iter(|| batch::forward(&circ, &p, &x, b, &mut out).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("forward_vjp", n), &n, |bch, _| {
            bch.iter(|| batch::vjp(&circ, &p, &x, b, &cot).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
