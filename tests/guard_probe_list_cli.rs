//! The probe list (`tests/probes/cli.txt`): bad inputs and faults from every source, as a
//! hostile or a careless user would try them, each one command of the `qgail` binary with
//! its exit code, the line it must print, and what it must (not) leave behind. The format
//! is described at the top of that file.
//!
//! Every probe runs in a fresh empty working directory (no `configs/`), with its own
//! experts cache, and must never panic, print a backtrace or die of a signal (a closed pipe
//! excepted where it says so). A failure prints exactly one `error:` line. Probes that
//! need a full disk run in a private mount namespace with a small tmpfs (`unshare`); where
//! the machine has none they are skipped, and the test says how many.
//! `QGAIL_PROBES_VERBOSE=1` prints each probe's exit code and last stderr line.

#![cfg(target_os = "linux")]

mod guard_common;
mod smoke_common;

use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use guard_common::random_demos;
use qgail_core::gail::run_dir::{RunDir, RunLock};

/// Fewest probes the list must hold.
const MIN_PROBES: usize = 150;
/// A probe that runs longer than this has hung.
const TIMEOUT: Duration = Duration::from_secs(120);

/// One line of the list.
#[derive(Clone, Debug)]
struct Probe {
    line: usize,
    exit: Exit,
    options: Vec<String>,
    expect: Option<String>,
    args: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Exit {
    Code(i32),
    /// Success or SIGPIPE (`stdout=pipe`).
    Pipe,
}

fn parse(text: &str) -> Vec<Probe> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.splitn(4, '|').map(str::trim).collect();
        assert_eq!(f.len(), 4, "line {}: expected 4 fields: {raw}", i + 1);
        let exit = match f[0] {
            "pipe" => Exit::Pipe,
            c => Exit::Code(
                c.parse()
                    .unwrap_or_else(|_| panic!("line {}: exit `{c}`", i + 1)),
            ),
        };
        let options = match f[1] {
            "-" => vec![],
            o => o.split_whitespace().map(String::from).collect(),
        };
        let expect = (f[2] != "-").then(|| f[2].to_string());
        let args = f[3].split_whitespace().map(String::from).collect();
        out.push(Probe {
            line: i + 1,
            exit,
            options,
            expect,
            args,
        });
    }
    out
}

/// What every probe may refer to: trained runs, input files, the repository.
struct Fixtures {
    root: tempfile::TempDir,
    vars: BTreeMap<&'static str, String>,
    lists: BTreeMap<&'static str, Vec<String>>,
    /// Whether `unshare -rm` can mount a tmpfs here.
    fullfs: bool,
}

fn qgail_in(cwd: &Path, args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .current_dir(cwd)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("run qgail")
}

impl Fixtures {
    fn new() -> Self {
        let root = tempfile::tempdir().unwrap();
        let r = root.path();
        let expert = r.join("expert.npz");
        random_demos(&expert, 20, 10);
        let mut tiny = vec![
            "--set".to_string(),
            format!("expert={}", expert.display()),
            "--set".into(),
            "expert_episodes=0".into(),
        ];
        for s in smoke_common::TINY {
            tiny.extend(["--set".to_string(), s.to_string()]);
        }
        let with = |config: &str, extra: &[&str]| -> Vec<String> {
            let mut v = vec!["--config".to_string(), config.to_string()];
            v.extend(tiny.iter().cloned());
            for s in extra {
                v.extend(["--set".to_string(), s.to_string()]);
            }
            v
        };
        let qc_args = with("cartpole_qgail", &["select=\"expert-states\""]);
        let mlp_args = with("cartpole_gail", &[]);
        for (name, args) in [("qc", &qc_args), ("mlp", &mlp_args)] {
            let mut a = vec![
                "train".to_string(),
                "--quiet".into(),
                "--run-dir".into(),
                r.join(name).display().to_string(),
            ];
            a.extend(args.iter().cloned());
            let o = qgail_in(r, &a);
            assert!(o.status.success(), "{name}: {}", guard_common::stderr(&o));
        }
        let files = r.join("files");
        std::fs::create_dir(&files).unwrap();
        let write = |name: &str, text: &str| {
            std::fs::write(files.join(name), text).unwrap();
        };
        write(
            "cases.json",
            r#"[{"env": "CartPole-v1", "state": [0.0, 0.0, 0.01, 0.0], "actions": [0, 1, 0, 1, 1, 0]}]"#,
        );
        write("bad.json", "[{\"env\": ");
        write(
            "nan.json",
            r#"[{"env": "CartPole-v1", "state": [NaN, 0, 0, 0], "actions": [0]}]"#,
        );
        write(
            "huge.json",
            r#"[{"env": "CartPole-v1", "state": [1e400, 0, 0, 0], "actions": [0]}]"#,
        );
        write(
            "unknown.json",
            r#"[{"env": "Pong-v5", "state": [0], "actions": [0]}]"#,
        );
        write(
            "badaction.json",
            r#"[{"env": "CartPole-v1", "state": [0, 0, 0, 0], "actions": [7]}]"#,
        );
        write(
            "obs.csv",
            "x,x_dot,theta,theta_dot\n0,0,0,0\n0.1,0,0.02,0\n",
        );
        write("obs-empty.csv", "x,x_dot,theta,theta_dot\n");
        write("obs-short.csv", "0,0\n");
        write("obs-nan.csv", "0,0,0,0\n0,nan,0,0\n");
        let zeros: String = (0..50).map(|_| "0,0,0\n").collect();
        write("controls.csv", &format!("u0,u1,u2\n{zeros}"));
        write("controls-short.csv", "u0,u1,u2\n0,0,0\n");
        write(
            "controls-text.csv",
            &format!("u0,u1,u2\n{}abc,0,0\n", &zeros[6..]),
        );
        write(
            "controls-inf.csv",
            &format!("u0,u1,u2\n{}inf,0,0\n", &zeros[6..]),
        );
        write("spec-bad.toml", "qubits = \"two\"\n");
        write(
            "spec-huge.toml",
            "qubits = 2\nobservables = [\"Z0\"]\n[[gates]]\ngate = \"rx\"\nqubits = [0]\nparam = 4000000000\n",
        );
        write(
            "spec-qubits.toml",
            "qubits = 40\nobservables = [\"Z0\"]\n[[gates]]\ngate = \"rx\"\nqubits = [0]\nparam = 0\n",
        );
        write("config-typo.toml", "iteratons = 3\n");
        write("config-syntax.toml", "iterations = \n");
        write("not-npz.npz", "this is not a zip archive");
        let fullfs = fullfs_available(r);
        let vars = BTreeMap::from([
            ("{qc}", r.join("qc").display().to_string()),
            ("{mlp}", r.join("mlp").display().to_string()),
            ("{expert}", expert.display().to_string()),
            ("{files}", files.display().to_string()),
            ("{repo}", env!("CARGO_MANIFEST_DIR").to_string()),
        ]);
        let lists = BTreeMap::from([
            ("{tiny}", tiny.clone()),
            ("{qc-args}", qc_args),
            ("{mlp-args}", mlp_args),
        ]);
        Self {
            root,
            vars,
            lists,
            fullfs,
        }
    }
}

/// Whether a private mount namespace with a tmpfs can be made (root, or user namespaces).
fn fullfs_available(dir: &Path) -> bool {
    let m = dir.join("mount-test");
    std::fs::create_dir(&m).unwrap();
    Command::new("unshare")
        .args(["-rm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs \"$0\""])
        .arg(&m)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Mounts a tmpfs at `$F`, copies `$QGAIL_PROBE_COPY` into `$F/run`, removes
/// `$QGAIL_PROBE_RM`, fills the file system up to `$QGAIL_PROBE_SPARE` bytes, runs the
/// command, then lists `$F` after a marker line (size and path of every entry).
const FULLFS: &str = r#"
F="$1"; shift
mount -t tmpfs -o size=2m tmpfs "$F" || exit 97
if [ -n "$QGAIL_PROBE_COPY" ]; then cp -a "$QGAIL_PROBE_COPY" "$F/run" || exit 98; fi
for p in $QGAIL_PROBE_RM; do rm -f "$p"; done
if [ "$QGAIL_PROBE_SPARE" -gt 0 ]; then head -c "$QGAIL_PROBE_SPARE" /dev/zero > "$F/.spare"; fi
cat /dev/zero > "$F/.fill" 2>/dev/null
rm -f "$F/.spare"
"$@"
rc=$?
echo "@@listing"
find "$F" -mindepth 1 -printf '%s %P\n'
exit $rc
"#;

/// The result of one probe: `Ok(true)` passed, `Ok(false)` skipped, `Err` why it failed.
fn run_probe(p: &Probe, fx: &Fixtures, scratch: &Path) -> Result<bool, String> {
    let t = scratch.to_path_buf();
    let full = t.join("full");
    let mut vars = fx.vars.clone();
    vars.insert("{t}", t.display().to_string());
    vars.insert("{full}", full.display().to_string());
    let expand = |w: &str| -> String {
        let mut s = w.to_string();
        for (k, v) in &vars {
            s = s.replace(k, v);
        }
        s.replace("{sp}", " ")
    };
    let mut args = Vec::new();
    for w in &p.args {
        match fx.lists.get(w.as_str()) {
            Some(list) => args.extend(list.iter().cloned()),
            None => args.push(expand(w)),
        }
    }
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_qgail"));
    let mut stdout_mode = "capture";
    let mut fifo: Option<PathBuf> = None;
    let mut held: Vec<RunLock> = Vec::new();
    let mut fullfs: Option<u64> = None;
    let mut full_copy: Option<String> = None;
    let mut full_rm: Vec<String> = Vec::new();
    let mut post: Vec<(String, String)> = Vec::new();
    let mut envs: Vec<(String, String)> = vec![
        ("RAYON_NUM_THREADS".into(), "1".into()),
        (
            "QGAIL_EXPERTS".into(),
            t.join("experts").display().to_string(),
        ),
    ];
    for o in &p.options {
        let (k, v) = o.split_once('=').unwrap_or((o.as_str(), ""));
        let v = expand(v);
        match k {
            "stdout" => {
                stdout_mode = match v.as_str() {
                    "full" => "full",
                    "pipe" => "pipe",
                    other => return Err(format!("unknown stdout mode `{other}`")),
                }
            }
            "env" => {
                let (a, b) = v.split_once(':').ok_or("env=KEY:VALUE")?;
                envs.push((a.into(), b.into()));
            }
            "unset" => {
                cmd.env_remove(&v);
            }
            "fifo" => {
                let path = PathBuf::from(&v);
                mkfifo(&path)?;
                fifo = Some(path);
            }
            "copy" => {
                let (from, to) = v.split_once(':').ok_or("copy=FROM:TO")?;
                copy_dir(Path::new(from), Path::new(to))?;
            }
            "mkdir" => std::fs::create_dir_all(&v).map_err(|e| e.to_string())?,
            "write" => {
                let (path, text) = v.split_once(':').ok_or("write=PATH:TEXT")?;
                std::fs::write(path, text).map_err(|e| e.to_string())?;
            }
            "rm" if v.starts_with(&vars["{full}"]) => full_rm.push(v),
            "rm" => std::fs::remove_file(&v).map_err(|e| format!("rm {v}: {e}"))?,
            "symlink" => {
                let (link, target) = v.split_once(':').ok_or("symlink=LINK:TARGET")?;
                std::os::unix::fs::symlink(target, link).map_err(|e| e.to_string())?;
            }
            "truncate" => {
                let len = std::fs::metadata(&v).map_err(|e| e.to_string())?.len();
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&v)
                    .map_err(|e| e.to_string())?;
                f.set_len(len / 2).map_err(|e| e.to_string())?;
            }
            "poison" => poison(Path::new(&v))?,
            "hold" => {
                held.push(RunLock::acquire_file(Path::new(&v), "probe").map_err(|e| e.to_string())?)
            }
            "fullfs" => fullfs = Some(v.parse().unwrap_or(0)),
            "fullcopy" => full_copy = Some(v),
            "exists" | "absent" | "nonempty" | "clean" | "link" | "fifo-still" | "has" | "out"
            | "png" | "same" => post.push((k.to_string(), v)),
            other => return Err(format!("unknown option `{other}`")),
        }
    }
    if let Some(spare) = fullfs {
        if !fx.fullfs {
            return Ok(false);
        }
        std::fs::create_dir_all(&full).map_err(|e| e.to_string())?;
        let mut c = Command::new("unshare");
        c.args(["-rm", "sh", "-c", FULLFS, "sh"])
            .arg(&full)
            .arg(env!("CARGO_BIN_EXE_qgail"))
            .args(&args)
            .env("QGAIL_PROBE_SPARE", spare.to_string())
            .env("QGAIL_PROBE_COPY", full_copy.clone().unwrap_or_default())
            .env("QGAIL_PROBE_RM", full_rm.join(" "));
        cmd = c;
    } else {
        cmd.args(&args);
    }
    cmd.current_dir(&t);
    for (k, v) in &envs {
        cmd.env(k, v);
    }
    cmd.stderr(Stdio::piped()).stdin(Stdio::null());
    match stdout_mode {
        "full" => {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .map_err(|e| e.to_string())?;
            cmd.stdout(f);
        }
        _ => {
            cmd.stdout(Stdio::piped());
        }
    }
    // A reader on the FIFO, as `cat fifo` would be.
    let reader = fifo.clone().map(|path| {
        std::thread::spawn(move || {
            let mut got = Vec::new();
            if let Ok(mut f) = std::fs::File::open(&path) {
                let _ = f.read_to_end(&mut got);
            }
            got
        })
    });
    let mut child = cmd.spawn().map_err(|e| e.to_string())?;
    // Both streams are drained while the child runs (a full pipe would stall it).
    let drain = |r: Option<Box<dyn std::io::Read + Send>>, first_byte_only: bool| {
        std::thread::spawn(move || {
            let mut got = Vec::new();
            if let Some(mut r) = r {
                if first_byte_only {
                    // `| head -c 1`: one byte, then the reader is gone.
                    let mut one = [0u8; 1];
                    let _ = r.read(&mut one);
                } else {
                    let _ = r.read_to_end(&mut got);
                }
            }
            got
        })
    };
    let out_reader = drain(
        child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
        stdout_mode == "pipe",
    );
    let err_reader = drain(
        child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
        false,
    );
    let start = Instant::now();
    let status = loop {
        match child.try_wait().map_err(|e| e.to_string())? {
            Some(status) => break status,
            None if start.elapsed() > TIMEOUT => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("hung for {} s", TIMEOUT.as_secs()));
            }
            None => std::thread::sleep(Duration::from_millis(10)),
        }
    };
    let out = Output {
        status,
        stdout: out_reader.join().unwrap(),
        stderr: err_reader.join().unwrap(),
    };
    drop(held);
    let fifo_got = match (reader, &fifo) {
        (Some(r), Some(path)) => {
            // Unblock a reader still waiting for a writer that never came.
            use std::os::unix::fs::OpenOptionsExt as _;
            let _ = std::fs::OpenOptions::new()
                .write(true)
                .custom_flags(libc::O_NONBLOCK)
                .open(path);
            Some(r.join().unwrap())
        }
        _ => None,
    };
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let mut stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let mut listing: Option<Vec<(u64, String)>> = None;
    if let Some(i) = stdout.find("@@listing\n") {
        let rest = stdout[i + "@@listing\n".len()..].to_string();
        listing = Some(
            rest.lines()
                .filter_map(|l| l.split_once(' '))
                .map(|(s, p)| (s.parse().unwrap_or(0), p.to_string()))
                .collect(),
        );
        stdout.truncate(i);
    }
    let shown = format!(
        "exit {:?}\nstderr: {stderr}\nstdout: {}",
        out.status,
        tail(&stdout)
    );
    for bad in ["panicked", "RUST_BACKTRACE", "stack backtrace"] {
        if stderr.contains(bad) {
            return Err(format!("`{bad}` in stderr\n{shown}"));
        }
    }
    let code = out.status.code();
    match p.exit {
        Exit::Code(c) if code != Some(c) => {
            return Err(format!("expected exit {c}\n{shown}"));
        }
        Exit::Pipe => {
            use std::os::unix::process::ExitStatusExt as _;
            if !(out.status.success() || out.status.signal() == Some(13)) {
                return Err(format!("expected success or SIGPIPE\n{shown}"));
            }
        }
        _ => {}
    }
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    if code.is_some_and(|c| c != 0) {
        if errors.len() != 1 {
            return Err(format!("expected exactly one `error:` line\n{shown}"));
        }
        if let Some(e) = &p.expect {
            if !errors[0].contains(&expand(e)) {
                return Err(format!("the error line lacks `{e}`\n{shown}"));
            }
        }
    } else {
        if !errors.is_empty() {
            return Err(format!("an `error` line on success\n{shown}"));
        }
        if let Some(e) = &p.expect {
            if !stderr.contains(&expand(e)) {
                return Err(format!("stderr lacks `{e}`\n{shown}"));
            }
        }
    }
    for (k, v) in &post {
        check_after(
            k,
            v,
            &vars["{full}"],
            listing.as_deref(),
            &stdout,
            fifo_got.as_deref(),
        )
        .map_err(|e| format!("{k}={v}: {e}\n{shown}"))?;
    }
    if std::env::var_os("QGAIL_PROBES_VERBOSE").is_some() {
        let last = stderr.lines().last().unwrap_or("");
        eprintln!("probe line {}: exit {code:?}: {last}", p.line);
    }
    Ok(true)
}

fn tail(s: &str) -> &str {
    let n = s.len();
    let mut i = n.saturating_sub(2000);
    while !s.is_char_boundary(i) {
        i += 1;
    }
    &s[i..]
}

/// One check of what a probe left behind.
fn check_after(
    k: &str,
    v: &str,
    full: &str,
    listing: Option<&[(u64, String)]>,
    stdout: &str,
    fifo_got: Option<&[u8]>,
) -> Result<(), String> {
    // Paths inside the private tmpfs are judged by its listing.
    if let (Some(rel), Some(list)) = (v.strip_prefix(full), listing) {
        let rel = rel.trim_start_matches('/');
        let under = |e: &&(u64, String)| rel.is_empty() || e.1.starts_with(&format!("{rel}/"));
        return match k {
            "absent" if list.iter().any(|e| e.1 == rel) => Err("exists".into()),
            "exists" if !list.iter().any(|e| e.1 == rel) => Err("missing".into()),
            "clean" => match list.iter().filter(under).find(|e| {
                e.1.ends_with(".tmp")
                    || e.1.contains(".tmp.")
                    || (e.0 == 0 && !e.1.ends_with(".fill"))
            }) {
                Some(e) => Err(format!("left {} ({} bytes)", e.1, e.0)),
                None => Ok(()),
            },
            "absent" | "exists" => Ok(()),
            _ => Err("not checkable inside the tmpfs".into()),
        };
    }
    let path = Path::new(v);
    match k {
        "exists" if !path.exists() => Err("missing".into()),
        "absent" if path.exists() || path.is_symlink() => Err("exists".into()),
        "nonempty" if std::fs::metadata(path).map_or(true, |m| m.len() == 0) => {
            Err("missing or empty".into())
        }
        "link" if !path.is_symlink() => Err("no longer a symbolic link".into()),
        "fifo-still" => {
            use std::os::unix::fs::FileTypeExt as _;
            let ok = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_fifo());
            match (ok, fifo_got) {
                (false, _) => Err("no longer a FIFO".into()),
                (true, Some([])) => Err("the reader got nothing".into()),
                _ => Ok(()),
            }
        }
        "clean" => {
            for e in std::fs::read_dir(path).map_err(|e| e.to_string())? {
                let e = e.map_err(|e| e.to_string())?;
                let name = e.file_name().to_string_lossy().into_owned();
                let len = e.metadata().map_or(0, |m| m.len());
                if name.contains(".tmp") || (len == 0 && e.path().is_file()) {
                    return Err(format!("left {name} ({len} bytes)"));
                }
            }
            Ok(())
        }
        "has" => {
            let (p, text) = v.split_once(':').ok_or("has=PATH:TEXT")?;
            let got = std::fs::read_to_string(p).map_err(|e| e.to_string())?;
            if got.contains(text) {
                Ok(())
            } else {
                Err(format!("lacks `{text}`: {}", tail(&got)))
            }
        }
        "same" => {
            let (p, text) = v.split_once(':').ok_or("same=PATH:TEXT")?;
            let got = std::fs::read_to_string(p).map_err(|e| e.to_string())?;
            if got == text {
                Ok(())
            } else {
                Err(format!("changed to `{got}`"))
            }
        }
        "out" if !stdout.contains(v) => Err("stdout lacks it".into()),
        "png" => {
            let b = std::fs::read(path).map_err(|e| e.to_string())?;
            if b.starts_with(b"\x89PNG\r\n\x1a\n") && b.ends_with(b"IEND\xae\x42\x60\x82") {
                Ok(())
            } else {
                Err(format!("not a whole PNG ({} bytes)", b.len()))
            }
        }
        _ => Ok(()),
    }
}

fn mkfifo(path: &Path) -> Result<(), String> {
    let s = Command::new("mkfifo")
        .arg(path)
        .status()
        .map_err(|e| e.to_string())?;
    if s.success() {
        Ok(())
    } else {
        Err(format!("mkfifo {}", path.display()))
    }
}

fn copy_dir(from: &Path, to: &Path) -> Result<(), String> {
    std::fs::create_dir_all(to).map_err(|e| e.to_string())?;
    for e in std::fs::read_dir(from).map_err(|e| e.to_string())? {
        let e = e.map_err(|e| e.to_string())?;
        if e.file_type().map_err(|e| e.to_string())?.is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// A finished run made to diverge when resumed: one more iteration, and every critic weight
/// at 1e38 (finite, but any product overflows float32), saved as a valid checkpoint.
fn poison(run: &Path) -> Result<(), String> {
    let cfg = run.join("config.toml");
    let text = std::fs::read_to_string(&cfg).map_err(|e| e.to_string())?;
    let more = text.replace("iterations = 2\n", "iterations = 3\n");
    if more == text {
        return Err("no `iterations = 2` in config.toml".into());
    }
    std::fs::write(&cfg, more).map_err(|e| e.to_string())?;
    let dir = RunDir::open(run).map_err(|e| e.to_string())?;
    let (ckpt, meta) = dir.load_checkpoint().map_err(|e| e.to_string())?;
    let mut hit = 0;
    let tensors: Vec<(String, candle_core::Tensor)> = ckpt
        .tensors
        .into_iter()
        .map(|(name, t)| {
            if name.starts_with("critic.") && name.ends_with("weight") {
                hit += 1;
                let big = (t.ones_like().unwrap() * 1e38)
                    .unwrap()
                    .to_dtype(candle_core::DType::F32)
                    .unwrap();
                (name, big)
            } else {
                (name, t)
            }
        })
        .collect();
    if hit == 0 {
        return Err("no critic weights".into());
    }
    dir.save_checkpoint(tensors, &meta)
        .map_err(|e| e.to_string())
}

#[test]
fn every_probe_of_the_list_is_refused_or_handled_as_a_unix_tool_would() {
    let probes = parse(include_str!("probes/cli.txt"));
    assert!(
        probes.len() >= MIN_PROBES,
        "{} probes, fewer than {MIN_PROBES}",
        probes.len()
    );
    let t0 = Instant::now();
    let fx = Fixtures::new();
    eprintln!("fixtures ready after {:.1} s", t0.elapsed().as_secs_f64());
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let skipped = AtomicUsize::new(0);
    let scratch_root = fx.root.path().join("probes");
    std::fs::create_dir(&scratch_root).unwrap();
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(p) = probes.get(i) else { break };
                let scratch = scratch_root.join(format!("p{}", p.line));
                std::fs::create_dir(&scratch).unwrap();
                match run_probe(p, &fx, &scratch) {
                    Ok(true) => {}
                    Ok(false) => {
                        skipped.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => failures.lock().unwrap().push(format!(
                        "line {}: qgail {}\n  {e}",
                        p.line,
                        p.args.join(" ")
                    )),
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    let skipped = skipped.into_inner();
    eprintln!(
        "{} probes in {:.1} s ({skipped} skipped: no tmpfs in a private mount namespace here)",
        probes.len(),
        t0.elapsed().as_secs_f64()
    );
    assert!(
        probes.len() - skipped >= MIN_PROBES,
        "only {} probes ran",
        probes.len() - skipped
    );
    assert!(
        failures.is_empty(),
        "{} of {} probes failed:\n{}",
        failures.len(),
        probes.len(),
        failures.join("\n")
    );
}
