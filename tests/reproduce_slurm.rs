//! `qgail reproduce --executor slurm` on a real cluster (`bash scripts/slurm-local.sh start`
//! makes a one-node one on this machine; `.ci/run` does so). A quick figure 4 (the six
//! sensor jobs of one seed: four presets and the two dephasing presets without their warm
//! start, which the convergence claim reads; 12 iterations each, so each run writes a
//! checkpoint at iteration 10 before it ends) is made by the local executor and through
//! Slurm; while the array runs, one task is killed with `scancel` after its checkpoint. Then:
//! - every other array task ran, and the killed job is the one unfinished run;
//! - the same command again submits an array of that one job, which resumes from its
//!   checkpoint (the rows before the checkpoint, wall times included, are kept) and finishes;
//! - the figure (PNG bytes), every run's metrics (wall-time columns aside) and summary
//!   (timings aside) equal the local executor's.
//!
//! Skipped, with the reason printed, where `sinfo` is not on PATH. Where it is, a cluster that
//! does not answer is a failure, not a skip.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

mod reproduce_common;

const EXE: &str = env!("CARGO_BIN_EXE_qgail");
const JOBS: [&str; 8] = [
    "sensor_dephasing_gail__paper__s100",
    "sensor_dephasing_gail__preset__s100",
    "sensor_dephasing_qgail__T5-L1-fixed__s100",
    "sensor_dephasing_qgail__preset__s100",
    "sensor_emission_gail__paper__s100",
    "sensor_emission_gail__preset__s100",
    "sensor_emission_qgail__T5-L1-fixed__s100",
    "sensor_emission_qgail__preset__s100",
];

fn on_path(name: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(name).is_file()))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `qgail reproduce fig4 --quick …` into `out`, from the repository root, with `extra` flags.
fn reproduce(out: &Path, extra: &[&str]) -> Command {
    reproduce_common::record_toy_paper_experts(&root().join("target").join("test-experts"));
    let mut c = Command::new(EXE);
    c.current_dir(root())
        .args([
            "reproduce",
            "fig4",
            "--quick",
            "--seeds",
            "100",
            "--iterations",
            "12",
        ])
        .arg("--out")
        .arg(out)
        .arg("--configs")
        .arg(root().join("configs"))
        .args(extra)
        .env("RAYON_NUM_THREADS", "1")
        // The sensor experts (GRAPE) are recorded once into the build folder, not the user's
        // cache; sbatch exports the environment to the array tasks.
        .env("QGAIL_EXPERTS", root().join("target").join("test-experts"));
    c
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn run_of(out: &Path, id: &str) -> PathBuf {
    out.join("runs").join(id)
}

/// metrics.csv without its wall-time columns (`*_s`).
fn metrics_without_timings(run: &Path) -> Vec<Vec<String>> {
    let t = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = t.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..names.len())
        .filter(|&i| !names[i].ends_with("_s"))
        .collect();
    std::iter::once(t.lines().next().unwrap())
        .chain(lines)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| f[i].to_string()).collect()
        })
        .collect()
}

/// summary.json without its timings.
fn summary_without_timings(run: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(run.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&t).unwrap();
    let m = v.as_object_mut().unwrap();
    m.retain(|k, _| !k.contains("seconds"));
    v
}

/// Poll the array of the first submission under `out` and `scancel` the first task seen
/// with a checkpoint and no summary; returns its job id once the submitting process ends.
fn kill_one_after_its_checkpoint(out: &Path, child: &mut std::process::Child) -> Option<String> {
    let slurm = out.join("slurm");
    let mut victim = None;
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(
            t0.elapsed() < Duration::from_secs(600),
            "the array never ended"
        );
        if victim.is_none() {
            let (Ok(table), Ok(job)) = (
                std::fs::read_to_string(slurm.join("array-0.tsv")),
                std::fs::read_to_string(slurm.join("array-0.jobid")),
            ) else {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            };
            for (i, line) in table.lines().enumerate() {
                let id = line.split('\t').next().unwrap();
                let run = run_of(out, id);
                if run.join("checkpoint.safetensors").is_file()
                    && !run.join("summary.json").is_file()
                {
                    let task = format!("{}_{i}", job.trim());
                    let s = Command::new("scancel").arg(&task).output().unwrap();
                    assert!(s.status.success(), "scancel {task}: {}", text(&s));
                    victim = Some(id.to_string());
                    break;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    victim
}

#[test]
fn a_quick_figure_through_slurm_equals_the_local_one_and_a_killed_task_resumes() {
    if !on_path("sinfo") {
        eprintln!(
            "SKIPPED reproduce_slurm: `sinfo` is not on PATH (no Slurm here; \
             `bash scripts/slurm-local.sh start` makes a one-node cluster)"
        );
        return;
    }
    let sinfo = Command::new("sinfo").arg("-h").output().unwrap();
    assert!(
        sinfo.status.success(),
        "sinfo is installed but the cluster does not answer (bash scripts/slurm-local.sh start): {}",
        text(&sinfo)
    );
    let tmp = tempfile::tempdir().unwrap();
    let (local, slurm) = (tmp.path().join("local"), tmp.path().join("slurm"));

    let t0 = Instant::now();
    let o = reproduce(&local, &["--jobs", "1"]).output().unwrap();
    assert!(o.status.success(), "local: {}", text(&o));
    eprintln!("local executor: {:.1} s", t0.elapsed().as_secs_f64());

    // Through Slurm, one task at a time, one of them killed after its checkpoint.
    let t1 = Instant::now();
    let mut child = reproduce(&slurm, &["--executor", "slurm", "--array-parallelism", "1"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let victim = kill_one_after_its_checkpoint(&slurm, &mut child);
    let o = child.wait_with_output().unwrap();
    let victim = victim.expect("no task was caught between its checkpoint and its end");
    // A failed job is a failure at run time: exit 1.
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains(&victim),
        "the failure names the job: {}",
        text(&o)
    );
    let table = std::fs::read_to_string(slurm.join("slurm/array-0.tsv")).unwrap();
    assert_eq!(
        table.lines().count(),
        JOBS.len(),
        "one array task per job: {table}"
    );
    for id in JOBS {
        let run = run_of(&slurm, id);
        assert!(
            slurm.join("logs").join(format!("{id}.log")).is_file(),
            "{id} ran"
        );
        assert_eq!(run.join("summary.json").is_file(), id != victim, "{id}");
    }
    let killed = run_of(&slurm, &victim);
    assert!(killed.join("checkpoint.safetensors").is_file());
    let before = std::fs::read_to_string(killed.join("metrics.csv")).unwrap();
    let kept: Vec<&str> = before.lines().take(11).collect(); // header + iterations 1–10

    // The same command again: only the killed job is submitted, and it resumes.
    let o = reproduce(&slurm, &["--executor", "slurm", "--array-parallelism", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "second invocation: {}", text(&o));
    assert!(
        text(&o).contains("1 jobs trained")
            && text(&o).contains(&format!("{} reused", JOBS.len() - 1)),
        "{}",
        text(&o)
    );
    let table = std::fs::read_to_string(slurm.join("slurm/array-1.tsv")).unwrap();
    assert_eq!(table.lines().count(), 1, "{table}");
    assert!(table.starts_with(&format!("{victim}\t")), "{table}");
    let after = std::fs::read_to_string(killed.join("metrics.csv")).unwrap();
    assert_eq!(
        after.lines().take(11).collect::<Vec<_>>(),
        kept,
        "resumed: the rows up to the checkpoint (wall times included) are the killed run's"
    );
    eprintln!(
        "slurm executor, both invocations: {:.1} s",
        t1.elapsed().as_secs_f64()
    );

    // Bit for bit the local executor's figure and runs.
    let png = |d: &Path| std::fs::read(d.join("figures/fig4.png")).unwrap();
    assert!(png(&local) == png(&slurm), "fig4.png differs");
    for id in JOBS {
        let (a, b) = (run_of(&local, id), run_of(&slurm, id));
        assert_eq!(
            metrics_without_timings(&a),
            metrics_without_timings(&b),
            "{id}"
        );
        assert_eq!(
            summary_without_timings(&a),
            summary_without_timings(&b),
            "{id}"
        );
    }
}

#[test]
fn a_dry_run_writes_the_array_and_submits_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let o = reproduce(
        &out,
        &[
            "--executor",
            "slurm",
            "--dry-run",
            "--partition",
            "debug",
            "--time",
            "00:30:00",
            "--cpus-per-task",
            "2",
            "--array-parallelism",
            "3",
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let script = std::fs::read_to_string(out.join("slurm/array-0.sh")).unwrap();
    for line in [
        "#SBATCH --partition=debug",
        "#SBATCH --time=00:30:00",
        "#SBATCH --cpus-per-task=2",
    ] {
        assert!(script.contains(line), "{line} in {script}");
    }
    let table = std::fs::read_to_string(out.join("slurm/array-0.tsv")).unwrap();
    let ids: Vec<&str> = table
        .lines()
        .map(|l| l.split('\t').next().unwrap())
        .collect();
    assert_eq!(ids, JOBS);
    assert!(table.lines().all(|l| l.contains(" train --config ")));
    let array = format!("--array=0-{}%3", JOBS.len() - 1);
    assert!(text(&o).contains(&array), "{}", text(&o));
    assert!(
        !out.join("slurm/array-0.jobid").exists(),
        "nothing submitted"
    );
    assert!(!out.join("runs").exists(), "nothing trained");
}

#[test]
fn malformed_slurm_flags_and_a_missing_sbatch_are_one_line_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    for (flags, says) in [
        (&["--executor", "slurm", "--time", "2h"][..], "--time `2h`"),
        (
            &["--executor", "slurm", "--partition", "a b"][..],
            "--partition `a b`",
        ),
        (
            &["--executor", "slurm", "--cpus-per-task", "0"][..],
            "--cpus-per-task",
        ),
        (&["--time", "01:00:00"][..], "--time needs --executor slurm"),
    ] {
        let o = reproduce(&out, flags).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", text(&o));
        assert!(text(&o).contains(says), "{flags:?}: {}", text(&o));
    }
    // No Slurm on PATH: an empty PATH (the binary is called by its full path).
    let o = reproduce(&out, &["--executor", "slurm"])
        .env("PATH", tmp.path())
        .output()
        .unwrap();
    // Slurm missing from this machine is a failure at run time: exit 1.
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("`sbatch` is not on PATH"), "{err}");
    assert!(!out.join("runs").exists(), "nothing trained");
}
