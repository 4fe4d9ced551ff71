//! `qgail reproduce transfer` end to end at a toy budget: one cell (CartPole, p = 0.1, one
//! shot budget, seed 0), a 2-iteration parent, one fine-tuning iteration. It writes the
//! table, the CSV and the figure; the fine-tuned run records its parent; the run from
//! scratch stops at the first iteration whose device executions reach those of (a)'s
//! evaluation and (b)'s fine-tuning; a second invocation reuses everything and `--collect`
//! redraws the same table. The experts cache is `target/test-experts` (shared by the tests).

use std::path::{Path, PathBuf};
use std::process::Output;

fn experts() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("test-experts")
}

fn qgail(cwd: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_qgail"))
        .current_dir(cwd)
        .args(args)
        .env("RAYON_NUM_THREADS", "1")
        .env("QGAIL_EXPERTS", experts())
        .output()
        .unwrap()
}

const CELL: [&str; 19] = [
    "reproduce",
    "transfer",
    "--out",
    "st",
    "--presets",
    "cartpole_qgail",
    "--strengths",
    "0.1",
    "--shots",
    "100",
    "--seeds",
    "0",
    "--finetune-iterations",
    "1",
    "--episodes",
    "2",
    "--parent-iterations",
    "2",
    "--scratch-iterations=4",
];

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The device executions of a run's `metrics.csv` rows (training, shortcut, periodic
/// evaluations), cumulative.
fn device_circuits(run: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let cols = [
        col("q_train_circuits"),
        col("q_train_shortcut_circuits"),
        col("q_eval_circuits"),
    ];
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            cols.iter()
                .map(|&c| v[c].parse::<f64>().unwrap() as u64)
                .sum()
        })
        .collect()
}

#[test]
fn one_cell_trains_fine_tunes_stops_at_the_budget_and_collects() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path();
    let o = qgail(cwd, &CELL);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(out.contains("3 jobs trained"), "{out}");
    let st = cwd.join("st");
    for f in ["transfer.md", "transfer.csv", "figures/transfer.png"] {
        assert!(st.join(f).is_file(), "{f}");
    }
    let png = std::fs::read(st.join("figures/transfer.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    // (b) records its parent.
    let runs = st.join("runs");
    let b = runs.join("cartpole_qgail__finetune-p0.1-K1__s0");
    let parent = json(&b.join("parent.json"));
    let want = std::fs::canonicalize(runs.join("cartpole_qgail__preset__s0")).unwrap();
    assert_eq!(parent["run"], want.display().to_string());
    assert_eq!(json(&b.join("summary.json"))["parent"], parent);

    // (c)'s budget is (a)'s evaluation and (b)'s fine-tuning, and it stops where it reaches it.
    let a = json(&st.join("evals/transferred__cartpole_qgail__p0.1__S100__K1__s0.json"));
    let fine = *device_circuits(&b).last().unwrap();
    let budget = a["circuits"].as_u64().unwrap() + fine;
    let c = runs.join("cartpole_qgail__scratch-p0.1-K1__s0");
    let cfg = std::fs::read_to_string(c.join("config.toml")).unwrap();
    assert!(
        cfg.contains(&format!("budget_circuits = {budget}")),
        "{cfg}"
    );
    let spent = device_circuits(&c);
    let last = *spent.last().unwrap();
    let summary = json(&c.join("summary.json"));
    if summary["stopped_at_budget"] == true {
        assert!(last >= budget, "{spent:?} against {budget}");
    } else {
        assert_eq!(spent.len(), 4, "without the stop it runs its 4 iterations");
    }
    if spent.len() > 1 {
        assert!(
            spent[spent.len() - 2] < budget,
            "{spent:?} against {budget}"
        );
    }

    // The table holds the three arms with their shot counts.
    let md = std::fs::read_to_string(st.join("transfer.md")).unwrap();
    for arm in ["transferred", "fine-tuned", "from scratch"] {
        assert!(
            md.contains(&format!("| cartpole_qgail | 0.1 | 100 | {arm} |")),
            "{md}"
        );
    }

    // Everything is reused; `--collect` redraws the same table.
    let o = qgail(cwd, &CELL);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(out.contains("0 jobs trained"), "{out}");
    std::fs::remove_file(st.join("transfer.md")).unwrap();
    let mut collect: Vec<&str> = CELL.to_vec();
    collect.extend(["--collect", "st"]);
    let o = qgail(cwd, &collect);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(st.join("transfer.md")).unwrap(), md);

    // The reporting seeds are refused with one line naming the flag.
    let mut bad: Vec<&str> = CELL.to_vec();
    bad[11] = "100";
    let o = qgail(cwd, &bad);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--seeds: 100 is a reporting seed"), "{err}");
}
