//! Property tests of every reader: arbitrary bytes and arbitrary mutations of valid files, fed to
//! the config, circuit-spec, controls-CSV, `.npz` and checkpoint readers, give a result or
//! an error — never a panic or an abort — and no single allocation beyond [`CAP`].
//!
//! The allocation bound is enforced by a counting global allocator (this test binary
//! only): it records the largest allocation of the current thread, and each case fails if
//! it exceeds `CAP`. The readers' own budget ([`qgail_core::limits`]) is set to [`BUDGET`]
//! so that sizes a file declares are refused well below `CAP`.
//!
//! Cases per property: `PROPTEST_CASES` (default 48), so the suite stays fast.

mod guard_common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use candle_core::Device;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

use guard_common::npy;

struct Counting;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    let _ = LARGEST.try_with(|m| m.set(m.get().max(size)));
}

// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size());
        System.alloc(l)
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note(l.size());
        System.alloc_zeroed(l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        note(new);
        System.realloc(p, l, new)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Largest single allocation a case may make.
const CAP: usize = 64 << 20;
/// The readers' memory budget per allocation in these tests.
const BUDGET: u64 = 8 << 20;

/// Run `read` and fail if it allocated more than `CAP` in one piece.
fn bounded<T>(what: &str, read: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    qgail_core::limits::set_max_alloc_bytes(BUDGET);
    LARGEST.with(|m| m.set(0));
    let out = read();
    let largest = LARGEST.with(Cell::get);
    prop_assert!(largest <= CAP, "{what}: one allocation of {largest} bytes");
    Ok(out)
}

fn runner() -> TestRunner {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(48);
    TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    })
}

/// Arbitrary bytes, and `valid` with 1–8 bytes replaced, a cut, or a run inserted.
fn inputs(valid: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let n = valid.len().max(1);
    let raw = proptest::collection::vec(any::<u8>(), 0..1024);
    let edits = proptest::collection::vec((0..n, any::<u8>()), 1..8);
    let v1 = valid.clone();
    let mutated = edits.prop_map(move |e| {
        let mut v = v1.clone();
        for (i, b) in e {
            if i < v.len() {
                v[i] = b;
            }
        }
        v
    });
    let v2 = valid.clone();
    let cut = (0..n).prop_map(move |k| v2[..k.min(v2.len())].to_vec());
    let v3 = valid;
    let inserted =
        (0..n, proptest::collection::vec(any::<u8>(), 1..64)).prop_map(move |(k, ins)| {
            let mut v = v3.clone();
            let k = k.min(v.len());
            v.splice(k..k, ins);
            v
        });
    prop_oneof![raw, mutated, cut, inserted]
}

fn check_all(valid: Vec<u8>, what: &str, read: impl Fn(&[u8])) {
    runner()
        .run(&inputs(valid), |bytes| bounded(what, || read(&bytes)))
        .unwrap();
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn config_reader() {
    let valid = std::fs::read("configs/cartpole_qgail.toml").unwrap();
    check_all(valid, "config", |b| {
        let _ = qgail_core::gail::config::GailConfig::from_toml_str(&text(b), "prop", &[]);
    });
}

#[test]
fn circuit_spec_reader() {
    use qgail_core::quantum::spec::CircuitSpec;
    for (file, json) in [
        ("examples/circuits/cartpole.toml", false),
        ("examples/circuits/gates.toml", false),
        ("examples/circuits/sensor_zz.json", true),
    ] {
        let valid = std::fs::read(file).unwrap();
        check_all(valid, file, |b| {
            if let Ok(spec) = CircuitSpec::parse(&text(b), json) {
                let _ = spec.build();
            }
        });
    }
}

#[test]
fn controls_csv_reader() {
    let valid = b"mu_x,mu_y\n0.1,-2.5\n1e-3,4\n# comment\n3,4\n".to_vec();
    check_all(valid, "controls", |b| {
        let _ =
            qgail_core::sensor::controls::parse_controls(&text(b), "p.csv", &["mu_x", "mu_y"], 3);
    });
}

#[test]
fn npz_reader() {
    use qgail_core::rl::demos::Demonstrations;
    for file in [
        "crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole.npz",
        "crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole_uncompressed.npz",
    ] {
        let valid = std::fs::read(file).unwrap();
        assert!(Demonstrations::from_npz_bytes(&valid).is_ok());
        check_all(valid, file, |b| {
            let _ = Demonstrations::from_npz_bytes(b);
        });
    }
}

/// Headers that declare any shape over a few bytes of data: refused before allocating.
#[test]
fn npz_reader_lying_shapes() {
    use qgail_core::rl::demos::Demonstrations;
    let valid =
        std::fs::read("crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole_uncompressed.npz")
            .unwrap();
    let shapes = proptest::collection::vec(any::<u64>(), 0..4);
    runner()
        .run(&shapes, |dims| {
            let shape: Vec<String> = dims.iter().map(u64::to_string).collect();
            let tuple = match shape.len() {
                1 => format!("({},)", shape[0]),
                _ => format!("({})", shape.join(", ")),
            };
            let bytes = replace_entry(&valid, "observations.npy", &npy("<f8", &tuple, &[0; 256]));
            let r = bounded("lying shape", || Demonstrations::from_npz_bytes(&bytes))?;
            let fits = dims
                .iter()
                .try_fold(1u64, |a, &d| a.checked_mul(d))
                .is_some_and(|p| p <= 32);
            prop_assert!(r.is_err() || fits);
            Ok(())
        })
        .unwrap();
}

/// Mutations of one array's `.npy` bytes inside an otherwise intact archive (its CRC is
/// recomputed), so that the array reader, not the zip layer, sees them.
#[test]
fn npz_reader_mutated_arrays() {
    use qgail_core::rl::demos::Demonstrations;
    use std::io::Read;
    let valid =
        std::fs::read("crates/qgail-core/tests/fixtures/rl_gymnasium_cartpole_uncompressed.npz")
            .unwrap();
    let mut zin = zip::ZipArchive::new(std::io::Cursor::new(&valid[..])).unwrap();
    let entries: Vec<(String, Vec<u8>)> = (0..zin.len())
        .map(|i| {
            let mut f = zin.by_index(i).unwrap();
            let mut b = Vec::new();
            f.read_to_end(&mut b).unwrap();
            (f.name().to_string(), b)
        })
        .collect();
    let strategy = (0..entries.len()).prop_flat_map(|k| (Just(k), inputs(entries[k].1.clone())));
    runner()
        .run(&strategy, |(k, bytes)| {
            let archive = replace_entry(&valid, &entries[k].0, &bytes);
            let _ = bounded("mutated array", || Demonstrations::from_npz_bytes(&archive))?;
            Ok(())
        })
        .unwrap();
}

/// `archive` with entry `name` replaced by `data` (stored).
fn replace_entry(archive: &[u8], name: &str, data: &[u8]) -> Vec<u8> {
    use std::io::{Read, Write};
    let mut zin = zip::ZipArchive::new(std::io::Cursor::new(archive)).unwrap();
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for i in 0..zin.len() {
        let mut f = zin.by_index(i).unwrap();
        let n = f.name().to_string();
        let mut buf = Vec::new();
        f.read_to_end(&mut buf).unwrap();
        out.start_file(n.as_str(), opts).unwrap();
        out.write_all(if n == name { data } else { &buf }).unwrap();
    }
    out.finish().unwrap().into_inner()
}

#[test]
fn checkpoint_reader() {
    use candle_core::Var;
    use qgail_core::nn::checkpoint::{load_checkpoint_bytes, save_checkpoint};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.safetensors");
    let dev = Device::Cpu;
    let vars = vec![
        (
            "a".to_string(),
            Var::new(&[0.5f32, -1.0, 2.0], &dev).unwrap(),
        ),
        ("b".to_string(), Var::new(&[[1.5f64, 2.5]], &dev).unwrap()),
    ];
    let meta = [("algo".to_string(), "ppo".to_string())].into();
    save_checkpoint(&path, &vars, &meta).unwrap();
    let valid = std::fs::read(&path).unwrap();
    let shown = Path::new("c.safetensors");
    assert!(load_checkpoint_bytes(&valid, shown, &dev).is_ok());
    check_all(valid, "checkpoint", |b| {
        let _ = load_checkpoint_bytes(b, shown, &dev);
    });
}
