//! Reading task files and writing outputs without losing anything.

use std::io;
use std::path::{Path, PathBuf};

/// Expand files and directories (recursively, `*.task`, sorted) into files.
pub(crate) fn collect(paths: &[PathBuf]) -> io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            walk(p, &mut out)?;
        } else if p.exists() {
            out.push(p.clone());
        } else {
            return Err(io::Error::new(
                io::ErrorKind::NotFound,
                format!("{}: no such file or directory", p.display()),
            ));
        }
    }
    Ok(out)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> io::Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "task") {
            out.push(p);
        }
    }
    Ok(())
}

/// Write a file atomically: a temporary file beside it, then a rename, so a
/// reader never sees a partial file and a failed write leaves the old one.
pub(crate) fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.writer().write_all(contents)?;
    f.commit()
}

/// A file written as a stream and published atomically: the data goes to a
/// temporary file beside the target, [`AtomicFile::commit`] renames it over the
/// target; dropped without a commit, the temporary file is removed and the
/// target is untouched.
pub(crate) struct AtomicFile {
    tmp: std::path::PathBuf,
    path: std::path::PathBuf,
    file: Option<io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    pub(crate) fn create(path: &Path) -> io::Result<AtomicFile> {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = path.file_name().ok_or_else(|| {
            io::Error::new(io::ErrorKind::InvalidInput, "output path has no file name")
        })?;
        let tmp = dir.join(format!(
            ".{}.tmp{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        let file = std::fs::File::create(&tmp)?;
        Ok(AtomicFile {
            tmp,
            path: path.to_path_buf(),
            file: Some(io::BufWriter::new(file)),
        })
    }

    pub(crate) fn writer(&mut self) -> &mut dyn io::Write {
        self.file.as_mut().expect("open until committed")
    }

    pub(crate) fn commit(mut self) -> io::Result<()> {
        use io::Write;
        let mut f = self.file.take().expect("open until committed");
        f.flush()?;
        drop(f);
        std::fs::rename(&self.tmp, &self.path)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() || self.tmp.exists() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
