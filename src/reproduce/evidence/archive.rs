//! The evidence's container: a deflated zip archive of named files, written so that the
//! same files give the same bytes (entries in sorted order, every timestamp 1980-01-01
//! 00:00, permissions 0644, one compression level), and read back refusing anything that
//! is not such a file: a damaged archive, an entry whose name could leave the folder it is
//! unpacked into, a directory or link, an entry larger than [`MAX_ENTRY_BYTES`]. Every error
//! names the archive and, where there is one, the entry.

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Write};
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};

/// The largest file the reader unpacks (a study's `metrics.csv` is well under a megabyte).
pub const MAX_ENTRY_BYTES: u64 = 256 << 20;
/// The most bytes the reader unpacks from one archive.
pub const MAX_TOTAL_BYTES: u64 = 2 << 30;
/// The most entries the reader accepts.
pub const MAX_ENTRIES: usize = 100_000;

/// Why an archive could not be written or read.
#[derive(Debug, thiserror::Error)]
#[error("evidence {}{}: {why}", file.display(), entry.as_ref().map(|e| format!(", entry `{e}`")).unwrap_or_default())]
pub struct ArchiveError {
    /// The archive.
    pub file: PathBuf,
    /// The entry at fault, if one is.
    pub entry: Option<String>,
    pub why: String,
}

impl ArchiveError {
    fn new(file: &Path, entry: Option<&str>, why: impl std::fmt::Display) -> Self {
        Self {
            file: file.to_path_buf(),
            entry: entry.map(str::to_string),
            why: why.to_string(),
        }
    }
}

/// Whether `name` is a plain relative file path: `/`-separated components, none empty, `.`
/// or `..`, of printable characters other than `\` and `:`.
pub fn is_safe_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 512
        && name.split('/').all(|c| {
            !c.is_empty()
                && c != "."
                && c != ".."
                && c.chars()
                    .all(|ch| !ch.is_control() && ch != '\\' && ch != ':')
        })
}

/// The options of every entry: deflated at level 6, dated 1980-01-01 00:00, mode 0644.
fn options() -> SimpleFileOptions {
    SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .compression_level(Some(6))
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644)
        .large_file(false)
}

/// The archive of `files` (name → contents) as bytes; `file` only names it in errors.
pub fn write(file: &Path, files: &BTreeMap<String, Vec<u8>>) -> Result<Vec<u8>, ArchiveError> {
    let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
    for (name, bytes) in files {
        if !is_safe_name(name) {
            return Err(ArchiveError::new(
                file,
                Some(name),
                "not a plain relative path",
            ));
        }
        zip.start_file(name.as_str(), options())
            .and_then(|()| zip.write_all(bytes).map_err(Into::into))
            .map_err(|e| ArchiveError::new(file, Some(name), e))?;
    }
    zip.finish()
        .map(Cursor::into_inner)
        .map_err(|e| ArchiveError::new(file, None, e))
}

/// The files of the archive `bytes` (name → contents); `file` names it in errors.
pub fn read(file: &Path, bytes: &[u8]) -> Result<BTreeMap<String, Vec<u8>>, ArchiveError> {
    let mut zip = ZipArchive::new(Cursor::new(bytes)).map_err(|e| {
        ArchiveError::new(
            file,
            None,
            format!("not a zip archive (truncated or damaged): {e}"),
        )
    })?;
    if zip.len() > MAX_ENTRIES {
        return Err(ArchiveError::new(
            file,
            None,
            format!("{} entries, more than {MAX_ENTRIES}", zip.len()),
        ));
    }
    let mut out = BTreeMap::new();
    let mut total = 0u64;
    for i in 0..zip.len() {
        let mut f = zip
            .by_index(i)
            .map_err(|e| ArchiveError::new(file, None, format!("entry {i} is damaged: {e}")))?;
        let name = f.name().to_string();
        let bad = |why: &str| ArchiveError::new(file, Some(&name), why);
        if !f.is_file() || f.is_symlink() || !is_safe_name(&name) {
            return Err(bad("not a plain file with a relative path"));
        }
        if f.size() > MAX_ENTRY_BYTES {
            return Err(bad("larger than an evidence file can be"));
        }
        let mut data = Vec::new();
        (&mut f)
            .take(MAX_ENTRY_BYTES + 1)
            .read_to_end(&mut data)
            .map_err(|e| bad(&format!("damaged: {e}")))?;
        if data.len() as u64 > MAX_ENTRY_BYTES || data.len() as u64 != f.size() {
            return Err(bad("its size differs from the size the archive declares"));
        }
        total += data.len() as u64;
        if total > MAX_TOTAL_BYTES {
            return Err(bad("the archive unpacks to more than an evidence can hold"));
        }
        if out.insert(name.clone(), data).is_some() {
            return Err(bad("appears twice"));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn files() -> BTreeMap<String, Vec<u8>> {
        BTreeMap::from([
            (
                "runs/a__preset__s100/summary.json".to_string(),
                b"{}".to_vec(),
            ),
            (
                "runs/a__preset__s100/metrics.csv".to_string(),
                b"iteration\n1\n".repeat(50),
            ),
            ("references.json".to_string(), b"{\"experts\":{}}".to_vec()),
        ])
    }

    #[test]
    fn the_same_files_give_the_same_bytes_and_read_back_whole() {
        let p = Path::new("e.zip");
        let a = write(p, &files()).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1100));
        assert_eq!(write(p, &files()).unwrap(), a);
        assert_eq!(read(p, &a).unwrap(), files());
        let z = ZipArchive::new(Cursor::new(&a[..])).unwrap();
        let names: Vec<&str> = z.file_names().collect();
        assert_eq!(names.len(), 3);
    }

    #[test]
    fn a_damaged_entry_is_named() {
        let p = Path::new("e.zip");
        let mut a = write(p, &files()).unwrap();
        // Flip a byte inside the deflated metrics.csv, just after its local header.
        let at = a.windows(11).position(|w| w == b"metrics.csv").unwrap() + 11 + 4;
        a[at] ^= 0x55;
        let e = read(p, &a).unwrap_err().to_string();
        assert!(
            e.contains("e.zip") && e.contains("runs/a__preset__s100/metrics.csv"),
            "{e}"
        );
        let e = read(p, &a[..a.len() / 2]).unwrap_err().to_string();
        assert!(
            e.contains("e.zip") && e.contains("not a zip archive"),
            "{e}"
        );
    }

    #[test]
    fn names_that_could_leave_the_folder_are_refused() {
        for bad in ["", "/etc/x", "a/../b", "a//b", "./a", "a\\b", "c:x", "a/"] {
            assert!(!is_safe_name(bad), "{bad}");
            let m = BTreeMap::from([(bad.to_string(), Vec::new())]);
            assert!(write(Path::new("e.zip"), &m).is_err(), "{bad}");
        }
        let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
        zip.start_file("../up", options()).unwrap();
        zip.write_all(b"x").unwrap();
        let a = zip.finish().unwrap().into_inner();
        let e = read(Path::new("e.zip"), &a).unwrap_err().to_string();
        assert!(e.contains("`../up`"), "{e}");
        assert!(is_safe_name("runs/x__L4-trained__s100/config.toml"));
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_the_reader(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
            let _ = read(Path::new("e.zip"), &bytes);
        }

        #[test]
        fn damaged_archives_never_panic_the_reader(at in 0usize..4096, xor in 1u8..=255, cut in 0usize..4096) {
            let mut a = write(Path::new("e.zip"), &files()).unwrap();
            let n = a.len();
            a[at % n] ^= xor;
            a.truncate(n - cut % n);
            let _ = read(Path::new("e.zip"), &a);
        }
    }
}
