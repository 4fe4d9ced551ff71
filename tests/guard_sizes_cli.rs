//! Bounded sizes, through the binary: inputs that declare or imply
//! huge sizes used to abort the process (SIGABRT, exit 134) on a failed allocation, and bad
//! values went through. Each must now stop with exit 2 and one line naming the field, the
//! limit and `QGAIL_MAX_ALLOC_MB`.

mod guard_common;

use std::io::Write as _;
use std::path::Path;
use std::process::Output;

use guard_common::{npy, one_line_error, qgail_env as qgail};

fn utf32(s: &str, width: usize) -> Vec<u8> {
    let mut v: Vec<u8> = s.chars().flat_map(|c| (c as u32).to_le_bytes()).collect();
    v.resize(4 * width, 0);
    v
}

/// A CartPole demonstration archive whose `observations` entry is `obs`.
fn npz(path: &Path, obs: Vec<u8>, deflate: bool) {
    let f64s = |v: &[f64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let arrays = [
        ("observations", obs),
        ("actions", npy("<i8", "(2,)", &[0u8; 16])),
        ("rewards", npy("<f8", "(2,)", &f64s(&[1.0, 1.0]))),
        ("episode_lengths", npy("<i8", "(1,)", &2i64.to_le_bytes())),
        ("env_id", npy("<U11", "()", &utf32("CartPole-v1", 11))),
    ];
    let mut z = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let method = if deflate {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let opts = zip::write::SimpleFileOptions::default().compression_method(method);
    for (name, bytes) in arrays {
        z.start_file(format!("{name}.npy"), opts).unwrap();
        z.write_all(&bytes).unwrap();
    }
    z.finish().unwrap();
}

fn train_on(expert: &Path, out: &Path) -> Output {
    let set = format!("expert=\"{}\"", expert.display());
    qgail(
        &[
            "train",
            "--config",
            "configs/cartpole_gail.toml",
            "--set",
            &set,
            "--set",
            "iterations=1",
            "--out-dir",
            out.to_str().unwrap(),
            "--quiet",
        ],
        &[],
    )
}

#[test]
fn npz_header_far_larger_than_the_file() {
    let dir = tempfile::tempdir().unwrap();
    // 50 KB of data under a header declaring (1e11, 4) float64: 3.2 TB.
    let junk: Vec<u8> = (0..50_000u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
        .collect();
    for deflate in [false, true] {
        let path = dir.path().join(format!("huge_{deflate}.npz"));
        npz(&path, npy("<f8", "(100000000000, 4)", &junk), deflate);
        let o = train_on(&path, &dir.path().join("runs"));
        one_line_error(
            &o,
            &[
                "`observations` of shape [100000000000, 4]",
                "QGAIL_MAX_ALLOC_MB",
            ],
        );
        // Within the budget but larger than the entry: truncated, before allocating it.
        let path = dir.path().join(format!("short_{deflate}.npz"));
        npz(&path, npy("<f8", "(1000000, 4)", &junk), deflate);
        one_line_error(
            &train_on(&path, &dir.path().join("runs")),
            &[
                "`observations` of shape [1000000, 4] declares 32000000 bytes",
                "truncated",
            ],
        );
    }
    let runs = dir.path().join("runs");
    let left = std::fs::read_dir(&runs).map_or(0, |d| d.count());
    assert_eq!(left, 0, "no run directory is left behind");
}

#[test]
fn corrupt_npz_payload_is_reported_as_corruption() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.npz");
    let obs: Vec<u8> = (0..4000)
        .flat_map(|i| (i as f64 * 1e-3).to_le_bytes())
        .collect();
    npz(&path, npy("<f8", "(1000, 4)", &obs), true);
    let mut bytes = std::fs::read(&path).unwrap();
    // Flip bytes inside the deflated `observations` payload (the first entry).
    for b in &mut bytes[200..260] {
        *b ^= 0x5a;
    }
    std::fs::write(&path, &bytes).unwrap();
    let err = one_line_error(
        &train_on(&path, &dir.path().join("runs")),
        &["`observations`", "corrupt"],
    );
    assert!(!err.contains("descriptor"), "{err}");
}

#[test]
fn circuit_spec_with_a_huge_parameter_index() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("huge.toml");
    std::fs::write(
        &spec,
        "qubits = 2\nobservables = [\"Z0\"]\n[[gates]]\ngate = \"rx\"\nqubits = [0]\nparam = 4000000000\n",
    )
    .unwrap();
    let o = qgail(&["circuit", "eval", spec.to_str().unwrap()], &[]);
    one_line_error(
        &o,
        &["the parameter count", "4000000001", "QGAIL_MAX_ALLOC_MB"],
    );
}

#[test]
fn sensor_steps_t_over_dt_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.csv");
    let out = out.to_str().unwrap();
    for args in [["--time", "1e9"], ["--dt", "1e-9"]] {
        let mut a = vec!["sensor", "grape", "--noise", "dephasing", "--out", out];
        a.extend(args);
        one_line_error(
            &qgail(&a, &[]),
            &["`time`", "steps = T/Δt", "QGAIL_MAX_ALLOC_MB"],
        );
    }
    let a = [
        "sensor",
        "grape",
        "--noise",
        "emission",
        "--restarts",
        "1000000000000",
        "--out",
        out,
    ];
    one_line_error(&qgail(&a, &[]), &["restarts × steps", "QGAIL_MAX_ALLOC_MB"]);
    // The budget is the environment variable's: 1 MiB refuses 20 000 steps (1.5 MiB).
    let a = [
        "sensor",
        "grape",
        "--noise",
        "dephasing",
        "--dt",
        "0.00025",
        "--out",
        out,
    ];
    one_line_error(
        &qgail(&a, &[("QGAIL_MAX_ALLOC_MB", "1")]),
        &["steps = T/Δt = 20000", "over the limit of 1.000 MiB"],
    );
    assert!(!Path::new(out).exists());
}

#[test]
fn env_replay_of_an_overflowing_state_and_bench_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("cases.json");
    let output = dir.path().join("out.json");
    std::fs::write(
        &input,
        r#"[{"env": "CartPole-v1", "state": [1e308, 0, 0, 0], "actions": [0, 1]}]"#,
    )
    .unwrap();
    let o = qgail(
        &[
            "env",
            "replay",
            "--input",
            input.to_str().unwrap(),
            "--output",
            output.to_str().unwrap(),
        ],
        &[],
    );
    one_line_error(&o, &["case 0: step 0: the observation component 0 is inf"]);
    assert!(!output.exists(), "no output with null observations");
    let o = qgail(&["bench", "env", "--steps", "100000000000"], &[]);
    one_line_error(&o, &["--steps = 100000000000", "QGAIL_MAX_ALLOC_MB"]);
    let o = qgail(&["bench", "env", "--threads", "100000"], &[]);
    one_line_error(
        &o,
        &["--threads = 100000 is over the limit", "QGAIL_MAX_THREADS"],
    );
}
