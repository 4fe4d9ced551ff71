//! `qgail reproduce` (the paper's figures and claims) and `qgail params` (figure 5's table).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::progress::{bar, reporter};
use crate::reproduce::plan::{Figure, PlanOptions, Presets};
use crate::reproduce::slurm::script::{parse_partition, parse_time};
use crate::reproduce::slurm::{SlurmExecutor, SlurmOptions};
use crate::reproduce::{plan_lines, run as run_study, Options};

/// Where the training jobs run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExecutorKind {
    /// A pool of `--jobs` processes on this machine.
    Local,
    /// One Slurm job array, submitted with `sbatch` and followed with `squeue`.
    Slurm,
}

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// What to regenerate: fig3, fig4, fig5, claims (results.md), all (the main text), one of
    /// appendix D's figures figD1 … figD5, appendix (all five and results.md), transfer, or
    /// experts (the experts themselves on the seeds, and results.md's "The experts").
    #[arg(value_enum)]
    pub figure: Figure,
    /// Seeds: a range `1000..1009` (inclusive) or a list `1000,1001`. The sealed study's
    /// reporting seeds are 1000–1009, trained once on frozen presets; tuning uses seeds 0–99
    /// only (docs/reproduce.md, "The protocol").
    #[arg(long, default_value = "1000..1009", value_parser = parse_seeds)]
    pub seeds: std::vec::Vec<u64>,
    /// Seeds of the appendix figures' own variants (figD1–figD5), as --seeds: the same ten
    /// reporting seeds by default (`--plan` prints the cost: several CPU hours, mostly the
    /// sensor's deeper circuits); the presets the appendix shares with figures 3–4 keep
    /// --seeds.
    #[arg(long, default_value = "1000..1009", value_parser = parse_seeds)]
    pub appendix_seeds: std::vec::Vec<u64>,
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
    /// Print every job as one shell command line ending in a comment with its estimated CPU
    /// seconds, and the total on stderr; run nothing.
    #[arg(long)]
    pub plan: bool,
    /// Draw the figures from run folders made elsewhere (each holding runs/<job id>).
    #[arg(long, value_name = "DIR", num_args = 1..)]
    pub collect: Vec<PathBuf>,
    /// After drawing, write the study's evidence to FILE: every run's config.toml,
    /// metrics.csv and summary.json, the GRAPE caches and what else drawing reads
    /// (references.json), in one zip archive that the same runs make byte for byte.
    #[arg(long, value_name = "FILE")]
    pub evidence: Option<PathBuf>,
    /// Draw the figures and results.md from an evidence archive (`--evidence`) alone, with
    /// no runs, checkpoints or experts cache: the same bytes as the study drew.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["collect", "plan", "dry_run"])]
    pub from_evidence: Option<PathBuf>,
    /// Read the presets from the `<preset>.toml` files of this folder instead of the
    /// compiled-in ones (which need no repository).
    #[arg(long, value_name = "DIR")]
    pub configs: Option<PathBuf>,
    /// Give every job this many iterations (a smoke test of the pipeline).
    #[arg(long, hide = true)]
    pub iterations: Option<usize>,
    /// Where the jobs run: here (`local`) or as a Slurm job array (`slurm`; the study's
    /// folder must be on a file system the nodes share).
    #[arg(long, value_enum, default_value_t = ExecutorKind::Local)]
    pub executor: ExecutorKind,
    /// Slurm: the partition(s) of the array.
    #[arg(long, value_parser = parse_partition)]
    pub partition: Option<String>,
    /// Slurm: the time limit of each array task.
    #[arg(long, value_name = "HH:MM:SS", value_parser = parse_time)]
    pub time: Option<String>,
    /// Slurm: CPUs of each array task (also its RAYON_NUM_THREADS unless that is set).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub cpus_per_task: Option<u32>,
    /// Slurm: at most K array tasks at once (`--array=0-N%K`).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    pub array_parallelism: Option<u32>,
    /// Slurm: write the array script and its task table and print the sbatch line, submit
    /// nothing.
    #[arg(long)]
    pub dry_run: bool,
    #[command(flatten)]
    pub transfer: super::transfer::TransferArgs,
}

/// The Slurm options of `args`, or an error naming a Slurm flag given without
/// `--executor slurm`.
fn slurm_options(args: &ReproduceArgs) -> Result<Option<SlurmOptions>> {
    if args.executor == ExecutorKind::Local {
        let given = [
            ("--partition", args.partition.is_some()),
            ("--time", args.time.is_some()),
            ("--cpus-per-task", args.cpus_per_task.is_some()),
            ("--array-parallelism", args.array_parallelism.is_some()),
            ("--dry-run", args.dry_run),
        ];
        if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
            return Err(usage!("{flag} needs --executor slurm"));
        }
        return Ok(None);
    }
    Ok(Some(SlurmOptions {
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task.unwrap_or(1),
        array_parallelism: args.array_parallelism,
    }))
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
    if let Some(big) = v.iter().find(|&&x| x > super::MAX_SEED) {
        return Err(format!(
            "--seeds `{s}`: {big} is above the largest seed {} (seeds are stored as 64-bit signed integers)",
            super::MAX_SEED
        ));
    }
    Ok(v)
}

pub fn run(args: ReproduceArgs, command: String) -> Result<()> {
    if args.jobs == 0 || args.jobs > 256 {
        return Err(usage!("--jobs must be in 1..=256, got {}", args.jobs));
    }
    let slurm = slurm_options(&args)?;
    if args.from_evidence.is_some() && slurm.is_some() {
        return Err(usage!(
            "--from-evidence trains nothing: drop --executor slurm"
        ));
    }
    if args.figure == Figure::Transfer {
        if args.evidence.is_some() || args.from_evidence.is_some() {
            return Err(usage!(
                "reproduce transfer has no evidence archive: drop --evidence and --from-evidence"
            ));
        }
        return transfer(&args, &command, slurm.is_some());
    }
    let mut seeds = args.seeds.clone();
    if args.quick && !command.contains("--seeds") {
        seeds.truncate(2);
    }
    let plan = PlanOptions {
        configs: Presets::from_flag(args.configs.clone()),
        seeds,
        appendix_seeds: if args.quick && !command.contains("--appendix-seeds") {
            args.appendix_seeds.iter().copied().take(1).collect()
        } else {
            args.appendix_seeds.clone()
        },
        quick: args.quick,
        iterations: args.iterations,
    };
    let opts = Options {
        figure: args.figure,
        command: crate::reproduce::command::study_command(args.figure, &plan),
        plan,
        out: args.out.clone(),
        jobs: args.jobs,
        slurm: slurm.clone(),
        collect: args.collect.clone(),
        from_evidence: args.from_evidence.clone(),
        evidence: args.evidence.clone(),
        exe: std::env::current_exe()?,
    };
    if args.plan {
        let (jobs, lines) = plan_lines(&opts)?;
        let cost = |j: &[_]| crate::reproduce::cost::estimate_seconds(j, &opts.plan.configs);
        for (j, l) in jobs.iter().zip(&lines) {
            // The estimate as a shell comment: each line still runs as it is.
            out!("{l}  # ~{:.0} s", cost(std::slice::from_ref(j))?)?;
        }
        let est = cost(&jobs)?;
        eprintln!(
            "{} jobs; estimated {:.2} CPU hours on this machine ({:.0} CPU seconds; {:.1} h of wall time with --jobs {})",
            jobs.len(),
            est / 3600.0,
            est,
            est / 3600.0 / opts.jobs as f64,
            opts.jobs
        );
        return Ok(());
    }
    if args.dry_run {
        return dry_run(&opts, slurm.unwrap_or_default());
    }
    let bar = bar(false, 0, "jobs", "reproduce");
    let r = run_study(&opts, &mut reporter(&bar))?;
    bar.finish_and_clear();
    // Every run the figures lack, by name.
    for id in &r.missing {
        eprintln!("missing: {id}");
    }
    for (id, why) in &r.corrupt {
        eprintln!("corrupt: {id}: {why}");
    }
    for (id, why) in &r.unreplayed {
        eprintln!("evidence: no replay of {id}'s policy (figure 4 cannot show its controls from the evidence): {why}");
    }
    if let Some(file) = &opts.evidence {
        out!("evidence: {} runs in {}", r.evidence_runs, file.display())?;
    }
    out!(
        "{} jobs trained ({:.0} s of job time), {} reused, {} missing, {} corrupt; {:.0} s wall",
        r.trained,
        r.job_seconds,
        r.reused,
        r.missing.len(),
        r.corrupt.len(),
        r.wall_seconds
    )?;
    for p in &r.written {
        out!("  {}", p.display())?;
    }
    Ok(())
}

/// `reproduce transfer`: the study runs here, one job at a time, on the tuning seeds
/// (0..2 unless --seeds is given); `--collect DIR` redraws from the study folder DIR.
fn transfer(args: &ReproduceArgs, command: &str, slurm: bool) -> Result<()> {
    if slurm || args.quick {
        return Err(usage!(
            "reproduce transfer runs here at its own budget: drop --executor slurm and --quick"
        ));
    }
    let seeds = if command.contains("--seeds") {
        args.seeds.clone()
    } else {
        vec![0, 1, 2]
    };
    let opts = args
        .transfer
        .options(Presets::from_flag(args.configs.clone()), seeds);
    if args.plan {
        return super::transfer::plan(&opts, &args.out);
    }
    match args.collect.as_slice() {
        [] => super::transfer::run(&opts, &args.out, false),
        [dir] => super::transfer::run(&opts, dir, true),
        _ => Err(usage!(
            "reproduce transfer --collect takes one study folder (its runs/ and evals/)"
        )),
    }
}

/// `--executor slurm --dry-run`: write the array, print how to submit it.
fn dry_run(opts: &Options, slurm: SlurmOptions) -> Result<()> {
    let (jobs, _) = plan_lines(opts)?;
    let _lock = crate::reproduce::lock_study(&opts.out)?;
    let exec = SlurmExecutor {
        exe: opts.exe.clone(),
        configs: opts.plan.configs.clone(),
        out: opts.out.clone(),
        opts: slurm,
        poll: std::time::Duration::from_secs(1),
    };
    let prep = exec.prepare(&jobs)?;
    let Some(files) = &prep.files else {
        out!("all {} jobs are finished; nothing to submit", jobs.len())?;
        return Ok(());
    };
    out!(
        "{} array tasks ({} jobs finished before): {} with its task table {}",
        prep.tasks.len(),
        prep.reused.len(),
        files.script.display(),
        files.table.display()
    )?;
    out!("submit with: {}", prep.submit)?;
    Ok(())
}

/// Figure 5's table.
#[derive(Debug, Args)]
pub struct ParamsArgs {
    /// Read the presets from the `<preset>.toml` files of this folder instead of the
    /// compiled-in ones (which need no repository).
    #[arg(long, value_name = "DIR")]
    pub configs: Option<PathBuf>,
}

pub fn params(args: ParamsArgs) -> Result<()> {
    out!(
        "{:<18} {:>4} {:>14} {:>14} {:>22}",
        "task",
        "obs",
        "QGAIL L=3 CZ",
        "QGAIL L=3 ZZ",
        "GAIL 1 hidden layer"
    )?;
    let presets = Presets::from_flag(args.configs);
    for (env, obs, cz, zz, gail) in crate::reproduce::figures::param_table(&presets)? {
        out!("{env:<18} {obs:>4} {cz:>14} {zz:>14} {gail:>22}")?;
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

    #[test]
    fn slurm_flags_need_the_slurm_executor() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            args: ReproduceArgs,
        }
        let parse = |a: &[&str]| Cli::try_parse_from([&["x", "fig4"], a].concat()).map(|c| c.args);
        let local = parse(&["--time", "01:00:00"]).unwrap();
        let err = slurm_options(&local).unwrap_err().to_string();
        assert_eq!(err, "--time needs --executor slurm");
        let s = parse(&["--executor", "slurm", "--array-parallelism", "3"]).unwrap();
        let o = slurm_options(&s).unwrap().unwrap();
        assert_eq!((o.cpus_per_task, o.array_parallelism), (1, Some(3)));
        assert!(parse(&["--executor", "slurm", "--cpus-per-task", "0"]).is_err());
        assert!(parse(&["--executor", "slurm", "--time", "1h"]).is_err());
        assert!(slurm_options(&parse(&[]).unwrap()).unwrap().is_none());
        let experts = Cli::try_parse_from(["x", "experts", "--quick"])
            .unwrap()
            .args;
        assert_eq!(experts.figure, Figure::Experts);
    }
}
