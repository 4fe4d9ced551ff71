//! Sensor throughput: one final QFI, one QFI + adjoint gradient, one GRAPE restart
//! (dephasing, T = 5, Δt = 0.1, 50 steps × 3 controls). `cargo bench --bench sensor`.

use criterion::{criterion_group, criterion_main, Criterion};
use qgail_core::sensor::{grape, GrapeOptions, SensorConfig};

fn bench(c: &mut Criterion) {
    let cfg = SensorConfig::default();
    let dynamics = cfg.dynamics().unwrap();
    let steps = cfg.steps().unwrap();
    let controls: Vec<f64> = (0..steps * 3)
        .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.2)
        .collect();
    c.bench_function("sensor final QFI (50 steps)", |b| {
        b.iter(|| {
            dynamics
                .final_state(std::hint::black_box(&controls), steps)
                .unwrap()
                .sld
                .qfi
        })
    });
    c.bench_function("sensor QFI + adjoint gradient (50 steps x 3)", |b| {
        b.iter(|| {
            dynamics
                .qfi_and_gradient(std::hint::black_box(&controls))
                .unwrap()
                .0
        })
    });
    let mut group = c.benchmark_group("grape");
    group.sample_size(10);
    group.bench_function("one restart, 300 L-BFGS iterations", |b| {
        b.iter(|| {
            grape(
                &cfg,
                &GrapeOptions {
                    restarts: 1,
                    ..GrapeOptions::default()
                },
            )
            .unwrap()
            .qfi
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
