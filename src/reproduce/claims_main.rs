//! The paper's own claims of sections 4–5 and figure 5, one row per claim of
//! `docs/results/claims.md` (its ids, C1 …), each on the paper's Algorithm 1 as the paper
//! describes it: no warm start, the last policy, the paper's experts (PPO/DQN on the classic
//! tasks, A3C+PPO on the sensor) — the presets' headline cells
//! ([`super::main_text::paper_name`]). Section numbers are the paper's (classic control 5.1,
//! the sensor 5.2).

use std::path::Path;

use anyhow::Result;

use super::claims::{claim, describe, interval, steps_to_target, Claim, Level};
use super::collect::{Results, RunResult};
use super::figures::{headline_runs, param_table};
use super::main_text::sweep_name;
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::references::{solved, Grape};
use super::stats::iqm;
use super::verdict::{
    all, beats, does_not_beat, meets, no_difference, Better, Row, Verdict, TOLERANCE,
};
use qgail_core::gail::config::GailConfig;

const F: Row = Row::Faithful;
const UP: Better = Better::Higher;

/// Environment steps of "nearly 100 iterations" on the sensor (1 500 steps each).
const HUNDRED_ITERATIONS: f64 = 150_000.0;

/// Every row of the paper's claims.
pub fn rows(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let task = |k: usize, stem: &'static str| Task::new(jobs, res, configs, out, stem, k);
    let classic_tasks: Vec<Task> = CLASSIC
        .iter()
        .enumerate()
        .map(|(k, s)| task(k, s))
        .collect::<Result<_>>()?;
    let sensor_tasks: Vec<Task> = SENSORS
        .iter()
        .enumerate()
        .map(|(k, s)| task(k, s))
        .collect::<Result<_>>()?;
    let mut c = Vec::new();
    for t in &classic_tasks {
        classic(&mut c, t);
    }
    for t in &sensor_tasks {
        sensor(&mut c, t, out)?;
    }
    for t in classic_tasks.iter().chain(&sensor_tasks) {
        c.push(compounding(t));
    }
    for (k, r) in param_table(configs)?.iter().enumerate() {
        c.push(claim(
            ["C74", "C75", "C76", "C77"][k.min(3)],
            "fig 5",
            format!("QGAIL needs notably fewer parameters than GAIL on {} (L = 3, CZ, against figure 5's one hidden layer)", r.0),
            format!("{} against {} ({:.0}× fewer)", r.2, r.4, r.4 as f64 / r.2 as f64),
            if r.2 < r.4 { Verdict::Reproduced } else { Verdict::Contradicted },
        ));
    }
    Ok(c)
}

/// C88: "BC suffers from the compounding error caused by covariate shift": QGAIL
/// (Algorithm 1) beats behaviour cloning alone (`bc-only`, the same circuit cloned from the
/// same expert data, no iteration of Algorithm 1).
fn compounding(t: &Task) -> Claim {
    let preset = format!("{}_qgail", t.stem);
    let level = &t.level;
    let (q, bc) = (level.of(&t.q), level.of(&t.runs(&preset, "bc-only")));
    claim(
        "C88",
        "A.3",
        format!("behaviour cloning suffers from compounding error on {}: QGAIL (Algorithm 1) beats the same circuit cloned from the same expert data", t.cfg.env),
        format!("QGAIL {}; behaviour cloning alone {}", interval(&q, level.digits), interval(&bc, level.digits)),
        beats(&q, &bc, UP, F),
    )
}

/// One task of the claims: where its runs are, its QGAIL preset's config, its level and
/// the runs of its two headline cells (QGAIL's and GAIL's).
struct Task<'a> {
    jobs: &'a [Job],
    res: &'a Results,
    stem: &'static str,
    /// Its place among the classic tasks or among the sensors (panel letters, claim ids).
    k: usize,
    cfg: GailConfig,
    level: Level,
    q: Vec<&'a RunResult>,
    g: Vec<&'a RunResult>,
}

impl<'a> Task<'a> {
    fn new(
        jobs: &'a [Job],
        res: &'a Results,
        configs: &Presets,
        out: &Path,
        stem: &'static str,
        k: usize,
    ) -> Result<Self> {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let (q, g) = headline_runs(jobs, res, configs, stem)?;
        Ok(Self {
            jobs,
            res,
            stem,
            k,
            level: Level::of_task(&cfg, out)?,
            q,
            g,
            cfg,
        })
    }

    /// The runs of the cell `name` of `preset`, by seed.
    fn runs(&self, preset: &str, name: &str) -> Vec<&'a RunResult> {
        self.res.of(self.jobs, preset, name)
    }
}

/// The returns of the parameter-count control `prefix…` (`matched`, `mlp`) of a task.
fn control<'a>(t: &Task<'a>, prefix: &str) -> Option<(String, Vec<&'a RunResult>)> {
    let gail = format!("{}_gail", t.stem);
    let name = t
        .jobs
        .iter()
        .find(|j| j.variant.preset == gail && j.variant.name.starts_with(prefix))?
        .variant
        .name
        .clone();
    let runs = t.runs(&gail, &name);
    Some((name, runs))
}

fn classic(c: &mut Vec<Claim>, task: &Task) {
    let (cfg, level, k, stem) = (&task.cfg, &task.level, task.k, task.stem);
    let env = cfg.env.as_str();
    let (t, optimum) = solved(env).unwrap_or((level.value, level.value));
    let delta = TOLERANCE * t.abs();
    let fig = ["fig 3(a)", "fig 3(b)", "fig 3(c)"][k];
    let q = level.of(&task.q);
    let g = level.of(&task.g);
    c.push(claim(
        ["C1", "C2", "C3"][k],
        &format!("4, {fig}"),
        format!(
            "QGAIL (L = {}) completes {env} (final return ≥ {t}, Gymnasium's reward_threshold)",
            cfg.policy.layers
        ),
        describe(&q, 1),
        meets(&q, t, UP, F),
    ));
    c.push(claim(
        ["C36", "C37", "C38"][k],
        &format!("5.1, {fig}"),
        format!("classical GAIL obtains the optimal rewards on {env} (final return ≥ {optimum}, table B1)"),
        describe(&g, 1),
        meets(&g, optimum, UP, F),
    ));
    if env == "MountainCar-v0" {
        c.push(claim(
            "C11",
            "5.1",
            format!("classical GAIL cannot or hardly work well in {env} (final return below {t}; against C37)"),
            describe(&g, 1),
            meets(&g, t, Better::Lower, F),
        ));
    }
    // The layer sweep (figure 3(d–f)), λ trained and fixed.
    let preset = format!("{stem}_qgail");
    let cell = |l: usize, trained: bool| {
        level.of(&task.runs(&preset, &sweep_name(cfg, &preset, l, trained)))
    };
    let by_layer: Vec<String> = (1..=5)
        .map(|l| (l, cell(l, true)))
        .filter(|(_, x)| !x.is_empty())
        .map(|(l, x)| format!("L{l} {}", interval(&x, 1)))
        .collect();
    let by_layer = format!(
        "λ trained, IQM by L: {}",
        if by_layer.is_empty() {
            "no runs".into()
        } else {
            by_layer.join(", ")
        }
    );
    let l = cfg.policy.layers;
    let (tr, fx) = (cell(l, true), cell(l, false));
    let lambda = format!(
        "at L = {l}: λ trained {}, λ fixed {}",
        interval(&tr, 1),
        interval(&fx, 1)
    );
    let sweep_fig = ["fig 3(d)", "fig 3(e)", "fig 3(f)"][k];
    // The best of a set of layers, by IQM (λ trained).
    let best_of = |ls: &[usize]| -> (usize, Vec<f64>) {
        ls.iter()
            .map(|&l| (l, cell(l, true)))
            .filter(|(_, x)| !x.is_empty())
            .max_by(|a, b| iqm(&a.1).total_cmp(&iqm(&b.1)))
            .unwrap_or((ls[0], Vec::new()))
    };
    match env {
        "CartPole-v1" => {
            c.push(claim(
                "C14",
                &format!("5.1, {sweep_fig}"),
                format!("fixing or training λ makes no distinct difference on {env} (at L = {l}, margin ±{delta})"),
                lambda.clone(),
                no_difference(&fx, &tr, delta, F),
            ));
            c.push(claim(
                "C15",
                &format!("5.1, {sweep_fig}"),
                format!("a single layer (L = 1) saturates the maximum rewards on {env} (λ trained and fixed, final return ≥ {optimum})"),
                format!("L = 1: λ trained {}, λ fixed {}", describe(&cell(1, true), 1), describe(&cell(1, false), 1)),
                all(&[meets(&cell(1, true), optimum, UP, F), meets(&cell(1, false), optimum, UP, F)]),
            ));
        }
        "MountainCar-v0" => {
            c.push(claim(
                "C18",
                &format!("5.1, {sweep_fig}"),
                format!("larger L perform better on {env} (L = 5 beats L = 1, λ trained)"),
                by_layer.clone(),
                beats(&cell(5, true), &cell(1, true), UP, F),
            ));
            c.push(claim(
                "C19",
                &format!("5.1, {sweep_fig}"),
                format!("fixing λ behaves poorly on {env} (λ trained beats λ fixed at L = {l})"),
                lambda.clone(),
                beats(&tr, &fx, UP, F),
            ));
        }
        _ => {
            let (b, best) = best_of(&[1, 2, 3, 4]);
            c.push(claim(
                "C20",
                &format!("5.1, {sweep_fig}"),
                format!("L = 5 is not promised the best on {env} (the best of L = 1…4, here L = {b}, beats L = 5)"),
                by_layer.clone(),
                beats(&best, &cell(5, true), UP, F),
            ));
            let (b23, best23) = best_of(&[2, 3]);
            let others: Vec<Verdict> = [1, 4, 5]
                .iter()
                .map(|&o| beats(&best23, &cell(o, true), UP, F))
                .collect();
            c.push(claim(
                "C22",
                &format!("5.1, {sweep_fig}"),
                format!("L = 2, 3 perform better than other L on {env} (the better of them, here L = {b23}, beats L = 1, 4 and 5)"),
                by_layer.clone(),
                all(&others),
            ));
            c.push(claim(
                "C23",
                &format!("5.1, {sweep_fig}"),
                format!("fixing λ is beneficial on {env} (λ fixed beats λ trained at L = {l}; against C30)"),
                lambda.clone(),
                beats(&fx, &tr, UP, F),
            ));
        }
    }
    let (b, best) = best_of(&[2, 3, 4]);
    c.push(claim(
        ["C25", "C26", "C27"][k],
        "5.1",
        format!("too many or too few variational parameters perform poorly on {env} (the best of L = 2…4, here L = {b}, beats L = 1 and L = 5)"),
        by_layer,
        all(&[beats(&best, &cell(1, true), UP, F), beats(&best, &cell(5, true), UP, F)]),
    ));
    c.push(claim(
        ["C28", "C29", "C30"][k],
        "5.1",
        format!("fixing λ has no significant improvement on {env} (λ fixed does not beat λ trained at L = {l})"),
        lambda,
        does_not_beat(&fx, &tr, UP, F),
    ));
    if env == "MountainCar-v0" {
        let (qs, qn) = steps_to_target(&task.q);
        let (gs, gn) = steps_to_target(&task.g);
        c.push(claim(
            "C39",
            "5.1, fig 3(b)",
            format!("QGAIL converges faster than GAIL on {env} (fewer environment steps to {})", cfg.target),
            format!("steps to the target (an unreached run counts as its budget): QGAIL {} ({qn}/{} reached), GAIL {} ({gn}/{} reached)", interval(&qs, 0), qs.len(), interval(&gs, 0), gs.len()),
            beats(&qs, &gs, Better::Lower, F),
        ));
    }
    controls(c, task, k == 0);
}

/// Figure 5's parameter-count controls of a task: classical GAIL (Algorithm 1) with as many
/// policy parameters as QGAIL (C16 on CartPole; the same test on the other tasks) and with
/// figure 5's single hidden layer (C78–C82).
fn controls(c: &mut Vec<Claim>, task: &Task, cartpole: bool) {
    let (level, env) = (&task.level, task.cfg.env.as_str());
    if let Some((name, runs)) = control(task, "matched") {
        let x = level.of(&runs);
        c.push(claim(
            if cartpole { "C16" } else { "as C16" },
            "5.1, fig 5",
            format!("QGAIL's few parameters are superior on {env}: classical GAIL with as many policy parameters (`{name}`) falls short of the level ({})", level.words),
            describe(&x, level.digits),
            meets(&x, level.value, Better::Lower, F),
        ));
    }
    if let Some((name, runs)) = control(task, "mlp") {
        let x = level.of(&runs);
        let id = match task.stem {
            "cartpole" => "C78",
            "mountaincar" => "C79",
            "acrobot" => "C80",
            "sensor_dephasing" => "C81",
            _ => "C82",
        };
        c.push(claim(
            id,
            "5.2, fig 5",
            format!("a single hidden layer is adequate on {env}: classical GAIL with figure 5's one hidden layer (`{name}`) reaches the level ({})", level.words),
            describe(&x, level.digits),
            meets(&x, level.value, UP, F),
        ));
    }
}

fn sensor(c: &mut Vec<Claim>, task: &Task, out: &Path) -> Result<()> {
    let (cfg, level, k) = (&task.cfg, &task.level, task.k);
    let env = cfg.env.as_str();
    let grape = Grape::cached(cfg, out)?;
    let fig = ["fig 4(a)", "fig 4(c)"][k];
    let (q, g) = (level.of(&task.q), level.of(&task.g));
    c.push(claim(
        ["C49", "C50"][k],
        &format!("5.2, {fig}"),
        format!(
            "QGAIL (one layer) produces the optimal control policy on {env} ({})",
            level.words
        ),
        describe(&q, 4),
        meets(&q, level.value, UP, F),
    ));
    c.push(Claim {
        section: format!("5.2, {fig} (the comparator)"),
        says: format!("classical GAIL on {env}, for C56–C57 ({})", level.words),
        ours: describe(&g, 4),
        verdict: meets(&g, level.value, UP, F),
    });
    let floor = grape.no_control_qfi / grape.qfi;
    c.push(claim(
        ["C54", "C55"][k],
        &format!("5.2, {fig}"),
        format!("control enhances the precision on {env}: QGAIL's final QFI beats the no-control QFI {:.4}", grape.no_control_qfi),
        format!("final QFI / GRAPE {} against {floor:.4}", interval(&q, 4)),
        meets(&q, floor, UP, F),
    ));
    let (qs, qn) = steps_to_target(&task.q);
    let (gs, gn) = steps_to_target(&task.g);
    c.push(claim(
        ["C51", "C52"][k],
        &format!("5.2, {fig}"),
        format!("QGAIL converges in nearly 100 iterations on {env} (≤ {HUNDRED_ITERATIONS} steps to 0.98 × GRAPE)"),
        format!("steps to the target (an unreached run counts as its budget): {} ({qn}/{} reached)", interval(&qs, 0), qs.len()),
        meets(&qs, HUNDRED_ITERATIONS, Better::Lower, F),
    ));
    c.push(claim(
        ["C56", "C57"][k],
        &format!("5.2, {fig}"),
        format!("QGAIL converges slightly faster than classical GAIL on {env} (fewer steps to 0.98 × GRAPE)"),
        format!("QGAIL {} ({qn}/{} reached), GAIL {} ({gn}/{} reached)", interval(&qs, 0), qs.len(), interval(&gs, 0), gs.len()),
        beats(&qs, &gs, Better::Lower, F),
    ));
    controls(c, task, false);
    Ok(())
}
