//! Running a plan on a Slurm cluster as one job array: one array task per job whose run
//! directory is not finished, each running that job's `qgail train … --run-dir DIR` line
//! (the same line the local executor runs, so an interrupted run resumes from its
//! checkpoint). The run directories must be on a file system the nodes share. After the
//! array has left the queue, each job is judged by its run directory, exactly as locally.

pub mod poll;
pub mod script;

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result};

use super::executor::{finished, last_line, Outcome};
use super::plan::Job;
use qgail_core::gail::run_dir::RunDir;
pub use script::SlurmOptions;
use script::{sh_word, ArrayFiles};

/// How the study is submitted.
#[derive(Clone, Debug)]
pub struct SlurmExecutor {
    /// The `qgail` binary the tasks run (normally this one; it must be visible on the nodes).
    pub exe: PathBuf,
    pub configs: crate::reproduce::plan::Presets,
    pub out: PathBuf,
    pub opts: SlurmOptions,
    /// Time between two `squeue` calls.
    pub poll: Duration,
}

/// A written (not yet submitted) array.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The array's files; `None` when every job is finished already.
    pub files: Option<ArrayFiles>,
    /// The jobs of the array, in task order.
    pub tasks: Vec<Job>,
    pub reused: Vec<Job>,
    /// The command line that submits it.
    pub submit: String,
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("cannot make {} absolute", p.display()))
}

impl SlurmExecutor {
    /// Write the array script and task table of the jobs of `plan` not finished yet.
    pub fn prepare(&self, plan: &[Job]) -> Result<Prepared> {
        let (reused, tasks): (Vec<Job>, Vec<Job>) = plan
            .iter()
            .cloned()
            .partition(|j| finished(&self.configs, &self.out, j));
        if tasks.is_empty() {
            return Ok(Prepared {
                files: None,
                tasks,
                reused,
                submit: String::new(),
            });
        }
        // Absolute paths: the tasks run wherever Slurm starts them.
        let (exe, configs, out) = (
            absolute(&self.exe)?,
            self.configs.absolute()?,
            absolute(&self.out)?,
        );
        let workdir = std::env::current_dir().context("no current directory")?;
        let logs = out.join("logs");
        std::fs::create_dir_all(&logs)
            .with_context(|| format!("cannot create {}", logs.display()))?;
        let files = ArrayFiles::next_free(&out.join("slurm"), tasks.len());
        let exe_s = exe.display().to_string();
        let lines: Vec<(String, String)> = tasks
            .iter()
            .map(|j| (j.id.clone(), j.command_line(&exe_s, &configs, &out)))
            .collect();
        let text = script::script(&files, &self.opts, &logs, &workdir);
        script::write(&files, &text, &script::table(&lines))?;
        let submit = std::iter::once("sbatch".to_string())
            .chain(files.sbatch_args(&self.opts).iter().map(|a| sh_word(a)))
            .collect::<Vec<_>>()
            .join(" ");
        Ok(Prepared {
            files: Some(files),
            tasks,
            reused,
            submit,
        })
    }

    /// Submit the unfinished jobs of `plan`, wait until the array has left the queue
    /// (`progress(done, total, message)` after each poll) and judge every job by its run.
    pub fn run(
        &self,
        plan: &[Job],
        progress: &mut dyn FnMut(u64, u64, &str),
    ) -> Result<Vec<(Job, Outcome)>> {
        for cmd in ["sbatch", "squeue"] {
            if !poll::on_path(cmd) {
                return Err(poll::SlurmError::Missing(cmd).into());
            }
        }
        let prep = self.prepare(plan)?;
        let mut results: Vec<(Job, Outcome)> = prep
            .reused
            .iter()
            .map(|j| (j.clone(), Outcome::Reused))
            .collect();
        let total = plan.len() as u64;
        let Some(files) = &prep.files else {
            progress(total, total, "every run finished before");
            return Ok(results);
        };
        let cwd = std::env::current_dir().context("no current directory")?;
        let job = poll::sbatch(&files.sbatch_args(&self.opts), &cwd)?;
        std::fs::write(&files.job_id, format!("{job}\n"))
            .with_context(|| format!("writing {}", files.job_id.display()))?;
        let reused = results.len() as u64;
        progress(reused, total, &format!("submitted job {job}"));
        loop {
            let states = poll::queued(job)?;
            let left = states.len().min(files.tasks);
            let msg = format!("job {job}: {}", poll::describe(&states));
            progress(reused + (files.tasks - left) as u64, total, &msg);
            if states.is_empty() {
                break;
            }
            std::thread::sleep(self.poll);
        }
        let logs = self.out.join("logs");
        for (i, j) in prep.tasks.iter().enumerate() {
            let outcome = if finished(&self.configs, &self.out, j) {
                let run = RunDir::at(self.out.join("runs").join(&j.id));
                Outcome::Trained(run.read_summary().map_or(0.0, |s| s.wall_seconds))
            } else {
                let log = logs.join(format!("{}.log", j.id));
                let why = if log.is_file() {
                    last_line(&log)
                } else {
                    format!("array task {i} never started its job")
                };
                Outcome::Failed(format!(
                    "not finished ({why}; Slurm's log: {})",
                    logs.join(format!("slurm-{job}_{i}.out")).display()
                ))
            };
            results.push((j.clone(), outcome));
        }
        Ok(results)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expert_jobs_go_into_the_array_unless_recorded() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("st");
        let plan = crate::reproduce::experts::jobs(&[0], true);
        let done = out.join("runs").join(&plan[0].id);
        std::fs::create_dir_all(&done).unwrap();
        std::fs::write(done.join("expert.json"), "{}").unwrap();
        let ex = SlurmExecutor {
            exe: "qgail".into(),
            configs: crate::reproduce::plan::Presets::BuiltIn,
            out: out.clone(),
            opts: SlurmOptions::default(),
            poll: Duration::from_secs(1),
        };
        let prep = ex.prepare(&plan).unwrap();
        assert_eq!(prep.reused.len(), 1);
        assert_eq!(prep.tasks.len(), plan.len() - 1);
        let mut text = String::new();
        for e in std::fs::read_dir(out.join("slurm")).unwrap().flatten() {
            text.push_str(&std::fs::read_to_string(e.path()).unwrap_or_default());
        }
        assert!(text.contains(" expert --env "), "{text}");
    }
}
