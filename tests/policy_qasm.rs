//! `qgail policy qasm`: the exported file of a trained run, parsed back and simulated by the
//! project's own simulator, and read the way an outside user would (the `key: JSON` header),
//! gives the run's own expectations and action probabilities for that observation (1e-12);
//! `--batch` writes one file per row; an MLP run and a wrong observation are one-line errors;
//! the header names the policy exported (the selected one and its iteration, or the last).

mod policy_common;

use candle_core::{Device, Tensor};
use policy_common::{cartpole_run, ok, probabilities, qgail, tiny_run};
use qgail_core::gail::trained::TrainedRun;
use qgail_core::quantum::{batch, qasm};
use serde_json::Value;

/// The `// key: JSON` comment lines of an export.
fn header(text: &str) -> serde_json::Map<String, Value> {
    text.lines()
        .filter_map(|l| l.strip_prefix("// "))
        .filter_map(|l| l.split_once(": "))
        .filter_map(|(k, v)| Some((k.to_string(), serde_json::from_str(v).ok()?)))
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The run's own π(·|s) for one observation, in f64.
fn run_probabilities(run: &std::path::Path, s: &[f64]) -> Vec<f64> {
    let r = TrainedRun::open(run).unwrap();
    let obs = Tensor::from_vec(s.to_vec(), (1, s.len()), &Device::Cpu).unwrap();
    probabilities(r.policy.as_ref(), &obs).remove(0)
}

/// Expectations of the parsed file, and π from them with the header's w and β.
fn simulate(text: &str) -> (Vec<f64>, Vec<f64>) {
    let c = qasm::parse(text).unwrap().circuit().unwrap();
    let mut h = vec![0.0; c.num_outputs()];
    batch::forward(&c, &[], &[], 1, &mut h).unwrap();
    let head = header(text);
    let (w, beta) = (&head["readout_w"], head["beta"].as_f64().unwrap());
    let w: Vec<Vec<f64>> = w.as_array().unwrap().iter().map(floats).collect();
    let v: Vec<f64> = (0..w[0].len())
        .map(|a| h.iter().zip(&w).map(|(hk, wk)| hk * wk[a]).sum())
        .collect();
    let z: f64 = v.iter().map(|x| (beta * x).exp()).sum();
    let p = v.iter().map(|x| (beta * x).exp() / z).collect();
    (h, p)
}

fn close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() < 1e-12, "{what}: {a:?} vs {b:?}");
    }
}

#[test]
fn exported_policy_simulates_to_the_runs_probabilities() {
    let dir = tempfile::tempdir().unwrap();
    let run_s = cartpole_run(dir.path(), &[]);
    let run = std::path::PathBuf::from(&run_s);
    let s = [0.03, -0.4, 0.05, 0.7];
    let text = ok(&[
        "policy",
        "qasm",
        "--run",
        &run_s,
        "--obs",
        "0.03,-0.4,0.05,0.7",
    ]);
    let (h, p) = simulate(&text);
    let head = header(&text);
    close(&h, &floats(&head["expectations"]), "expectations vs header");
    close(
        &p,
        &floats(&head["probabilities"]),
        "probabilities vs header",
    );
    close(
        &p,
        &run_probabilities(&run, &s),
        "probabilities vs the run's policy",
    );
    assert_eq!(floats(&head["observation"]), s);

    // --batch: one file per row, each the same as its --obs export.
    let csv = dir.path().join("obs.csv");
    std::fs::write(
        &csv,
        "x,v,theta,omega\n0.03,-0.4,0.05,0.7\n\n-1,0,0.2,-2.5\n",
    )
    .unwrap();
    let out = dir.path().join("qasm");
    let (csv_s, out_s) = (csv.display().to_string(), out.display().to_string());
    ok(&[
        "policy", "qasm", "--run", &run_s, "--batch", &csv_s, "--out", &out_s,
    ]);
    let first = std::fs::read_to_string(out.join("row_0000.qasm")).unwrap();
    assert_eq!(first, text);
    let second = std::fs::read_to_string(out.join("row_0001.qasm")).unwrap();
    close(
        &simulate(&second).1,
        &run_probabilities(&run, &[-1.0, 0.0, 0.2, -2.5]),
        "row 2",
    );
    assert!(!out.join("row_0002.qasm").exists());
}

fn one_line_error(args: &[&str], wanted: &str) {
    let o = qgail(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(wanted), "{err}");
}

#[test]
fn mlp_runs_and_bad_observations_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let mlp = tiny_run("configs/cartpole_gail.toml", "CartPole-v1", dir.path(), &[]);
    let mlp = mlp.display().to_string();
    one_line_error(
        &["policy", "qasm", "--run", &mlp, "--obs", "0,0,0,0"],
        "policy.kind = \"mlp\"",
    );
    one_line_error(
        &["eval", "--run", &mlp, "--noise", "depolarizing:0.1"],
        "policy.kind = \"mlp\"",
    );
    let qc_dir = tempfile::tempdir().unwrap();
    let qc = cartpole_run(qc_dir.path(), &[]);
    one_line_error(
        &["policy", "qasm", "--run", &qc, "--obs", "1,2"],
        "--obs: 2 entries, the policy reads 4",
    );
    one_line_error(
        &["policy", "qasm", "--run", &qc, "--obs", "1,x,0,0"],
        "--obs: entry 2 `x`",
    );
    one_line_error(
        &["policy", "qasm", "--run", &qc, "--obs", "1,NaN,0,0"],
        "not a finite number",
    );
}

#[test]
fn the_header_names_the_policy_exported_the_selected_one_or_the_last() {
    let dir = tempfile::tempdir().unwrap();
    let run = tiny_run(
        "configs/cartpole_qgail.toml",
        "CartPole-v1",
        dir.path(),
        &["iterations=3", "eval_every=1", "select=\"expert-states\""],
    );
    let trained = TrainedRun::open(&run).unwrap();
    let sel = trained.selected.expect("the run reports a selected policy");
    let run_s = run.display().to_string();
    let text = ok(&["policy", "qasm", "--run", &run_s, "--obs", "0,0,0,0"]);
    let title = header(&text)["qgail_policy"].as_str().unwrap().to_string();
    assert!(
        title.ends_with(&format!(
            "(selected policy of iteration {}, 3 iterations trained)",
            sel.iteration
        )),
        "{title}"
    );
    // And the exported circuit is that policy: its probabilities are the run's.
    let s = [0.0, 0.0, 0.0, 0.0];
    let (_, p) = simulate(&text);
    close(&p, &run_probabilities(&run, &s), "selected policy");

    let dir = tempfile::tempdir().unwrap();
    let last = cartpole_run(dir.path(), &["select=\"last\""]);
    let text = ok(&["policy", "qasm", "--run", &last, "--obs", "0,0,0,0"]);
    let title = header(&text)["qgail_policy"].as_str().unwrap().to_string();
    assert!(
        title.ends_with("(last checkpoint, at iteration 2)"),
        "{title}"
    );
}
