//! Shared by the `qgail reproduce` tests (a module, not a test binary of its own).

use std::path::Path;

/// Records the sensors' A3C+PPO experts (the paper's, which the study's headline cells use)
/// into the experts cache `cache` at a toy budget (two iterations), unless they are there:
/// a full recording takes minutes, and these tests check the pipeline, not the expert.
pub fn record_toy_paper_experts(cache: &Path) {
    for env in ["sensor-dephasing", "sensor-emission"] {
        let out = cache.join(format!("{env}__a3c-ppo__0.npz"));
        if out.is_file() {
            continue;
        }
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_qgail"))
            .args(["expert", "--env", env, "--algo", "a3c-ppo", "--set"])
            .arg("iterations=2")
            .arg("--out")
            .arg(&out)
            .arg("--quiet")
            .env("RAYON_NUM_THREADS", "1")
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "toy A3C+PPO expert for {env}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
