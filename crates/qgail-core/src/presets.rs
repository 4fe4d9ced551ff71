//! The presets of `qgail train` (`configs/*.toml`), compiled into the library so that an
//! installed `qgail` carries them: `qgail train --config NAME` selects one, `qgail presets`
//! lists them and `qgail presets show NAME` prints one (reading that text back as a file
//! gives the same run).
//!
//! Each preset's header has exactly one `# summary:` line — what the paper reports for the
//! task, then what the preset measured — and that line is all the listing prints (the
//! per-seed detail behind it is in docs/results/history/presets.md).

/// One built-in preset: its name (the file stem in `configs/`) and its TOML text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Preset {
    pub name: &'static str,
    pub text: &'static str,
}

macro_rules! preset {
    ($name:literal) => {
        Preset {
            name: $name,
            text: include_str!(concat!("../../../configs/", $name, ".toml")),
        }
    };
}

/// Every preset, in listing order (task by task, quantum before classical).
pub const PRESETS: &[Preset] = &[
    preset!("cartpole_qgail"),
    preset!("cartpole_gail"),
    preset!("acrobot_qgail"),
    preset!("acrobot_gail"),
    preset!("mountaincar_qgail"),
    preset!("mountaincar_gail"),
    preset!("sensor_dephasing_qgail"),
    preset!("sensor_dephasing_gail"),
    preset!("sensor_dephasing_cqc"),
    preset!("sensor_emission_qgail"),
    preset!("sensor_emission_gail"),
    preset!("sensor_dephasing_n2_qgail"),
    preset!("sensor_dephasing_n2_gail"),
    preset!("sensor_dephasing_mp_qgail"),
    preset!("sensor_dephasing_mp_gail"),
];

/// The preset `qgail train` runs without `--config`.
pub const DEFAULT: &str = "cartpole_qgail";

/// The marker of the one-line summary in a preset's header.
const SUMMARY_MARK: &str = "# summary:";

/// The preset called `name`, if there is one.
pub fn find(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

/// The names of every preset, in listing order.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.name).collect()
}

impl Preset {
    /// The text of the header's `# summary:` line, trimmed ("" when a preset lacks one,
    /// which the tests below refuse).
    pub fn summary(&self) -> &'static str {
        self.text
            .lines()
            .find_map(|l| l.strip_prefix(SUMMARY_MARK))
            .map(str::trim)
            .unwrap_or("")
    }

    /// A top-level string key of the preset (`env`, `algo`), read from its TOML text.
    pub fn key(&self, key: &str) -> Option<String> {
        let table: toml::Table = self.text.parse().ok()?;
        table.get(key)?.as_str().map(str::to_string)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gail::config::GailConfig;

    #[test]
    fn every_file_in_configs_is_compiled_in_and_nothing_else() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");
        let mut on_disk: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| {
                let name = e.unwrap().file_name().into_string().unwrap();
                name.strip_suffix(".toml").map(str::to_string)
            })
            .collect();
        on_disk.sort();
        let mut compiled: Vec<String> = names().into_iter().map(String::from).collect();
        compiled.sort();
        assert_eq!(on_disk, compiled);
        for p in PRESETS {
            let file = std::fs::read_to_string(format!("{dir}/{}.toml", p.name)).unwrap();
            assert_eq!(p.text, file, "{}", p.name);
        }
    }

    #[test]
    fn every_preset_parses_and_has_one_summary_before_its_first_key() {
        for p in PRESETS {
            let cfg = GailConfig::from_toml_str(p.text, p.name, &[]).unwrap();
            assert_eq!(
                p.key("env").as_deref(),
                Some(cfg.env.as_str()),
                "{}",
                p.name
            );
            assert_eq!(
                p.key("algo").as_deref(),
                Some(cfg.algo.name()),
                "{}",
                p.name
            );
            let marks = p.text.lines().filter(|l| l.starts_with(SUMMARY_MARK));
            assert_eq!(marks.count(), 1, "{}: one `# summary:` line", p.name);
            let header = p.text.split("\nenv = ").next().unwrap();
            assert!(
                header.contains(SUMMARY_MARK),
                "{}: summary in the header",
                p.name
            );
            let s = p.summary();
            assert!(
                s.starts_with("paper: ") && s.contains("; measured: "),
                "{}: `paper: …; measured: …`, got {s:?}",
                p.name
            );
        }
        assert!(find(DEFAULT).is_some());
        assert_eq!(find("nope"), None);
    }
}
