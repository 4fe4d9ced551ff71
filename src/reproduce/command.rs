//! The command line `results.md` names: the study's command as it decides the runs — the
//! target, `--quick`, the seeds where they are not the defaults, `--iterations`,
//! `--configs` — and nothing about where it ran or drew from (the binary's path, `--out`,
//! `--collect`, `--from-evidence`, `--evidence`, `--jobs`, the executor), so a study drawn
//! from its own folder, collected elsewhere or redrawn from its evidence writes the same
//! `results.md`.

use clap::ValueEnum;

use super::plan::{Figure, PlanOptions, Presets};

/// The reporting seeds (`--seeds`' default).
pub const DEFAULT_SEEDS: std::ops::RangeInclusive<u64> = 100..=109;
/// The appendix variants' seeds (`--appendix-seeds`' default).
pub const DEFAULT_APPENDIX_SEEDS: std::ops::RangeInclusive<u64> = 100..=102;

/// `A..B` for consecutive seeds, else `a,b,c`.
pub fn seeds_flag(seeds: &[u64]) -> String {
    let consecutive = seeds.windows(2).all(|w| w[1] == w[0] + 1);
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if consecutive && seeds.len() > 1 => format!("{a}..{b}"),
        _ => seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(","),
    }
}

/// The study's command line for `figure` under `plan` (see the module docs).
pub fn study_command(figure: Figure, plan: &PlanOptions) -> String {
    let name = figure
        .to_possible_value()
        .map_or_else(|| format!("{figure:?}"), |v| v.get_name().to_string());
    let mut s = format!("qgail reproduce {name}");
    if plan.quick {
        s.push_str(" --quick");
    }
    // Quick mode keeps the first two reporting seeds and the first appendix seed.
    let take = |r: std::ops::RangeInclusive<u64>, quick_n: usize| -> Vec<u64> {
        r.take(if plan.quick { quick_n } else { usize::MAX })
            .collect()
    };
    if plan.seeds != take(DEFAULT_SEEDS, 2) {
        s.push_str(&format!(" --seeds {}", seeds_flag(&plan.seeds)));
    }
    if plan.appendix_seeds != take(DEFAULT_APPENDIX_SEEDS, 1) {
        s.push_str(&format!(
            " --appendix-seeds {}",
            seeds_flag(&plan.appendix_seeds)
        ));
    }
    if let Some(n) = plan.iterations {
        s.push_str(&format!(" --iterations {n}"));
    }
    if let Presets::Dir(d) = &plan.configs {
        s.push_str(&format!(" --configs {}", d.display()));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(seeds: Vec<u64>, appendix: Vec<u64>, quick: bool) -> PlanOptions {
        PlanOptions {
            configs: Presets::BuiltIn,
            seeds,
            appendix_seeds: appendix,
            quick,
            iterations: None,
        }
    }

    #[test]
    fn the_command_names_what_decides_the_runs_only() {
        let full = plan((100..=109).collect(), vec![100, 101, 102], false);
        assert_eq!(study_command(Figure::All, &full), "qgail reproduce all");
        let quick = plan(vec![100, 101], vec![100], true);
        assert_eq!(
            study_command(Figure::FigD4, &quick),
            "qgail reproduce figD4 --quick"
        );
        let mut odd = plan(vec![100], vec![100, 105], true);
        odd.iterations = Some(2);
        odd.configs = Presets::Dir("configs".into());
        assert_eq!(
            study_command(Figure::Claims, &odd),
            "qgail reproduce claims --quick --seeds 100 --appendix-seeds 100,105 --iterations 2 --configs configs"
        );
    }
}
