//! `qgail sensor grape|qfi --params omega,eta`: the multi-parameter sensor
//! ([`qgail_core::sensor::mp`]): GRAPE minimising `Tr(W F⁻¹)`, and the QFI matrix, the bound
//! and the classical Fisher information of fixed measurements of a control sequence.

use std::path::Path;
use std::time::Instant;

use anyhow::Context as _;
use qgail_core::sensor::mp::DMatrix;

use qgail_core::sensor::controls::write_controls;
use qgail_core::sensor::mp::fisher::weighted_bound;
use qgail_core::sensor::mp::task::MpState;
use qgail_core::sensor::mp::{classical_fisher, grape_mp, Measurement, MpSensor};
use qgail_core::sensor::GrapeOptions;

/// One line per matrix row, `[a, b]`.
fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn fmt_matrix(m: &DMatrix<f64>) -> String {
    let r: Vec<String> = rows(m)
        .iter()
        .map(|row| {
            let v: Vec<String> = row.iter().map(|x| format!("{x:.6}")).collect();
            format!("[{}]", v.join(", "))
        })
        .collect();
    format!("[{}]", r.join(", "))
}

/// The classical Fisher information of every fixed measurement on `state`, with its
/// `Tr(W C⁻¹)` (None where C is singular: that measurement cannot estimate every parameter).
fn cfi(task: &MpSensor, state: &MpState) -> Vec<(Measurement, DMatrix<f64>, Option<f64>)> {
    let n = task.sensor().qubits();
    Measurement::ALL
        .iter()
        .map(|m| {
            let c = classical_fisher(&state.rho, &state.drhos, &m.effects(n));
            let b = weighted_bound(&c, task.weights(), "classical Fisher matrix").ok();
            (*m, c, b)
        })
        .collect()
}

fn cfi_json(list: &[(Measurement, DMatrix<f64>, Option<f64>)]) -> serde_json::Value {
    list.iter()
        .map(|(m, c, b)| {
            (
                m.name().to_string(),
                serde_json::json!({ "matrix": rows(c), "bound": b }),
            )
        })
        .collect::<serde_json::Map<_, _>>()
        .into()
}

fn print_cfi(list: &[(Measurement, DMatrix<f64>, Option<f64>)]) -> anyhow::Result<()> {
    for (m, c, b) in list {
        let b = b.map_or("singular (infinite)".to_string(), |b| format!("{b:.6}"));
        out!(
            "CFI {:<6} basis    {}  Tr(W C⁻¹) {b}",
            m.name(),
            fmt_matrix(c)
        )?;
    }
    Ok(())
}

/// `fields` (a JSON object) after the task's own: noise, qubits, probe, parameters, weights,
/// time, step and bound.
fn with_task(task: &MpSensor, fields: serde_json::Value) -> serde_json::Value {
    let cfg = task.sensor().config();
    let mut v = serde_json::json!({
        "noise": cfg.base.noise.name(), "qubits": cfg.qubits, "probe": cfg.probe.name(),
        "params": cfg.params.name(), "weights": task.weights(),
        "time": cfg.base.time, "dt": cfg.base.dt, "bound": cfg.base.bound,
    });
    if let (Some(m), serde_json::Value::Object(extra)) = (v.as_object_mut(), fields) {
        m.extend(extra);
    }
    v
}

fn header(task: &MpSensor) -> String {
    let cfg = &task.sensor().config();
    let w: Vec<String> = task.weights().iter().map(|w| w.to_string()).collect();
    let qubits = if cfg.qubits > 1 {
        format!(", {} qubits ({} probe)", cfg.qubits, cfg.probe.name())
    } else {
        String::new()
    };
    format!(
        "{} noise{qubits}, parameters {} (W = diag({})), T = {}, dt = {}, bound = {}",
        cfg.base.noise.name(),
        cfg.params.name(),
        w.join(", "),
        cfg.base.time,
        cfg.base.dt,
        cfg.base.bound.map_or("none".to_string(), |b| b.to_string())
    )
}

/// `qgail sensor grape --params omega,eta`.
pub(super) fn grape(
    task: &MpSensor,
    opts: &GrapeOptions,
    out_path: &Path,
    json: bool,
) -> anyhow::Result<()> {
    qgail_core::output::check("--out", out_path, None)?;
    let bar = indicatif::ProgressBar::new(opts.restarts as u64).with_message("GRAPE restarts");
    if json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let start = Instant::now();
    let r = grape_mp(task, opts, &|_| bar.inc(1))?;
    let seconds = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let names = task.sensor().control_names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    write_controls(out_path, &names, &r.controls)
        .with_context(|| format!("cannot write {}", out_path.display()))?;
    let flat: Vec<f64> = r.controls.iter().flatten().copied().collect();
    let state = task.final_state(&flat)?;
    let cfis = cfi(task, &state);
    let iterations: usize = r.restarts.iter().map(|x| x.iterations).sum();
    let max_abs = flat.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if json {
        let restarts: Vec<f64> = r.restarts.iter().map(|x| x.bound).collect();
        out!(
            "{}",
            with_task(
                task,
                serde_json::json!({
                    "weighted_bound": r.bound, "no_control_weighted_bound": r.no_control_bound,
                    "qfi_matrix": rows(&r.fisher), "no_control_qfi_matrix": rows(&r.no_control_fisher),
                    "cfi": cfi_json(&cfis), "max_abs_control": max_abs,
                    "restart_bounds": restarts, "best_restart": r.best_restart,
                    "iterations": iterations, "seconds": seconds,
                    "out": out_path.display().to_string(),
                })
            )
        )?;
        return Ok(());
    }
    out!("GRAPE (minimise Tr(W F⁻¹)), {}", header(task))?;
    out!("Tr(W F⁻¹) reached   {:.6}", r.bound)?;
    out!("no-control          {:.6}", r.no_control_bound)?;
    out!("QFI matrix          {}", fmt_matrix(&r.fisher))?;
    out!("no-control QFI      {}", fmt_matrix(&r.no_control_fisher))?;
    print_cfi(&cfis)?;
    out!("max |mu|            {max_abs:.4}")?;
    let per: Vec<String> = r
        .restarts
        .iter()
        .map(|x| format!("{:.6}", x.bound))
        .collect();
    out!(
        "restarts            {} (best #{}): {}",
        r.restarts.len(),
        r.best_restart,
        per.join(" ")
    )?;
    out!("L-BFGS iterations   {iterations}")?;
    out!("seconds             {seconds:.3}")?;
    out!("controls written to {}", out_path.display())?;
    Ok(())
}

/// `qgail sensor qfi --params omega,eta`: the QFI matrix of `controls` (already clipped).
pub(super) fn qfi(
    task: &MpSensor,
    controls: &[Vec<f64>],
    clipped: usize,
    source: &Path,
    json: bool,
) -> anyhow::Result<()> {
    let flat: Vec<f64> = controls.iter().flatten().copied().collect();
    let state = task.final_state(&flat)?;
    let bound = weighted_bound(&state.fisher.f, task.weights(), "QFI matrix")?;
    let nc = task.final_state(&vec![0.0; flat.len()])?;
    let nc_bound = weighted_bound(&nc.fisher.f, task.weights(), "uncontrolled QFI matrix")?;
    let cfis = cfi(task, &state);
    if json {
        out!(
            "{}",
            with_task(
                task,
                serde_json::json!({
                    "weighted_bound": bound, "no_control_weighted_bound": nc_bound,
                    "qfi_matrix": rows(&state.fisher.f), "no_control_qfi_matrix": rows(&nc.fisher.f),
                    "cfi": cfi_json(&cfis), "clipped": clipped,
                    "controls": source.display().to_string(),
                })
            )
        )?;
        return Ok(());
    }
    out!("{}", header(task))?;
    out!("Tr(W F⁻¹)           {bound:.6}")?;
    out!("no-control          {nc_bound:.6}")?;
    out!("QFI matrix          {}", fmt_matrix(&state.fisher.f))?;
    out!("no-control QFI      {}", fmt_matrix(&nc.fisher.f))?;
    print_cfi(&cfis)?;
    out!("clipped amplitudes  {clipped}")?;
    Ok(())
}
