//! One job of a study: a training, a fine-tuning of another job's run, or an expert, and the
//! `qgail` command line that runs it.

use std::path::{Path, PathBuf};

use super::presets::Presets;
use super::variant::Variant;

/// One training run.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Job {
    pub id: String,
    pub variant: Variant,
    pub seed: u64,
    /// What the job runs.
    pub kind: JobKind,
}

/// What a job runs: a training from its variant, a fine-tuning of another job's run, or
/// an expert (for these two the variant only names the preset, or the expert's cell).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum JobKind {
    /// `qgail train` of the variant.
    Train,
    /// `qgail finetune` of another job's run.
    Finetune(FinetuneOf),
    /// `qgail expert` ([`super::experts`]).
    Expert(ExpertJob),
}

impl Job {
    /// The fine-tuning this job runs, if it is one.
    pub fn finetune(&self) -> Option<&FinetuneOf> {
        match &self.kind {
            JobKind::Finetune(f) => Some(f),
            _ => None,
        }
    }
}

/// A job that fine-tunes the run of job `parent` (in the same study) on a noisy device.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct FinetuneOf {
    /// The parent job's id.
    pub parent: String,
    /// The noise model (text form).
    pub noise: String,
    pub iterations: usize,
    /// `--set` overrides of the fine-tuned config.
    pub sets: Vec<String>,
}

impl FinetuneOf {
    /// The library's request for this fine-tuning in the study folder `out` (exact
    /// density-matrix gradient, no shots).
    pub fn request(&self, out: &Path, id: &str) -> qgail_core::gail::finetune::FinetuneRequest {
        let mut req = qgail_core::gail::finetune::FinetuneRequest::new(
            out.join("runs").join(&self.parent),
            &self.noise,
        );
        req.iterations = self.iterations;
        req.out = Some(out.join("runs").join(id));
        req.sets = self.sets.clone();
        req
    }
}

/// What an expert job runs: `qgail expert --env … --algo … [--set …]`, its seed the job's.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ExpertJob {
    pub env: String,
    pub algo: String,
    /// `--set` overrides (the cell's, then a quick job's budget).
    pub sets: Vec<String>,
    /// `--env-set` reward options (the cell's).
    pub env_set: Vec<String>,
}

/// The demonstrations file of job `id` in the study folder `out`.
pub fn npz(out: &Path, id: &str) -> PathBuf {
    out.join("runs").join(id).join("expert.npz")
}

impl ExpertJob {
    /// The `qgail expert` arguments of job `id` on `seed` in the study folder `out`.
    pub fn args(&self, out: &Path, id: &str, seed: u64) -> Vec<String> {
        let mut a: Vec<String> = vec![
            "expert".into(),
            "--env".into(),
            self.env.clone(),
            "--algo".into(),
            self.algo.clone(),
            "--seed".into(),
            seed.to_string(),
            "--out".into(),
            npz(out, id).display().to_string(),
        ];
        for s in &self.sets {
            a.extend(["--set".to_string(), s.clone()]);
        }
        for s in &self.env_set {
            a.extend(["--env-set".to_string(), s.clone()]);
        }
        a.push("--quiet".into());
        a
    }
}

impl Job {
    /// The `qgail train` arguments of this job, training into `runs/<id>` under `out`
    /// (`qgail finetune` for a fine-tuning, `qgail train --resume` once its directory
    /// holds an interrupted one; `qgail expert` for an expert).
    pub fn args(&self, configs: &Presets, out: &Path) -> Vec<String> {
        let dir = out.join("runs").join(&self.id);
        if let JobKind::Expert(e) = &self.kind {
            return e.args(out, &self.id, self.seed);
        }
        if let Some(f) = self.finetune() {
            if dir.join(qgail_core::gail::run_dir::CONFIG).is_file() {
                let resume = ["train", "--resume", &dir.display().to_string(), "--quiet"];
                return resume.iter().map(|s| s.to_string()).collect();
            }
            let mut a: Vec<String> = [
                "finetune",
                "--run",
                &out.join("runs").join(&f.parent).display().to_string(),
                "--noise",
                &f.noise,
                "--iterations",
                &f.iterations.to_string(),
                "--out",
                &dir.display().to_string(),
                "--quiet",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            for s in &f.sets {
                a.extend(["--set".to_string(), s.clone()]);
            }
            return a;
        }
        let mut a = vec![
            "train".to_string(),
            "--config".into(),
            configs.config_arg(&self.variant.preset),
            "--seed".into(),
            self.seed.to_string(),
            "--run-dir".into(),
            out.join("runs").join(&self.id).display().to_string(),
            "--quiet".into(),
        ];
        for s in &self.variant.sets {
            a.push("--set".into());
            a.push(s.clone());
        }
        a
    }

    /// The job as one shell command line.
    pub fn command_line(&self, exe: &str, configs: &Presets, out: &Path) -> String {
        let quote = |s: &str| {
            if s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_./=:".contains(c))
            {
                s.to_string()
            } else {
                format!("'{}'", s.replace('\'', "'\\''"))
            }
        };
        let mut line = quote(exe);
        for a in self.args(configs, out) {
            line.push(' ');
            line.push_str(&quote(&a));
        }
        line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finetuning_resumes_once_its_folder_holds_a_config_and_lines_quote() {
        let out = tempfile::tempdir().unwrap();
        let job = Job {
            id: "cartpole_qgail__ft__s0".into(),
            variant: Variant {
                preset: "cartpole_qgail".into(),
                name: "ft".into(),
                sets: Vec::new(),
            },
            seed: 0,
            kind: JobKind::Finetune(FinetuneOf {
                parent: "cartpole_qgail__preset__s0".into(),
                noise: "depolarizing:0.1".into(),
                iterations: 5,
                sets: vec!["policy.shots=100".into()],
            }),
        };
        let args = job.args(&Presets::BuiltIn, out.path());
        assert_eq!(args[0], "finetune");
        assert!(args.ends_with(&["--set".into(), "policy.shots=100".into()]));
        let dir = out.path().join("runs").join(&job.id);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(qgail_core::gail::run_dir::CONFIG), "").unwrap();
        let resumed = job.args(&Presets::BuiltIn, out.path());
        assert_eq!(resumed[..2], ["train".to_string(), "--resume".into()]);
        let line = job.command_line("it's", &Presets::BuiltIn, out.path());
        assert!(line.starts_with("'it'\\''s' train --resume "), "{line}");
    }
}
