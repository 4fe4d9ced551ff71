//! The job-array script of a plan and its task table, and the checks of the Slurm flags.
//!
//! Array task `i` runs line `i + 1` of the table (`<job id> TAB <qgail train command>`), so
//! the script itself is the same for every task and the table can be read by anyone to see
//! what a task ran. Each submission gets its own numbered pair of files (`array-N.sh`,
//! `array-N.tsv`), so an array still queued keeps reading the table it was submitted with.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// The `sbatch` options the user chose (validated by the parsers below).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// Slurm's `--time`, `HH:MM:SS` or `D-HH:MM:SS`.
    pub time: Option<String>,
    pub cpus_per_task: u32,
    /// At most this many array tasks at once (`%K`); none: Slurm's own limit.
    pub array_parallelism: Option<u32>,
}

/// `--time`: `HH:MM:SS` or `D-HH:MM:SS`, minutes and seconds below 60.
pub fn parse_time(s: &str) -> std::result::Result<String, String> {
    let bad = || format!("--time `{s}`: expected HH:MM:SS or D-HH:MM:SS, e.g. 02:00:00");
    let (days, hms) = match s.split_once('-') {
        Some((d, rest)) => (Some(d), rest),
        None => (None, s),
    };
    let digits = |x: &str| !x.is_empty() && x.len() <= 4 && x.chars().all(|c| c.is_ascii_digit());
    if let Some(d) = days {
        if !digits(d) {
            return Err(bad());
        }
    }
    let parts: Vec<&str> = hms.split(':').collect();
    let [h, m, sec] = parts.as_slice() else {
        return Err(bad());
    };
    if !(digits(h) && digits(m) && digits(sec)) {
        return Err(bad());
    }
    let (m, sec): (u32, u32) = (
        m.parse().map_err(|_| bad())?,
        sec.parse().map_err(|_| bad())?,
    );
    if m >= 60 || sec >= 60 {
        return Err(format!(
            "--time `{s}`: minutes and seconds must be below 60"
        ));
    }
    Ok(s.to_string())
}

/// `--partition`: one name or a comma-separated list of names (letters, digits, `-_.`).
pub fn parse_partition(s: &str) -> std::result::Result<String, String> {
    let ok = |p: &str| {
        !p.is_empty()
            && p.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
    };
    if s.split(',').all(ok) {
        Ok(s.to_string())
    } else {
        Err(format!(
            "--partition `{s}`: expected a partition name (letters, digits, - _ .) or a comma-separated list"
        ))
    }
}

/// `s` as one shell word.
pub fn sh_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The files of one submission.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrayFiles {
    pub script: PathBuf,
    pub table: PathBuf,
    /// Where the submitted job id is written.
    pub job_id: PathBuf,
    /// The number of array tasks.
    pub tasks: usize,
}

impl ArrayFiles {
    /// The first free `array-N` under `dir`.
    pub fn next_free(dir: &Path, tasks: usize) -> Self {
        let mut n = 0;
        while dir.join(format!("array-{n}.sh")).exists() {
            n += 1;
        }
        Self {
            script: dir.join(format!("array-{n}.sh")),
            table: dir.join(format!("array-{n}.tsv")),
            job_id: dir.join(format!("array-{n}.jobid")),
            tasks,
        }
    }

    /// The `sbatch` arguments that submit this array: `--parsable --array=0-N[%K] SCRIPT`.
    pub fn sbatch_args(&self, opts: &SlurmOptions) -> Vec<String> {
        let mut array = format!("--array=0-{}", self.tasks.saturating_sub(1));
        if let Some(k) = opts.array_parallelism {
            array.push_str(&format!("%{k}"));
        }
        vec![
            "--parsable".into(),
            array,
            self.script.display().to_string(),
        ]
    }
}

/// The table: one `<id> TAB <command line>` per array task, in task order.
pub fn table(tasks: &[(String, String)]) -> String {
    tasks
        .iter()
        .map(|(id, line)| format!("{id}\t{line}\n"))
        .collect()
}

/// The array script. `logs` gets `<id>.log` (the task's `qgail train` output) and Slurm's
/// own `slurm-<job>_<task>.out`; the task starts in `workdir` (where relative expert paths
/// resolve, as for the local executor).
pub fn script(files: &ArrayFiles, opts: &SlurmOptions, logs: &Path, workdir: &Path) -> String {
    let mut s = String::from("#!/bin/bash\n# Written by `qgail reproduce --executor slurm`.\n");
    s.push_str("#SBATCH --job-name=qgail-reproduce\n");
    s.push_str(&format!(
        "#SBATCH --output={}\n",
        logs.join("slurm-%A_%a.out").display()
    ));
    s.push_str(&format!("#SBATCH --chdir={}\n", workdir.display()));
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", opts.cpus_per_task));
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &opts.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    s.push_str(&format!(
        r#"set -eu
table={table}
logs={logs}
line=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$table")
if [ -z "$line" ]; then
    echo "no task $SLURM_ARRAY_TASK_ID in $table" >&2
    exit 2
fi
id=${{line%%$'\t'*}}
cmd=${{line#*$'\t'}}
# One thread per allocated CPU unless the submitter chose.
export RAYON_NUM_THREADS=${{RAYON_NUM_THREADS:-${{SLURM_CPUS_PER_TASK:-1}}}}
echo "array task $SLURM_ARRAY_TASK_ID: $id on $(hostname)"
exec >"$logs/$id.log" 2>&1
eval "exec $cmd"
"#,
        table = sh_word(&files.table.display().to_string()),
        logs = sh_word(&logs.display().to_string()),
    ));
    s
}

/// Write the script (executable) and the table.
pub fn write(files: &ArrayFiles, script_text: &str, table_text: &str) -> Result<()> {
    if let Some(dir) = files.script.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    std::fs::write(&files.table, table_text)
        .with_context(|| format!("writing {}", files.table.display()))?;
    std::fs::write(&files.script, script_text)
        .with_context(|| format!("writing {}", files.script.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&files.script, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("chmod {}", files.script.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_and_partitions_are_checked() {
        assert_eq!(parse_time("02:00:00").unwrap(), "02:00:00");
        assert_eq!(parse_time("1-12:30:00").unwrap(), "1-12:30:00");
        for bad in [
            "",
            "2h",
            "1:2",
            "00:60:00",
            "00:00:61",
            "x-01:00:00",
            "1:2:3:4",
        ] {
            assert!(
                parse_time(bad).unwrap_err().starts_with("--time `"),
                "{bad}"
            );
        }
        assert!(parse_partition("debug").is_ok());
        assert!(parse_partition("gpu,cpu-long").is_ok());
        for bad in ["", "a b", "x,", "p;rm"] {
            assert!(parse_partition(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_script_reads_its_line_of_the_table() {
        let dir = Path::new("/study dir/slurm");
        let f = ArrayFiles::next_free(dir, 3);
        assert_eq!(f.table, dir.join("array-0.tsv"));
        let opts = SlurmOptions {
            partition: Some("debug".into()),
            time: Some("00:10:00".into()),
            cpus_per_task: 2,
            array_parallelism: Some(4),
        };
        assert_eq!(
            f.sbatch_args(&opts),
            ["--parsable", "--array=0-2%4", "/study dir/slurm/array-0.sh"]
        );
        let s = script(&f, &opts, Path::new("/study dir/logs"), Path::new("/w"));
        assert!(s.contains("#SBATCH --partition=debug\n#SBATCH --time=00:10:00\n"));
        assert!(s.contains("table='/study dir/slurm/array-0.tsv'\n"), "{s}");
        assert!(s.contains("#SBATCH --cpus-per-task=2\n"));
        let t = table(&[("a".into(), "q train 'x y'".into())]);
        assert_eq!(t, "a\tq train 'x y'\n");
        assert_eq!(sh_word("it's"), "'it'\\''s'");
    }
}
