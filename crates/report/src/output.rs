//! Committing a run's outputs all-or-nothing.
//!
//! A run renders every artifact in memory first ([`OutputSet`]). [`OutputDir::lock`] takes an
//! exclusive lock on the output folder (an OS file lock on `.gtd.lock`, released by the kernel
//! when the process dies, so a killed run never leaves a stale lock), finishes or discards what
//! a killed run left behind, and [`OutputDir::commit`] then
//!
//! 1. writes every artifact to a hidden temporary name `.NAME.gtd-tmp-PID` and syncs it; a
//!    failure here deletes the temporaries and leaves the folder as it was;
//! 2. writes the journal `.gtd-commit` (temporary name, synced, renamed into place: it exists
//!    complete or not at all) listing the renames and the removals of outputs of an earlier run
//!    that this run does not produce;
//! 3. applies the journal, writes the manifest `.gtd-manifest` (the names of the current set)
//!    and deletes the journal.
//!
//! A process killed before step 2 completes leaves only temporaries, which the next lock
//! removes: the old set stands. Killed after it, the next lock (any later `gtd` command on the
//! folder) rolls the journal forward: the new set stands. Either way the folder then holds
//! exactly one run's complete outputs, and nothing else of gtd's but the hidden manifest (and
//! the lock file while a run holds it).

use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::ReportError;

/// Name of the lock file in an output folder.
pub const LOCK_FILE: &str = ".gtd.lock";
/// Name of the commit journal (present only while a commit is applied, or after a kill).
pub const JOURNAL_FILE: &str = ".gtd-commit";
/// Name of the manifest: the names of the outputs of the last committed run.
pub const MANIFEST_FILE: &str = ".gtd-manifest";
/// Marker in the names of temporary files.
const TEMP_MARKER: &str = ".gtd-tmp-";

/// Every file name `gtd detect` has ever written into an output folder: removed when a run
/// does not produce it, also in a folder written before manifests existed.
pub const KNOWN_OUTPUTS: [&str; 13] = [
    "graspability_map.ply",
    "graspable_points.csv",
    "report.json",
    "curvature_map.ply",
    "targets.csv",
    "targets.json",
    "voxels.csv",
    "voxels.json",
    "graspability_top.png",
    "graspability_oblique.png",
    "curvature_top.png",
    "view.html",
    "summary.json",
];

/// One output file: a name inside the output folder and its bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Artifact {
    /// File name (no directory part, not starting with `.`).
    pub name: String,
    /// Content.
    pub bytes: Vec<u8>,
}

/// The outputs of one run, in memory, in the order added. A later sink (an MCAP recording, a
/// ROS bag) adds its artifacts here and is committed with the rest.
///
/// ```rust
/// let mut set = gtd_report::OutputSet::default();
/// set.add("a.txt", b"one".to_vec());
/// set.add("a.txt", b"two".to_vec()); // replaces
/// assert_eq!(set.get("a.txt"), Some(&b"two"[..]));
/// assert_eq!(set.names().collect::<Vec<_>>(), ["a.txt"]);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct OutputSet {
    artifacts: Vec<Artifact>,
}

impl OutputSet {
    /// Adds (or replaces) the artifact `name`.
    pub fn add(&mut self, name: impl Into<String>, bytes: Vec<u8>) {
        let name = name.into();
        match self.artifacts.iter_mut().find(|a| a.name == name) {
            Some(a) => a.bytes = bytes,
            None => self.artifacts.push(Artifact { name, bytes }),
        }
    }
    /// Adds every artifact of `other` (replacing same-named ones).
    pub fn extend(&mut self, other: OutputSet) {
        for a in other.artifacts {
            self.add(a.name, a.bytes);
        }
    }
    /// Names in the order added.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.artifacts.iter().map(|a| a.name.as_str())
    }
    /// The bytes of `name`.
    pub fn get(&self, name: &str) -> Option<&[u8]> {
        self.artifacts
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.bytes.as_slice())
    }
    /// The artifacts.
    pub fn artifacts(&self) -> &[Artifact] {
        &self.artifacts
    }
    /// Number of artifacts.
    pub fn len(&self) -> usize {
        self.artifacts.len()
    }
    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.artifacts.is_empty()
    }
}

/// How a commit treats outputs of an earlier run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommitMode {
    /// The folder ends holding exactly this set (`gtd detect`, `gtd demo`): outputs of an
    /// earlier run that this one does not produce are removed.
    Replace,
    /// Add or replace these files, keep the rest (`gtd render`, `gtd view`).
    Add,
}

/// An output folder locked for this process.
///
/// Dropping it removes the lock file and releases the lock, and removes the folder if this
/// value created it and it is still empty: a failed run into a new folder leaves nothing
/// behind, a finished one its outputs and the hidden manifest.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    // Held for the lifetime of the value; the kernel releases the lock when it is closed.
    lock: Option<File>,
    created_dir: bool,
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        // Unlinked while still held: a process that opened it before cannot have the lock
        // yet, one that opens the path afterwards gets a fresh file.
        let _ = fs::remove_file(self.dir.join(LOCK_FILE));
        drop(self.lock.take());
        if self.created_dir {
            // Only succeeds when empty.
            let _ = fs::remove_dir(&self.dir);
        }
    }
}

fn io_err(path: &Path, what: &str) -> impl FnOnce(std::io::Error) -> ReportError {
    let path = path.to_path_buf();
    let what = what.to_string();
    move |source| ReportError::Io { path, what, source }
}

impl OutputDir {
    /// Creates `dir` if needed, takes its lock and cleans up after a killed run (rolls an
    /// interrupted commit forward, removes stale temporary files).
    ///
    /// # Errors
    /// [`ReportError::Locked`] when another process holds the folder, [`ReportError::Io`]
    /// naming the file otherwise.
    pub fn lock(dir: &Path) -> Result<Self, ReportError> {
        if dir.exists() && !dir.is_dir() {
            return Err(ReportError::NotADirectory {
                path: dir.to_path_buf(),
            });
        }
        let created_dir = !dir.exists();
        fs::create_dir_all(dir).map_err(io_err(dir, "cannot create the output folder"))?;
        let lock_path = dir.join(LOCK_FILE);
        let mut lock = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(io_err(&lock_path, "cannot open the lock file"))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = lock.read_to_string(&mut holder);
                return Err(ReportError::Locked {
                    dir: dir.to_path_buf(),
                    holder: holder.trim().to_string(),
                });
            }
            Err(fs::TryLockError::Error(e)) => {
                return Err(io_err(&lock_path, "cannot lock")(e));
            }
        }
        // Record who holds it, for the message a concurrent run prints.
        let _ = lock.set_len(0);
        let _ = write!(lock, "pid {}", std::process::id());
        let out = OutputDir {
            dir: dir.to_path_buf(),
            lock: Some(lock),
            created_dir,
        };
        out.recover()?;
        Ok(out)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Names of the last committed set (from the manifest; empty without one).
    pub fn manifest(&self) -> BTreeSet<String> {
        fs::read_to_string(self.dir.join(MANIFEST_FILE))
            .map(|t| t.lines().map(str::to_string).collect())
            .unwrap_or_default()
    }

    /// Rolls an interrupted commit forward and removes stale temporary files.
    fn recover(&self) -> Result<(), ReportError> {
        let journal_path = self.dir.join(JOURNAL_FILE);
        if journal_path.is_file() {
            let text = fs::read_to_string(&journal_path)
                .map_err(io_err(&journal_path, "cannot read the commit journal"))?;
            let journal = Journal::parse(&text).ok_or_else(|| ReportError::Corrupt {
                path: journal_path.clone(),
                message: "unreadable commit journal (delete it to keep the files as they are)"
                    .into(),
            })?;
            self.apply(&journal)?;
        }
        let entries = fs::read_dir(&self.dir).map_err(io_err(&self.dir, "cannot list"))?;
        for entry in entries.flatten() {
            let name = entry.file_name();
            let name = name.to_string_lossy();
            // `.NAME.gtd-tmp-PID`, and `.NAME.tmp-PID` of versions before this crate.
            let stale = name.starts_with('.')
                && is_temp_name(&name)
                && entry.file_type().is_ok_and(|t| t.is_file());
            if stale {
                let _ = fs::remove_file(entry.path());
            }
        }
        Ok(())
    }

    fn apply(&self, journal: &Journal) -> Result<(), ReportError> {
        for (temp, name) in &journal.renames {
            let (from, to) = (self.dir.join(temp), self.dir.join(name));
            if from.exists() {
                fs::rename(&from, &to).map_err(io_err(&to, "cannot move the output into place"))?;
            }
        }
        for name in &journal.removals {
            let path = self.dir.join(name);
            match fs::remove_file(&path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(&path, "cannot remove the old output")(e)),
            }
        }
        let mut manifest = String::new();
        for name in &journal.manifest {
            manifest.push_str(name);
            manifest.push('\n');
        }
        self.write_atomic(MANIFEST_FILE, manifest.as_bytes())?;
        sync_dir(&self.dir);
        let journal_path = self.dir.join(JOURNAL_FILE);
        fs::remove_file(&journal_path).or_else(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Ok(())
            } else {
                Err(io_err(&journal_path, "cannot remove the commit journal")(e))
            }
        })?;
        sync_dir(&self.dir);
        Ok(())
    }

    fn temp_name(name: &str) -> String {
        format!(".{name}{TEMP_MARKER}{}", std::process::id())
    }

    fn write_atomic(&self, name: &str, bytes: &[u8]) -> Result<(), ReportError> {
        let temp = self.dir.join(Self::temp_name(name));
        let target = self.dir.join(name);
        write_synced(&temp, bytes).map_err(|e| {
            let _ = fs::remove_file(&temp);
            io_err(&target, "cannot write")(e)
        })?;
        fs::rename(&temp, &target).map_err(io_err(&target, "cannot move into place"))
    }

    /// Commits `set` into the folder as described in the module documentation. `inputs` are
    /// the files the run read: an output that would overwrite one is refused before anything
    /// is written. Returns the paths of the committed files.
    ///
    /// # Errors
    /// [`ReportError::BadName`], [`ReportError::WouldOverwriteInput`], [`ReportError::Io`];
    /// on any error before the journal is in place the folder is unchanged.
    pub fn commit(
        &self,
        set: &OutputSet,
        mode: CommitMode,
        inputs: &[&Path],
    ) -> Result<Vec<PathBuf>, ReportError> {
        for a in set.artifacts() {
            check_name(&a.name)?;
            let target = self.dir.join(&a.name);
            if target.is_dir() {
                return Err(ReportError::Io {
                    path: target,
                    what: "an output name is taken by a directory".into(),
                    source: std::io::Error::from(std::io::ErrorKind::IsADirectory),
                });
            }
        }
        check_not_inputs(&self.dir, set.names(), inputs)?;

        let mut renames = Vec::with_capacity(set.len());
        for a in set.artifacts() {
            let temp = Self::temp_name(&a.name);
            let temp_path = self.dir.join(&temp);
            if let Err(e) = write_synced(&temp_path, &a.bytes) {
                let _ = fs::remove_file(&temp_path);
                for (t, _) in &renames {
                    let _ = fs::remove_file(self.dir.join(t));
                }
                return Err(io_err(&self.dir.join(&a.name), "cannot write the output")(
                    e,
                ));
            }
            renames.push((temp, a.name.clone()));
        }
        let new: BTreeSet<String> = set.names().map(str::to_string).collect();
        let old = self.manifest();
        let (removals, manifest) = match mode {
            CommitMode::Replace => {
                let removals: Vec<String> = old
                    .iter()
                    .map(String::as_str)
                    .chain(KNOWN_OUTPUTS)
                    .filter(|n| !new.contains(*n) && self.dir.join(n).is_file())
                    .map(str::to_string)
                    .collect::<BTreeSet<_>>()
                    .into_iter()
                    .collect();
                (removals, new.clone())
            }
            CommitMode::Add => (Vec::new(), old.union(&new).cloned().collect()),
        };
        let journal = Journal {
            renames,
            removals,
            manifest: manifest.into_iter().collect(),
        };
        if let Err(e) = self.write_atomic(JOURNAL_FILE, journal.to_text().as_bytes()) {
            for (t, _) in &journal.renames {
                let _ = fs::remove_file(self.dir.join(t));
            }
            return Err(e);
        }
        sync_dir(&self.dir);
        self.apply(&journal)?;
        Ok(set.names().map(|n| self.dir.join(n)).collect())
    }
}

/// `.NAME.gtd-tmp-PID` or (older versions) `.NAME.tmp-PID`.
fn is_temp_name(name: &str) -> bool {
    [TEMP_MARKER, ".tmp-"].iter().any(|marker| {
        name.rsplit_once(marker)
            .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// The commit journal: renames (temporary → final), removals, the new manifest.
#[derive(Debug, PartialEq)]
struct Journal {
    renames: Vec<(String, String)>,
    removals: Vec<String>,
    manifest: Vec<String>,
}

impl Journal {
    const MAGIC: &'static str = "gtd-commit 1";

    fn to_text(&self) -> String {
        let mut s = format!("{}\n", Self::MAGIC);
        for (t, n) in &self.renames {
            s.push_str(&format!("rename\t{t}\t{n}\n"));
        }
        for n in &self.removals {
            s.push_str(&format!("remove\t{n}\n"));
        }
        for n in &self.manifest {
            s.push_str(&format!("keep\t{n}\n"));
        }
        s.push_str("end\n");
        s
    }

    fn parse(text: &str) -> Option<Journal> {
        let mut lines = text.lines();
        if lines.next()? != Self::MAGIC {
            return None;
        }
        let mut j = Journal {
            renames: Vec::new(),
            removals: Vec::new(),
            manifest: Vec::new(),
        };
        let mut ended = false;
        for line in lines {
            let parts: Vec<&str> = line.split('\t').collect();
            let plain = |s: &str| check_name(s).is_ok() || s.contains(TEMP_MARKER);
            match parts.as_slice() {
                ["rename", t, n] if plain(t) && plain(n) => {
                    j.renames.push(((*t).into(), (*n).into()));
                }
                ["remove", n] if plain(n) => j.removals.push((*n).into()),
                ["keep", n] if plain(n) => j.manifest.push((*n).into()),
                ["end"] => ended = true,
                _ => return None,
            }
        }
        ended.then_some(j)
    }
}

/// Output names are plain file names: no directory part, no control characters, and not
/// hidden (the folder's own `.gtd*` files are hidden).
fn check_name(name: &str) -> Result<(), ReportError> {
    let ok = !name.is_empty()
        && !name.starts_with('.')
        && !name.contains(['/', '\\'])
        && !name.chars().any(char::is_control);
    if ok {
        Ok(())
    } else {
        Err(ReportError::BadName { name: name.into() })
    }
}

/// Refuses to write any of `names` in `dir` over one of `inputs`.
///
/// # Errors
/// [`ReportError::WouldOverwriteInput`] naming both files.
pub fn check_not_inputs<'a>(
    dir: &Path,
    names: impl IntoIterator<Item = &'a str>,
    inputs: &[&Path],
) -> Result<(), ReportError> {
    for name in names {
        let out = dir.join(name);
        for input in inputs {
            if same_file(&out, input) {
                return Err(ReportError::WouldOverwriteInput {
                    output: out,
                    input: input.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// Makes renames in `dir` durable (best effort: not every file system supports it).
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Whether two paths name the same file (by canonical path when both exist; a path that does
/// not exist yet by its canonical parent and name).
pub fn same_file(a: &Path, b: &Path) -> bool {
    fn canon(p: &Path) -> Option<PathBuf> {
        if let Ok(c) = fs::canonicalize(p) {
            return Some(c);
        }
        let parent = p
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        Some(fs::canonicalize(parent).ok()?.join(p.file_name()?))
    }
    matches!((canon(a), canon(b)), (Some(x), Some(y)) if x == y)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn journal_round_trips_and_partial_text_is_refused() {
        let j = Journal {
            renames: vec![(".a.gtd-tmp-1".into(), "a".into())],
            removals: vec!["b.png".into()],
            manifest: vec!["a".into()],
        };
        let text = j.to_text();
        assert_eq!(Journal::parse(&text), Some(j));
        assert_eq!(Journal::parse(text.trim_end_matches("end\n")), None);
        assert_eq!(Journal::parse("rename\t../x\ty\nend\n"), None);
        assert_eq!(
            Journal::parse("gtd-commit 1\nremove\t../../etc/passwd\nend\n"),
            None
        );
    }

    #[test]
    fn names_must_be_plain() {
        for bad in ["", ".hidden", "a/b", "..", "x\ny", "a\\b"] {
            assert!(check_name(bad).is_err(), "{bad:?}");
        }
        assert!(check_name("graspability_map.ply").is_ok());
    }

    proptest! {
        #[test]
        fn any_plain_name_set_round_trips_through_the_journal(
            names in proptest::collection::btree_set("[a-z][a-z0-9_.]{0,12}", 0..8)
        ) {
            let names: Vec<String> = names.into_iter().collect();
            let j = Journal {
                renames: names.iter().map(|n| (format!(".{n}{TEMP_MARKER}7"), n.clone())).collect(),
                removals: names.clone(),
                manifest: names,
            };
            prop_assert_eq!(Journal::parse(&j.to_text()), Some(j));
        }
    }
}
