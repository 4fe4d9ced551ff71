//! Running a plan on this machine: a pool of `jobs` child processes, each one `qgail train`
//! line of the plan. A job whose run directory holds a finished summary is not started
//! again; an interrupted one resumes from its checkpoint (`train --run-dir`), so the study
//! can be killed and re-run at any time. Each child's output goes to `logs/<id>.log`.
//! [`finished`] and [`Outcome`] are shared with the Slurm executor (`super::slurm`).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use super::plan::Job;
use crate::gail::run_dir::{RunDir, SUMMARY};

/// How the local pool runs.
#[derive(Clone, Debug)]
pub struct LocalExecutor {
    /// The `qgail` binary the children run (normally this one).
    pub exe: PathBuf,
    pub configs: PathBuf,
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

/// Whether `job`'s run directory holds a finished run.
pub fn finished(out: &Path, job: &Job) -> bool {
    let run = RunDir::at(out.join("runs").join(&job.id));
    run.file(SUMMARY).is_file() && run.read_summary().is_ok()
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
        let mut queue: Vec<Job> = Vec::new();
        for job in plan {
            if finished(&self.out, job) {
                results.push((job.clone(), Outcome::Reused));
            } else {
                queue.push(job.clone());
            }
        }
        queue.reverse();
        let total = plan.len() as u64;
        let mut running: Vec<(Job, Child, Instant)> = Vec::new();
        progress(results.len() as u64, total, "starting");
        while !queue.is_empty() || !running.is_empty() {
            while running.len() < self.jobs.max(1) {
                let Some(job) = queue.pop() else { break };
                let child = self.spawn(&job)?;
                running.push((job, child, Instant::now()));
            }
            let mut i = 0;
            while i < running.len() {
                match running[i].1.try_wait()? {
                    None => i += 1,
                    Some(status) => {
                        let (job, _, t0) = running.swap_remove(i);
                        let log = self.out.join("logs").join(format!("{}.log", job.id));
                        let outcome = if status.success() && finished(&self.out, &job) {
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
