//! Writing a set of output files all-or-nothing: every file is rendered in memory, written to a
//! hidden temporary name in the output directory, and only renamed into place once all of them
//! were written, so an interrupted or failed run never leaves a half-written map.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::CliError;

/// Files to be written into one directory.
#[derive(Debug, Default)]
pub struct OutputSet {
    files: Vec<(String, Vec<u8>)>,
}

impl OutputSet {
    /// Adds a file (name relative to the output directory).
    pub fn add(&mut self, name: &str, bytes: Vec<u8>) {
        self.files.push((name.to_string(), bytes));
    }

    /// Names of the files, in the order added.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.files.iter().map(|(n, _)| n.as_str())
    }

    /// Refuses to overwrite any of `inputs` with an output.
    pub fn check_not_inputs(&self, dir: &Path, inputs: &[&Path]) -> Result<(), CliError> {
        for (name, _) in &self.files {
            let out = dir.join(name);
            for input in inputs {
                if same_file(&out, input) {
                    return Err(CliError::Usage(format!(
                        "output {} would overwrite the input file {}",
                        out.display(),
                        input.display()
                    )));
                }
            }
        }
        Ok(())
    }

    /// Writes every file into `dir` (created if missing) atomically as described above.
    /// Returns the final paths.
    pub fn commit(self, dir: &Path) -> Result<Vec<PathBuf>, CliError> {
        if dir.exists() && !dir.is_dir() {
            return Err(CliError::file(dir, "output directory is an existing file"));
        }
        fs::create_dir_all(dir)
            .map_err(|e| CliError::file(dir, format!("cannot create output directory: {e}")))?;
        let pid = std::process::id();
        let mut temps: Vec<(PathBuf, PathBuf)> = Vec::new();
        for (name, bytes) in &self.files {
            let target = dir.join(name);
            let temp = dir.join(format!(".{name}.tmp-{pid}"));
            if let Err(e) = write_file(&temp, bytes) {
                let _ = fs::remove_file(&temp);
                cleanup(&temps);
                return Err(CliError::file(&target, format!("cannot write output: {e}")));
            }
            temps.push((temp, target));
        }
        let mut done = Vec::new();
        for (temp, target) in &temps {
            if let Err(e) = fs::rename(temp, target) {
                cleanup(&temps);
                return Err(CliError::file(
                    target,
                    format!("cannot move output into place: {e}"),
                ));
            }
            done.push(target.clone());
        }
        Ok(done)
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

fn cleanup(temps: &[(PathBuf, PathBuf)]) {
    for (temp, _) in temps {
        let _ = fs::remove_file(temp);
    }
}

/// Whether two paths name the same file (by canonical path when both exist, else textually).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (fs::canonicalize(a), fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => {
            // `a` may not exist yet: compare its canonical parent + name with `b`.
            let canon = |p: &Path| -> Option<PathBuf> {
                let parent = p
                    .parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
                Some(fs::canonicalize(parent).ok()?.join(p.file_name()?))
            };
            matches!((canon(a), canon(b)), (Some(x), Some(y)) if x == y)
        }
    }
}
