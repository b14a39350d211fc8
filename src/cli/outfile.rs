//! Output files reserved before the work starts and written atomically
//! (issue 15, item 6).
//!
//! [`OutFile::reserve`] creates a temporary file next to the target
//! (`.NAME.PID.tmp` in the same directory), so a missing directory or a
//! read-only one fails before any work is done; [`OutFile::commit`] writes
//! the bytes and renames the temporary file over the target, so a reader
//! never sees a half-written file and a failed run leaves none behind
//! (dropping an uncommitted [`OutFile`] removes its temporary file).
//!
//! A command with several outputs reserves all of them first
//! ([`reserve_all`]), then works, then commits them. Logs written while the
//! run goes on (MCAP) are not staged this way: they are created before the
//! work starts, after every [`OutFile`] is reserved, and are readable after
//! a hard kill (docs/foxglove.md).

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::{CliError, CliResult};

/// An output file reserved (its temporary file exists) and not yet written.
#[derive(Debug)]
pub struct OutFile {
    target: PathBuf,
    tmp: PathBuf,
    file: Option<File>,
}

impl OutFile {
    /// Reserves `target`: creates the temporary file next to it. Fails with
    /// the target's path when its directory does not exist or is not
    /// writable, or when the target is a directory.
    pub fn reserve(target: &Path) -> CliResult<Self> {
        let name = target
            .file_name()
            .ok_or_else(|| CliError::Usage(format!("{}: not a file name", target.display())))?;
        if target.is_dir() {
            return Err(CliError::Usage(format!(
                "{}: is a directory, not an output file",
                target.display()
            )));
        }
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".{}.tmp", std::process::id()));
        let tmp = dir.join(tmp_name);
        let file = File::create(&tmp).map_err(|e| CliError::io(target.display().to_string(), e))?;
        Ok(Self {
            target: target.to_path_buf(),
            tmp,
            file: Some(file),
        })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Writes `bytes` and renames the temporary file over the target.
    pub fn commit(mut self, bytes: &[u8]) -> CliResult {
        let err = |e| CliError::io(self.target.display().to_string(), e);
        if let Some(mut f) = self.file.take() {
            f.write_all(bytes).map_err(err)?;
            f.flush().map_err(err)?;
        }
        std::fs::rename(&self.tmp, &self.target).map_err(err)?;
        // Renamed: nothing left for Drop to remove.
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Drop for OutFile {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            self.file.take();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Reserves every given path (in order), before any work: the first that
/// cannot be reserved is the error, and the ones reserved before it are
/// released.
pub fn reserve_all<const N: usize>(paths: [Option<&Path>; N]) -> CliResult<[Option<OutFile>; N]> {
    let mut out: [Option<OutFile>; N] = std::array::from_fn(|_| None);
    for (slot, p) in out.iter_mut().zip(paths) {
        if let Some(p) = p {
            *slot = Some(OutFile::reserve(p)?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("shoal-outfile-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn commit_renames_and_drop_cleans_up() {
        let d = scratch("commit");
        let a = d.join("a.txt");
        let f = OutFile::reserve(&a).unwrap();
        assert!(!a.exists());
        f.commit(b"hello").unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"hello");
        let b = d.join("b.txt");
        drop(OutFile::reserve(&b).unwrap());
        assert!(!b.exists());
        // Only a.txt is left: no temporary files.
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_bad_path_fails_before_anything_is_left() {
        let d = scratch("bad");
        let ok = d.join("ok.csv");
        let bad = d.join("missing").join("x.png");
        let e = reserve_all([Some(ok.as_path()), Some(bad.as_path())]).unwrap_err();
        assert!(e.to_string().contains("missing/x.png"), "{e}");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
        assert!(OutFile::reserve(&d).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
