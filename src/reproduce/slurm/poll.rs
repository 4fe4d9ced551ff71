//! Talking to Slurm's commands: `sbatch` to submit, `squeue` to see which array tasks are
//! still queued or running. No accounting database is needed: a task that has left the
//! queue is judged by its run directory (finished or not), not by Slurm's exit state.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use thiserror::Error;

/// What can go wrong with the Slurm commands, each with what to do about it.
#[derive(Debug, Error)]
pub enum SlurmError {
    #[error("`{0}` is not on PATH: --executor slurm needs Slurm's client commands (or use --dry-run, or --executor local)")]
    Missing(&'static str),
    #[error("sbatch failed ({status}): {stderr}")]
    Sbatch { status: String, stderr: String },
    #[error("sbatch printed `{0}`, not a job id")]
    JobId(String),
    #[error("squeue failed ({status}): {stderr}")]
    Squeue { status: String, stderr: String },
    #[error("cannot run {cmd}: {source}")]
    Spawn {
        cmd: &'static str,
        source: std::io::Error,
    },
}

/// Whether `name` is an executable file in one of `PATH`'s folders.
pub fn on_path(name: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|p| {
        std::env::split_paths(&p).any(|d| {
            let f = d.join(name);
            f.is_file()
                && std::fs::metadata(&f).is_ok_and(|m| {
                    #[cfg(unix)]
                    {
                        use std::os::unix::fs::PermissionsExt;
                        m.permissions().mode() & 0o111 != 0
                    }
                    #[cfg(not(unix))]
                    {
                        let _ = m;
                        true
                    }
                })
        })
    })
}

/// The job id in `sbatch --parsable`'s output (`ID` or `ID;CLUSTER`).
pub fn parse_job_id(out: &str) -> Result<u64, SlurmError> {
    let first = out.trim().split(';').next().unwrap_or("");
    first
        .parse()
        .map_err(|_| SlurmError::JobId(out.trim().to_string()))
}

fn one_line(bytes: &[u8]) -> String {
    let s = String::from_utf8_lossy(bytes);
    let lines: Vec<&str> = s.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    if lines.is_empty() {
        "(no output)".into()
    } else {
        lines.join(" / ")
    }
}

/// Submit: `sbatch ARGS`, returning the job id.
pub fn sbatch(args: &[String], cwd: &Path) -> Result<u64, SlurmError> {
    if !on_path("sbatch") {
        return Err(SlurmError::Missing("sbatch"));
    }
    let out = Command::new("sbatch")
        .args(args)
        .current_dir(cwd)
        .output()
        .map_err(|source| SlurmError::Spawn {
            cmd: "sbatch",
            source,
        })?;
    if !out.status.success() {
        return Err(SlurmError::Sbatch {
            status: out.status.to_string(),
            stderr: one_line(&out.stderr),
        });
    }
    parse_job_id(&String::from_utf8_lossy(&out.stdout))
}

/// The states of array `job`'s tasks still known to `squeue`, by task index. A task absent
/// from the map has left the queue (finished, failed, cancelled or timed out).
pub fn queued(job: u64) -> Result<BTreeMap<usize, String>, SlurmError> {
    let out = Command::new("squeue")
        .args(["-h", "-r", "-j", &job.to_string(), "-o", "%K %T"])
        .output()
        .map_err(|source| SlurmError::Spawn {
            cmd: "squeue",
            source,
        })?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        // The controller forgets a job some minutes after its last task ended.
        if stderr.contains("Invalid job id") {
            return Ok(BTreeMap::new());
        }
        return Err(SlurmError::Squeue {
            status: out.status.to_string(),
            stderr: one_line(&out.stderr),
        });
    }
    Ok(parse_squeue(&String::from_utf8_lossy(&out.stdout)))
}

/// `squeue -h -r -o "%K %T"` lines as task index → state (lines that do not parse, such as
/// a pending range the controller has not split yet, are expanded or skipped).
pub fn parse_squeue(text: &str) -> BTreeMap<usize, String> {
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        let (Some(idx), Some(state)) = (it.next(), it.next()) else {
            continue;
        };
        // A still-pending remainder may print as `3-7%2` or `[3-7%2]`.
        let idx = idx.trim_matches(|c| c == '[' || c == ']');
        let idx = idx.split('%').next().unwrap_or(idx);
        for part in idx.split(',') {
            match part.split_once('-') {
                Some((a, b)) => {
                    if let (Ok(a), Ok(b)) = (a.parse::<usize>(), b.parse::<usize>()) {
                        for i in a..=b {
                            out.insert(i, state.to_string());
                        }
                    }
                }
                None => {
                    if let Ok(i) = part.parse() {
                        out.insert(i, state.to_string());
                    }
                }
            }
        }
    }
    out
}

/// A one-line summary of the queue: `2 running, 5 pending`.
pub fn describe(states: &BTreeMap<usize, String>) -> String {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for s in states.values() {
        *counts.entry(s.to_lowercase()).or_default() += 1;
    }
    let parts: Vec<String> = counts.iter().map(|(s, n)| format!("{n} {s}")).collect();
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sbatch_and_squeue_output_parse() {
        assert_eq!(parse_job_id("1234\n").unwrap(), 1234);
        assert_eq!(parse_job_id("77;cluster\n").unwrap(), 77);
        assert!(matches!(
            parse_job_id("Submitted batch job 5"),
            Err(SlurmError::JobId(_))
        ));
        let q = parse_squeue("0 RUNNING\n1 RUNNING\n[2-4%2] PENDING\nN/A X\n\n");
        assert_eq!(q.len(), 5);
        assert_eq!(q[&3], "PENDING");
        assert_eq!(describe(&q), "3 pending, 2 running");
        assert_eq!(
            parse_squeue("5,7 PENDING")
                .keys()
                .copied()
                .collect::<Vec<_>>(),
            [5, 7]
        );
    }

    #[test]
    fn a_missing_command_is_not_on_path() {
        assert!(!on_path("qgail-no-such-command-anywhere"));
        assert!(on_path("sh"));
    }
}
