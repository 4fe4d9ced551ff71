//! Runs that never lie, in the library: the run-directory lock, resume of a missing or
//! truncated `metrics.csv`, non-finite metrics cells, the checksum of every checkpoint and
//! the config hash of a run's checkpoint.

use std::collections::BTreeMap;

use candle_core::{Device, Tensor, Var};
use qgail_core::gail::config::GailConfig;
use qgail_core::gail::run_dir::{read_metrics, CheckpointMeta, MetricsRow, MetricsWriter, RunDir};
use qgail_core::nn::checkpoint::{load_checkpoint, save_checkpoint, CHECKSUM_KEY};

fn run_with_checkpoint(parent: &std::path::Path, iteration: usize) -> RunDir {
    let run = RunDir::create(parent, "CartPole-v1", "gail", 0).unwrap();
    run.write_config(&GailConfig::default()).unwrap();
    let groups = vec!["mlp".to_string()];
    let mut w = MetricsWriter::open(&run, &groups, None).unwrap();
    for i in 1..=iteration {
        let row = MetricsRow {
            iteration: i,
            eval_return: f64::NAN,
            disc_loss: f64::INFINITY,
            policy_loss: f64::NEG_INFINITY,
            ..Default::default()
        };
        w.write(&row, &BTreeMap::new()).unwrap();
    }
    let meta = CheckpointMeta {
        iteration,
        ..Default::default()
    };
    let t = Tensor::new(&[1.0f32, 2.0], &Device::Cpu).unwrap();
    run.save_checkpoint(vec![("w".into(), t)], &meta).unwrap();
    run
}

#[test]
fn lock_is_exclusive_names_the_pid_and_is_released() {
    let tmp = tempfile::tempdir().unwrap();
    let run = run_with_checkpoint(tmp.path(), 2);
    let lock = run.path.join("run.lock");
    assert_eq!(
        std::fs::read_to_string(&lock).unwrap().trim(),
        std::process::id().to_string()
    );
    // A second writer of the same directory stops before touching metrics.csv.
    let before = std::fs::read_to_string(run.path.join("metrics.csv")).unwrap();
    let other = RunDir::open(&run.path).unwrap();
    let e = MetricsWriter::open(&other, &["mlp".to_string()], Some(2))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains(&format!(
            "another qgail process (pid {})",
            std::process::id()
        )),
        "{e}"
    );
    assert!(other.write_config(&GailConfig::default()).is_err());
    assert_eq!(
        std::fs::read_to_string(run.path.join("metrics.csv")).unwrap(),
        before
    );
    // Reading needs no lock.
    assert_eq!(other.load_checkpoint().unwrap().1.iteration, 2);
    drop(run);
    assert!(!lock.exists(), "the lock file goes with its holder");
    other.lock().unwrap();
    assert!(lock.exists());
}

#[test]
fn resume_refuses_missing_or_truncated_metrics() {
    let tmp = tempfile::tempdir().unwrap();
    let run = run_with_checkpoint(tmp.path(), 3);
    let groups = vec!["mlp".to_string()];
    let metrics = run.path.join("metrics.csv");
    let full = std::fs::read_to_string(&metrics).unwrap();
    // Non-finite values are cells `nan`, `inf`, `-inf`, never empty, and read back.
    let row1 = full.lines().nth(1).unwrap();
    assert!(!row1.contains(",,") && !row1.ends_with(','), "{row1}");
    assert!(
        row1.contains(",nan,") && row1.contains(",inf,") && row1.contains(",-inf,"),
        "{row1}"
    );
    let (names, rows) = read_metrics(&run).unwrap();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    assert!(rows[0][col("eval_return")].is_nan());
    assert_eq!(rows[0][col("disc_loss")], f64::INFINITY);
    assert_eq!(rows[0][col("policy_loss")], f64::NEG_INFINITY);
    assert!(rows[0][col("grad_norm_mlp")].is_nan());

    let resume_error = || {
        MetricsWriter::open(&run, &groups, Some(3))
            .err()
            .unwrap()
            .to_string()
    };
    // Truncated: two rows for a checkpoint at iteration 3.
    let two: String = full.lines().take(3).map(|l| format!("{l}\n")).collect();
    std::fs::write(&metrics, &two).unwrap();
    let e = resume_error();
    assert!(
        e.contains("is truncated: it has 2 rows but the checkpoint is at iteration 3"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(&metrics).unwrap(),
        two,
        "left as it was"
    );
    // A partial last line (a kill mid-write) that reads as another iteration is corrupt.
    std::fs::write(&metrics, format!("{two}1")).unwrap();
    let e = resume_error();
    assert!(
        e.contains("data row 3 has iteration `1`, expected 3"),
        "{e}"
    );
    // Missing.
    std::fs::remove_file(&metrics).unwrap();
    let e = resume_error();
    assert!(
        e.contains("metrics.csv is missing but the checkpoint is at iteration 3"),
        "{e}"
    );
    // Complete, with rows after the checkpoint: those are dropped.
    std::fs::write(&metrics, &full).unwrap();
    drop(MetricsWriter::open(&run, &groups, Some(2)).unwrap());
    assert_eq!(read_metrics(&run).unwrap().1.len(), 2);
}

#[test]
fn checkpoint_of_another_config_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let run = run_with_checkpoint(tmp.path(), 1);
    let cfg_path = run.path.join("config.toml");
    let text = std::fs::read_to_string(&cfg_path).unwrap();
    // Raising `iterations` (to extend a run) keeps the checkpoint valid.
    let longer = text.replace(
        &format!("iterations = {}", GailConfig::default().iterations),
        "iterations = 99999",
    );
    assert_ne!(longer, text);
    std::fs::write(&cfg_path, &longer).unwrap();
    run.load_checkpoint().unwrap();
    // Any training key does not.
    let mut cfg = GailConfig::default();
    cfg.disc.lr *= 10.0;
    run.write_config(&cfg).unwrap();
    let e = run.load_checkpoint().err().unwrap().to_string();
    assert!(
        e.contains("checkpoint.safetensors belongs to another config"),
        "{e}"
    );
}

#[test]
fn checksum_detects_modification_and_non_finite_weights() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("ck.safetensors");
    let dev = Device::Cpu;
    let w = Var::new(&[0.5f32, -1.5, 2.5, 4.0], &dev).unwrap();
    let meta = BTreeMap::from([("algo".to_string(), "ppo".to_string())]);
    save_checkpoint(&path, &[("w".into(), w.clone())], &meta).unwrap();
    let ck = load_checkpoint(&path, &dev).unwrap();
    assert!(ck.metadata[CHECKSUM_KEY].starts_with("fnv1a64:"));

    // Finite garbage in the tensor data: the last 16 bytes of the file are `w`.
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 3] ^= 0x01;
    std::fs::write(&path, &bytes).unwrap();
    let e = load_checkpoint(&path, &dev).unwrap_err().to_string();
    assert!(
        e.contains("ck.safetensors: was modified or is corrupt"),
        "{e}"
    );

    // NaN weights with a valid checksum (a diverged run): refused, naming the tensor.
    let nan = Var::new(&[0.5f32, f32::NAN], &dev).unwrap();
    save_checkpoint(&path, &[("w".into(), nan)], &meta).unwrap();
    let e = load_checkpoint(&path, &dev).unwrap_err().to_string();
    assert!(e.contains("tensor `w` holds NaN at index 1"), "{e}");

    // A file without a checksum (an earlier qgail, another tool) still loads.
    let data: Vec<u8> = [1.0f32, 2.0].iter().flat_map(|x| x.to_le_bytes()).collect();
    let view =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![2], &data).unwrap();
    let old = safetensors::serialize([("w", view)], None).unwrap();
    std::fs::write(&path, old).unwrap();
    let ck = load_checkpoint(&path, &dev).unwrap();
    assert_eq!(ck.tensors["w"].to_vec1::<f32>().unwrap(), vec![1.0, 2.0]);
}
