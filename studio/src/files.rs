//! Files written whole or not at all: one file by a temporary beside it, a set of files by
//! a staging directory beside their directory, so a refused or killed command never leaves
//! a partial file where a finished one belongs.

use crate::error::Error;
use std::path::{Path, PathBuf};

/// Writes a file whole or not at all: into a temporary beside it, then renamed over it.
pub fn write_whole(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), Error> {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let temporary = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let written =
        std::fs::write(&temporary, bytes).and_then(|()| std::fs::rename(&temporary, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    written.map_err(Error::io("write", path))
}

/// Files written into a hidden directory beside their destination, then moved into it
/// together: a command that fails part-way leaves the destination as it was. The staging
/// directory is removed when the set is dropped, committed or not.
pub struct Staged {
    staging: PathBuf,
    out: PathBuf,
    names: Vec<String>,
}

impl Staged {
    /// A set of files for the directory `out` (made, with its parents, on commit).
    pub fn new(out: &Path) -> Result<Staged, Error> {
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(Error::io("create", &parent))?;
        let leaf = out
            .file_name()
            .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        let staging = parent.join(format!(".{leaf}.partial-{}", std::process::id()));
        std::fs::create_dir_all(&staging).map_err(Error::io("create", &staging))?;
        Ok(Staged {
            staging,
            out: out.to_owned(),
            names: Vec::new(),
        })
    }

    /// Where the file `name` is written before the commit, for a writer that takes a path
    /// (a figure); the file counts once it is [`Staged::add`]ed.
    pub fn path(&self, name: &str) -> PathBuf {
        self.staging.join(name)
    }

    /// Counts the file `name`, written at [`Staged::path`].
    pub fn add(&mut self, name: &str) {
        self.names.push(name.to_owned());
    }

    /// Writes the file `name` and counts it.
    pub fn write(&mut self, name: &str, bytes: impl AsRef<[u8]>) -> Result<(), Error> {
        let path = self.path(name);
        std::fs::write(&path, bytes).map_err(Error::io("write", &path))?;
        self.add(name);
        Ok(())
    }

    /// Moves every file into the destination; returns their paths there.
    pub fn commit(self) -> Result<Vec<PathBuf>, Error> {
        std::fs::create_dir_all(&self.out).map_err(Error::io("create", &self.out))?;
        self.names
            .iter()
            .map(|name| {
                let target = self.out.join(name);
                std::fs::rename(self.staging.join(name), &target)
                    .map_err(Error::io("move into place", &target))
                    .map(|()| target)
            })
            .collect()
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        // Empty after a commit; a partial set when the command failed.
        let _ = std::fs::remove_dir_all(&self.staging);
    }
}
