//! Running a plan on this machine: a pool of `jobs` child processes, each one `qgail train`
//! line of the plan. A job whose run directory holds a finished summary is not started
//! again; an interrupted one resumes from its checkpoint (`train --run-dir`), so the study
//! can be killed and re-run at any time. Each child's output goes to `logs/<id>.log`.
//! A job whose expert file is missing records it before training; while one job records an
//! expert, the jobs that need the same file wait and other jobs take the free slots, so no
//! two children train the same expert.
//! [`finished`] and [`Outcome`] are shared with the Slurm executor (`super::slurm`).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use super::plan::{Job, JobKind, Presets};
use qgail_core::gail::config::GailConfig;
use qgail_core::gail::expert::expert_path;
use qgail_core::gail::run_dir::{config_hash, read_metrics, RunDir, SUMMARY};

/// How the local pool runs.
#[derive(Clone, Debug)]
pub struct LocalExecutor {
    /// The `qgail` binary the children run (normally this one).
    pub exe: PathBuf,
    pub configs: Presets,
    pub out: PathBuf,
    /// Processes at once.
    pub jobs: usize,
}

/// What happened to a job.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Finished before this invocation.
    Reused,
    /// Trained now, in this many seconds.
    Trained(f64),
    /// The child failed; the last line of its log.
    Failed(String),
}

/// The config `job`'s training resolves to (its preset file, the variant's overrides, its
/// seed), or `None` where it does not resolve (the child then reports why).
pub fn job_config(configs: &Presets, job: &Job) -> Option<GailConfig> {
    if let JobKind::Expert(_) = job.kind {
        return None;
    }
    let mut cfg = configs.load(&job.variant.preset, &job.variant.sets).ok()?;
    cfg.seed = job.seed;
    Some(cfg)
}

/// The config `job`'s run in the study folder `out` resolves to: [`job_config`], or for a
/// fine-tuning the parent run's config under the job's device (`None` before the parent
/// has run).
pub fn job_config_in(configs: &Presets, out: &Path, job: &Job) -> Option<GailConfig> {
    let Some(f) = job.finetune() else {
        return job_config(configs, job);
    };
    let parent = RunDir::at(out.join("runs").join(&f.parent))
        .read_config()
        .ok()?;
    qgail_core::gail::finetune::finetune_config(&parent, &f.request(out, &job.id)).ok()
}

/// Whether `job`'s run directory holds a finished run of the job's config: a summary of all
/// its iterations, a `metrics.csv` row for each, and a config with the plan's hash (which
/// leaves out the expert's pinned path and the run length). A run of a changed preset, or a
/// truncated one, is not finished: its job runs again, and `train --run-dir` then refuses a
/// directory that holds another config, naming it. An expert job is finished once its
/// summary reads ([`super::experts::finished`]).
pub fn finished(configs: &Presets, out: &Path, job: &Job) -> bool {
    if let JobKind::Expert(_) = job.kind {
        return super::experts::finished(out, &job.id);
    }
    let run = RunDir::at(out.join("runs").join(&job.id));
    if !run.file(SUMMARY).is_file() {
        return false;
    }
    let (Ok(summary), Ok(old), Some(want)) = (
        run.read_summary(),
        run.read_config(),
        job_config_in(configs, out, job),
    ) else {
        return false;
    };
    let same = matches!((config_hash(&old), config_hash(&want)), (Ok(a), Ok(b)) if a == b);
    let complete =
        summary.iterations == want.iterations || want.stop_at_target || summary.stopped_at_budget;
    let rows = read_metrics(&run).map_or(0, |(_, rows)| rows.len());
    same && complete && rows == summary.iterations
}

/// The last non-empty line of a job's log (why it failed).
pub fn last_line(log: &Path) -> String {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("(no output)")
        .to_string()
}

/// The expert file `job`'s training reads (and records first when it is missing), or `None`
/// where its config does not resolve (the child then reports why) or the job records an
/// expert itself.
pub fn job_expert(configs: &Presets, job: &Job) -> Option<PathBuf> {
    expert_path(&job_config(configs, job)?, None).ok()
}

/// The position in `queue` (taken from the end) of the next job that may start: its expert
/// is on disk, or no running job is recording it (`recording`).
fn next_ready(queue: &[(Job, Option<PathBuf>)], recording: &[PathBuf]) -> Option<usize> {
    queue.iter().rposition(|(_, expert)| match expert {
        Some(p) => p.is_file() || !recording.contains(p),
        None => true,
    })
}

impl LocalExecutor {
    fn spawn(&self, job: &Job) -> Result<Child> {
        let logs = self.out.join("logs");
        std::fs::create_dir_all(&logs)
            .with_context(|| format!("cannot create {}", logs.display()))?;
        let log = std::fs::File::create(logs.join(format!("{}.log", job.id)))?;
        let mut cmd = Command::new(&self.exe);
        cmd.args(job.args(&self.configs, &self.out))
            .stdout(log.try_clone()?)
            .stderr(log)
            .stdin(Stdio::null());
        // One thread per child unless the user chose: J children share the cores.
        if std::env::var_os("RAYON_NUM_THREADS").is_none() {
            cmd.env("RAYON_NUM_THREADS", "1");
        }
        cmd.spawn()
            .with_context(|| format!("cannot start {}", self.exe.display()))
    }

    /// Run every job not finished yet; `progress(done, total, message)` after each change.
    pub fn run(
        &self,
        plan: &[Job],
        progress: &mut dyn FnMut(u64, u64, &str),
    ) -> Result<Vec<(Job, Outcome)>> {
        let mut results: Vec<(Job, Outcome)> = Vec::with_capacity(plan.len());
        let mut queue: Vec<(Job, Option<PathBuf>)> = Vec::new();
        for job in plan {
            if finished(&self.configs, &self.out, job) {
                results.push((job.clone(), Outcome::Reused));
            } else {
                queue.push((job.clone(), job_expert(&self.configs, job)));
            }
        }
        queue.reverse();
        let total = plan.len() as u64;
        // Running children, with the expert each one is recording (missing when it started).
        let mut running: Vec<(Job, Child, Instant, Option<PathBuf>)> = Vec::new();
        progress(results.len() as u64, total, "starting");
        super::signals::install();
        while !queue.is_empty() || !running.is_empty() {
            if let Some(sig) = super::signals::received() {
                // Stop the children with the same signal and wait for them: their runs keep
                // their last checkpoints, and the same command resumes them.
                for (_, child, _, _) in &running {
                    super::signals::forward(child.id(), sig);
                }
                let n = running.len();
                for (_, mut child, _, _) in running {
                    let _ = child.wait();
                }
                anyhow::bail!(
                    "stopped by signal {sig}: {n} running jobs stopped, {} finished; the same command resumes the study",
                    results.len()
                );
            }
            while running.len() < self.jobs.max(1) {
                let recording: Vec<PathBuf> = running.iter().filter_map(|r| r.3.clone()).collect();
                let Some(k) = next_ready(&queue, &recording) else {
                    break;
                };
                let (job, expert) = queue.remove(k);
                let child = self.spawn(&job)?;
                let records = expert.filter(|p| !p.is_file());
                running.push((job, child, Instant::now(), records));
            }
            let mut i = 0;
            while i < running.len() {
                match running[i].1.try_wait()? {
                    None => i += 1,
                    Some(status) => {
                        let (job, _, t0, _) = running.swap_remove(i);
                        let log = self.out.join("logs").join(format!("{}.log", job.id));
                        let outcome =
                            if status.success() && finished(&self.configs, &self.out, &job) {
                                Outcome::Trained(t0.elapsed().as_secs_f64())
                            } else {
                                Outcome::Failed(last_line(&log))
                            };
                        let msg = format!(
                            "{} {}",
                            job.id,
                            if matches!(outcome, Outcome::Failed(_)) {
                                "FAILED"
                            } else {
                                "done"
                            }
                        );
                        results.push((job, outcome));
                        progress(results.len() as u64, total, &msg);
                    }
                }
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        Ok(results)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduce::variant::Variant;

    fn job(name: &str) -> Job {
        let variant = Variant::preset(name);
        Job {
            id: variant.job_id(0),
            variant,
            seed: 0,
            kind: JobKind::Train,
        }
    }

    #[test]
    fn jobs_wait_for_an_expert_another_job_records() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("missing.npz");
        let there = dir.path().join("there.npz");
        std::fs::write(&there, b"x").unwrap();
        // Taken from the end: "b" is next, then "a".
        let queue = vec![
            (job("a"), Some(there.clone())),
            (job("b"), Some(missing.clone())),
        ];
        assert_eq!(next_ready(&queue, &[]), Some(1));
        // While a running job records `missing`, "b" waits and "a" goes first.
        assert_eq!(next_ready(&queue, std::slice::from_ref(&missing)), Some(0));
        let waiting = vec![(job("b"), Some(missing.clone()))];
        assert_eq!(next_ready(&waiting, std::slice::from_ref(&missing)), None);
        // Once the file is there, nothing waits.
        std::fs::write(&missing, b"x").unwrap();
        assert_eq!(
            next_ready(&waiting, std::slice::from_ref(&missing)),
            Some(0)
        );
        // A job whose config does not resolve starts (and reports its own error).
        assert_eq!(next_ready(&[(job("c"), None)], &[]), Some(0));
    }

    #[test]
    fn a_preset_job_names_its_cached_expert() {
        let configs = Presets::BuiltIn;
        let p = job_expert(&configs, &job("cartpole_qgail")).unwrap();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        assert!(name.starts_with("CartPole-v1__"), "{name}");
        assert!(job_expert(&configs, &job("no_such_preset")).is_none());
    }

    #[test]
    fn an_expert_job_waits_for_nothing_and_is_finished_by_its_summary() {
        let dir = tempfile::tempdir().unwrap();
        let configs = Presets::BuiltIn;
        let e = super::super::experts::jobs(&[0], true).remove(0);
        assert!(job_expert(&configs, &e).is_none());
        assert!(!finished(&configs, dir.path(), &e));
        let run = dir.path().join("runs").join(&e.id);
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(run.join("expert.json"), "{}").unwrap();
        assert!(finished(&configs, dir.path(), &e));
    }
}
