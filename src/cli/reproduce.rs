//! `qgail reproduce` (the paper's figures and claims) and `qgail params` (figure 5's table).

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use super::progress::{bar, reporter};
use crate::reproduce::plan::{Figure, PlanOptions};
use crate::reproduce::{plan_lines, run as run_study, Options};

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// What to regenerate: fig3, fig4, fig5, claims (results.md) or all.
    #[arg(value_enum)]
    pub figure: Figure,
    /// Seeds: a range `100..109` (inclusive) or a list `100,101`. The reporting seeds are
    /// 100–109; 0–4 are the tuning seeds.
    #[arg(long, default_value = "100..109", value_parser = parse_seeds)]
    pub seeds: std::vec::Vec<u64>,
    /// A short version (a tenth of every budget, two seeds unless --seeds is given, L ∈ {1, 2}
    /// in the sweeps) that finishes in minutes; every figure says "QUICK".
    #[arg(long)]
    pub quick: bool,
    /// Training processes at once.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// The study's folder (runs/, logs/, figures/, results.md).
    #[arg(long, default_value = "study")]
    pub out: PathBuf,
    /// Print every job as one shell command line (and the estimated cost), run nothing.
    #[arg(long)]
    pub plan: bool,
    /// Draw the figures from run folders made elsewhere (each holding runs/<job id>).
    #[arg(long, value_name = "DIR", num_args = 1..)]
    pub collect: Vec<PathBuf>,
    /// The folder of the presets.
    #[arg(long, default_value = "configs")]
    pub configs: PathBuf,
    /// Give every job this many iterations (a smoke test of the pipeline).
    #[arg(long, hide = true)]
    pub iterations: Option<usize>,
}

/// `100..109` or `100,101,105`.
fn parse_seeds(s: &str) -> std::result::Result<Vec<u64>, String> {
    let bad = || format!("--seeds `{s}`: expected A..B (inclusive) or a comma-separated list");
    let v: Vec<u64> = if let Some((a, b)) = s.split_once("..") {
        let (a, b): (u64, u64) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        if b < a || b - a >= 1000 {
            return Err(format!(
                "--seeds `{s}`: the range must run upwards over at most 1000 seeds"
            ));
        }
        (a..=b).collect()
    } else {
        s.split(',')
            .map(|x| x.trim().parse().map_err(|_| bad()))
            .collect::<Result<_, _>>()?
    };
    if v.is_empty() {
        return Err(bad());
    }
    Ok(v)
}

pub fn run(args: ReproduceArgs, command: String) -> Result<()> {
    if args.jobs == 0 || args.jobs > 256 {
        bail!("--jobs must be in 1..=256, got {}", args.jobs);
    }
    let mut seeds = args.seeds.clone();
    if args.quick && !command.contains("--seeds") {
        seeds.truncate(2);
    }
    let opts = Options {
        figure: args.figure,
        plan: PlanOptions {
            configs: args.configs.clone(),
            seeds,
            quick: args.quick,
            iterations: args.iterations,
        },
        out: args.out.clone(),
        jobs: args.jobs,
        collect: args.collect.clone(),
        exe: std::env::current_exe()?,
        command,
    };
    if args.plan {
        let (jobs, lines) = plan_lines(&opts)?;
        for l in &lines {
            println!("{l}");
        }
        let est = crate::reproduce::plan::estimate_seconds(&jobs, &opts.plan.configs)?;
        eprintln!(
            "{} jobs; estimated {:.1} CPU hours on this machine ({:.1} h of wall time with --jobs {})",
            jobs.len(),
            est / 3600.0,
            est / 3600.0 / opts.jobs as f64,
            opts.jobs
        );
        return Ok(());
    }
    let bar = bar(false, 0, "jobs", "reproduce");
    let r = run_study(&opts, &mut reporter(&bar))?;
    bar.finish_and_clear();
    println!(
        "{} jobs trained ({:.0} s of job time), {} reused, {} missing; {:.0} s wall",
        r.trained,
        r.job_seconds,
        r.reused,
        r.missing.len(),
        r.wall_seconds
    );
    for p in &r.written {
        println!("  {}", p.display());
    }
    Ok(())
}

/// Figure 5's table.
#[derive(Debug, Args)]
pub struct ParamsArgs {
    /// The folder of the presets.
    #[arg(long, default_value = "configs")]
    pub configs: PathBuf,
}

pub fn params(args: ParamsArgs) -> Result<()> {
    println!(
        "{:<18} {:>4} {:>14} {:>14} {:>22}",
        "task", "obs", "QGAIL L=3 CZ", "QGAIL L=3 ZZ", "GAIL 1 hidden layer"
    );
    for (env, obs, cz, zz, gail) in crate::reproduce::figures::param_table(&args.configs)? {
        println!("{env:<18} {obs:>4} {cz:>14} {zz:>14} {gail:>22}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse_as_ranges_or_lists() {
        assert_eq!(parse_seeds("100..103").unwrap(), vec![100, 101, 102, 103]);
        assert_eq!(parse_seeds("0,4").unwrap(), vec![0, 4]);
        assert!(parse_seeds("5..1").unwrap_err().contains("upwards"));
        assert!(parse_seeds("x").unwrap_err().contains("--seeds `x`"));
    }
}
