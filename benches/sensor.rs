//! Sensor throughput: one final QFI, one QFI + adjoint gradient, one GRAPE restart
//! (dephasing, T = 5, Δt = 0.1, 50 steps × 3 controls), and the QFI + gradient of the
//! 2- and 3-qubit sensor on both kernels. `cargo bench --bench sensor`.

use criterion::{criterion_group, criterion_main, Criterion};
use qgail_core::sensor::dynamics::{Dynamics, Kernel};
use qgail_core::sensor::{
    grape, ControlTask, GrapeOptions, MultiQubitConfig, MultiQubitSensor, SensorConfig,
};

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
    let mut group = c.benchmark_group("qubits");
    group.sample_size(10);
    for n in [2, 3] {
        let s = MultiQubitSensor::new(MultiQubitConfig {
            qubits: n,
            ..MultiQubitConfig::default()
        })
        .unwrap();
        let controls: Vec<f64> = (0..steps * s.n_controls())
            .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.4)
            .collect();
        for (name, kernel) in [("dense", Kernel::Dense), ("taylor", Kernel::Taylor)] {
            let d = Dynamics::with_kernel(&s.model(), s.probe(), 0.1, kernel).unwrap();
            let id = format!("{n} qubits QFI + adjoint gradient, {name} kernel");
            group.bench_function(id, |b| {
                b.iter(|| {
                    d.qfi_and_gradient(std::hint::black_box(&controls))
                        .unwrap()
                        .0
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
