//! Reading inputs within bounds, and writing outputs without losing anything.

use std::io;
use std::path::{Path, PathBuf};

/// The largest input taskframe reads: a task, a robot description, a
/// manifest, a report, an artifact (64 MiB; the shipped files are under
/// 100 KB, a 10⁶-case report about 400 MB is written, never read whole by
/// a person's task). A larger file is a clear error, not an allocation.
pub(crate) const MAX_INPUT_BYTES: u64 = 64 << 20;

/// What an input may be besides a regular file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Input {
    /// A file the user named on the command line: a pipe or `/dev/stdin`
    /// is read (bounded), as `cat` would.
    Given,
    /// A file another file names (a task's robot description, a manifest's
    /// tasks, a report's task files): a regular file only. A FIFO would block
    /// the reader until someone writes to it, a device (`/dev/zero`) never
    /// ends, a directory has no text.
    Named,
}

/// Read an input: opened without blocking (a FIFO named where a file
/// belongs answers at once), checked to be a regular file when `kind` is
/// [`Input::Named`], and read up to [`MAX_INPUT_BYTES`]. Errors say what the
/// file is (`is a FIFO, not a regular file`) or how large it is, in an
/// `io::Error` the callers already show with the path.
pub(crate) fn read_input(path: &Path, kind: Input) -> io::Result<Vec<u8>> {
    use io::Read;
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    if kind == Input::Named {
        std::os::unix::fs::OpenOptionsExt::custom_flags(&mut opts, libc::O_NONBLOCK);
    }
    let file = opts.open(path)?;
    let meta = file.metadata()?;
    if meta.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "is a directory, not a file",
        ));
    }
    if kind == Input::Named && !meta.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("is {}, not a regular file", special_kind(&meta)),
        ));
    }
    if meta.is_file() && meta.len() > MAX_INPUT_BYTES {
        return Err(too_large(meta.len()));
    }
    let mut bytes = Vec::with_capacity(if meta.is_file() {
        meta.len() as usize
    } else {
        0
    });
    file.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read_input`] as UTF-8 text.
pub(crate) fn read_input_string(path: &Path, kind: Input) -> io::Result<String> {
    String::from_utf8(read_input(path, kind)?).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

/// How many files [`read_named_cached`] keeps.
const CACHED_FILES: usize = 16;

/// Files read by [`read_named_cached`]: path, (modification time, length)
/// when read, and the text.
type Cache = Vec<(PathBuf, (std::time::SystemTime, u64), std::sync::Arc<str>)>;

static CACHE: std::sync::Mutex<Cache> = std::sync::Mutex::new(Vec::new());

/// A file a task names ([`Input::Named`]), read again only when its
/// modification time or length changed: the language server analyses a
/// document on every pause in typing, and its robot description is read
/// once, not on every keystroke. The file is looked at (`stat`) every time,
/// so an edit to it is seen at the next analysis.
pub(crate) fn read_named_cached(path: &Path) -> io::Result<std::sync::Arc<str>> {
    let meta = std::fs::metadata(path)?;
    let stamp = meta.modified().ok().map(|m| (m, meta.len()));
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(stamp) = stamp
        && let Some((_, _, text)) = cache.iter().find(|(p, s, _)| p == path && *s == stamp)
    {
        return Ok(text.clone());
    }
    drop(cache);
    let text: std::sync::Arc<str> = read_input_string(path, Input::Named)?.into();
    if let Some(stamp) = stamp {
        cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
        cache.retain(|(p, _, _)| p != path);
        if cache.len() >= CACHED_FILES {
            cache.remove(0);
        }
        cache.push((path.to_path_buf(), stamp, text.clone()));
    }
    Ok(text)
}

fn too_large(n: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::FileTooLarge,
        format!(
            "is larger than the {} MiB taskframe reads (at least {} bytes)",
            MAX_INPUT_BYTES >> 20,
            n
        ),
    )
}

/// What a file that is not a regular file is, for a message.
fn special_kind(meta: &std::fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    let _ = meta;
    "a special file"
}

/// Files found under the paths given, and what the walk passed over: links
/// to directories (not followed) and `.task` entries that are not regular
/// files (a FIFO would block the reader), each with why.
#[derive(Debug, Default)]
pub(crate) struct Collected {
    pub(crate) files: Vec<PathBuf>,
    pub(crate) skipped: Vec<(PathBuf, &'static str)>,
}

/// Expand files and directories (recursively, `*.task`, sorted) into files.
/// The walk (walkdir) does not follow a symbolic link to a directory: a link
/// to `..` or to `/` would walk without end or through the whole disk; such
/// links are listed in [`Collected::skipped`], as are `.task` entries that
/// are not regular files. A link to a file is linted as the file. A path
/// given on the command line is taken as given, link or not.
pub(crate) fn collect(paths: &[PathBuf]) -> io::Result<Collected> {
    let mut out = Collected::default();
    for p in paths {
        if p.is_dir() {
            walk(p, &mut out)?;
        } else if p.exists() {
            out.files.push(p.clone());
        } else {
            return Err(io::Error::new(
                io::ErrorKind::NotFound,
                format!("{}: no such file or directory", p.display()),
            ));
        }
    }
    Ok(out)
}

fn walk(dir: &Path, out: &mut Collected) -> io::Result<()> {
    let walker = walkdir::WalkDir::new(dir)
        .follow_links(false)
        .sort_by_file_name();
    for entry in walker {
        let entry = entry.map_err(|e| {
            let path = e
                .path()
                .map(|p| p.display().to_string())
                .unwrap_or_default();
            io::Error::other(format!("{path}: {e}"))
        })?;
        let path = entry.path();
        if entry.depth() == 0 {
            continue;
        }
        if entry.path_is_symlink() {
            if path.is_dir() {
                out.skipped.push((
                    path.to_path_buf(),
                    "a link to a directory, not followed (name it to lint what it holds)",
                ));
                continue;
            }
        } else if entry.file_type().is_dir() {
            continue;
        }
        if path.extension().is_some_and(|e| e == "task") {
            if path.is_file() {
                out.files.push(path.to_path_buf());
            } else {
                out.skipped.push((
                    path.to_path_buf(),
                    "not a regular file, not read (name it to lint it)",
                ));
            }
        }
    }
    Ok(())
}

/// Write a file safely ([`AtomicFile`]): a reader never sees a partial
/// file, a failed write leaves the old one, and a target that is not a
/// regular file is written, not replaced.
pub(crate) fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.writer().write_all(contents)?;
    f.commit()
}

/// Where an output goes, decided before anything is written.
enum Target {
    /// A regular file (or none yet) at this path, after symlinks: written
    /// through a temporary file beside it and renamed over it.
    Regular(PathBuf),
    /// Something that is not a regular file (`/dev/stdout`, a FIFO, a device
    /// node): opened and written in place; renaming over it would replace it.
    Special(PathBuf),
}

/// What `path` is once symlinks are followed. A symlink is written through
/// (its target replaced, the link kept); a dangling one creates its target.
fn target(path: &Path) -> io::Result<Target> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(Target::Regular(std::fs::canonicalize(path)?)),
        Ok(m) if m.is_dir() => Err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "is a directory",
        )),
        Ok(_) => Ok(Target::Special(path.to_path_buf())),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            match std::fs::symlink_metadata(path) {
                // a dangling symlink: the file it names
                Ok(m) if m.file_type().is_symlink() => {
                    let to = std::fs::read_link(path)?;
                    let to = match (to.is_relative(), path.parent()) {
                        (true, Some(dir)) => dir.join(to),
                        _ => to,
                    };
                    Ok(Target::Regular(to))
                }
                _ => Ok(Target::Regular(path.to_path_buf())),
            }
        }
        Err(e) => Err(e),
    }
}

/// The mode the published file gets: a replaced file keeps its own; a new
/// one gets what any tool's would, 0666 less the umask (the kernel applies
/// the umask at creation), not the temporary file's private 0600.
#[cfg(unix)]
fn permissions_for(path: &Path) -> std::fs::Permissions {
    match std::fs::metadata(path) {
        Ok(m) => m.permissions(),
        Err(_) => std::os::unix::fs::PermissionsExt::from_mode(0o666),
    }
}

/// The directory a regular target's temporary file goes in.
fn dir_of(path: &Path) -> &Path {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// The temporary files of unfinished writes, removed by
/// [`remove_temporaries`] when the process is interrupted.
static TEMPORARIES: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

/// Remove the temporary files (and folders) of every write not yet
/// committed, and hold the list until the process ends: the CLI calls this
/// on SIGINT and SIGTERM before it dies of the signal. Holding it, no other
/// thread creates a temporary file after the clean-up ([`AtomicFile::create`]
/// takes the list first) or is half-way through publishing a set of them
/// ([`commit_all`] holds it while it renames): an interrupted command leaves
/// no `.name.XXXXXX.tmp` beside its outputs, and its reports are the old set
/// or the new one.
pub(crate) fn remove_temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    let mut list = temporaries();
    for p in list.drain(..) {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(p);
        } else {
            let _ = std::fs::remove_file(p);
        }
    }
    list
}

/// A file written as a stream and published atomically.
///
/// For a regular target (or a new file) the data goes to a temporary file
/// created beside the target with `O_EXCL` and a random name (`tempfile`),
/// and [`AtomicFile::commit`] flushes it, `fsync`s it and renames it over the
/// target; dropped without a commit, the temporary file is removed and the
/// target is untouched. A symlinked target is written through: the file it
/// names is replaced, the link stays. A target that is not a regular file
/// (`/dev/stdout`, a FIFO, a device node) is opened and written directly,
/// never replaced.
pub(crate) struct AtomicFile {
    kind: Kind,
}

enum Kind {
    Temp {
        file: io::BufWriter<tempfile::NamedTempFile>,
        tmp: PathBuf,
        path: PathBuf,
    },
    Direct(io::BufWriter<std::fs::File>),
    Done,
}

impl AtomicFile {
    pub(crate) fn create(path: &Path) -> io::Result<AtomicFile> {
        if path.file_name().is_none() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "output path has no file name",
            ));
        }
        let kind = match target(path)? {
            Target::Special(p) => {
                let f = std::fs::OpenOptions::new().write(true).open(p)?;
                Kind::Direct(io::BufWriter::new(f))
            }
            Target::Regular(p) => {
                let name = p.file_name().unwrap_or_default().to_string_lossy();
                let prefix = format!(".{name}.");
                let mut builder = tempfile::Builder::new();
                builder.prefix(&prefix).suffix(".tmp");
                #[cfg(unix)]
                builder.permissions(permissions_for(&p));
                // created under the list's lock: after an interrupt's
                // clean-up no temporary file is made
                let mut list = temporaries();
                let tmp = builder.tempfile_in(dir_of(&p))?;
                let tmp_path = tmp.path().to_path_buf();
                list.push(tmp_path.clone());
                drop(list);
                Kind::Temp {
                    file: io::BufWriter::new(tmp),
                    tmp: tmp_path,
                    path: p,
                }
            }
        };
        Ok(AtomicFile { kind })
    }

    pub(crate) fn writer(&mut self) -> &mut dyn io::Write {
        match &mut self.kind {
            Kind::Temp { file, .. } => file,
            Kind::Direct(f) => f,
            // commit consumes the file, so nothing writes after it
            Kind::Done => unreachable!("written after commit"),
        }
    }

    pub(crate) fn commit(self) -> io::Result<()> {
        commit_all(vec![self])
    }

    /// Flushed and on disk, not yet renamed over the target.
    fn prepare(mut self) -> io::Result<Prepared> {
        use io::Write;
        match std::mem::replace(&mut self.kind, Kind::Done) {
            Kind::Temp { file, tmp, path } => {
                let file = file.into_inner().map_err(|e| e.into_error());
                let file = file.and_then(|f| f.as_file().sync_all().map(|()| f));
                match file {
                    Ok(file) => Ok(Prepared::Temp { file, tmp, path }),
                    Err(e) => {
                        forget(&tmp);
                        Err(e)
                    }
                }
            }
            Kind::Direct(mut f) => f.flush().map(|()| Prepared::Done),
            Kind::Done => Ok(Prepared::Done),
        }
    }
}

/// An [`AtomicFile`] whose data is on disk.
enum Prepared {
    Temp {
        file: tempfile::NamedTempFile,
        tmp: PathBuf,
        path: PathBuf,
    },
    Done,
}

/// Publish several files as one set: each flushed and `fsync`ed first, then
/// all renamed over their targets under the temporaries' lock, so that an
/// interrupt ([`remove_temporaries`]) comes before the first rename or after
/// the last. A batch's JSON, JUnit and HTML reports are the old set or the
/// new one, never a mix. On an error before the renames nothing is
/// replaced; the temporary files are removed.
pub(crate) fn commit_all(files: Vec<AtomicFile>) -> io::Result<()> {
    let mut prepared = Vec::with_capacity(files.len());
    for f in files {
        // on an error, the files prepared so far remove themselves when dropped
        prepared.push(f.prepare()?);
    }
    let mut list = temporaries();
    let mut first = None;
    for p in prepared {
        if let Prepared::Temp { file, tmp, path } = p {
            if let Err(e) = file.persist(&path) {
                first.get_or_insert(e.error);
            }
            list.retain(|p| *p != tmp);
        }
    }
    first.map_or(Ok(()), Err)
}

/// No longer a temporary to clean up (renamed, or removed by its drop).
fn forget(tmp: &Path) {
    temporaries().retain(|p| p != tmp);
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // the NamedTempFile removes itself when dropped
        if let Kind::Temp { tmp, .. } = &self.kind {
            forget(tmp);
        }
    }
}

/// Two outputs that name one file, or an output that cannot be written:
/// found before anything runs.
#[derive(Debug)]
pub(crate) struct OutputError(pub String);

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for OutputError {}

/// Check a command's outputs (flag, path) before it runs: each directory
/// exists and takes a new file (a temporary file is created there and
/// removed), no output is a directory, and no two outputs are one file
/// (after symlinks), since the second would silently replace the first.
pub(crate) fn check_outputs(outputs: &[(&str, &Path)]) -> Result<(), OutputError> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for &(flag, p) in outputs {
        let key = match target(p) {
            Ok(Target::Special(s)) => std::fs::canonicalize(&s).unwrap_or(s),
            Ok(Target::Regular(r)) => {
                let dir = dir_of(&r);
                if !dir.is_dir() {
                    return Err(OutputError(format!(
                        "{flag} {}: the directory {} does not exist",
                        p.display(),
                        dir.display()
                    )));
                }
                if let Err(e) = tempfile::Builder::new()
                    .prefix(".taskframe-probe.")
                    .tempfile_in(dir)
                {
                    return Err(OutputError(format!(
                        "{flag} {}: cannot write in {}: {e}",
                        p.display(),
                        dir.display()
                    )));
                }
                dir.canonicalize()
                    .map(|d| d.join(r.file_name().unwrap_or_default()))
                    .unwrap_or(r)
            }
            Err(e) => return Err(OutputError(format!("{flag} {}: {e}", p.display()))),
        };
        if let Some((other, _)) = seen.iter().find(|(_, k)| *k == key) {
            return Err(OutputError(format!(
                "{other} and {flag} both write {}: give each output its own file",
                p.display()
            )));
        }
        seen.push((flag, key));
    }
    Ok(())
}

/// Whether two paths name one existing file (the same device and inode,
/// after symlinks and hard links).
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(x), Ok(y)) => {
            use std::os::unix::fs::MetadataExt;
            x.dev() == y.dev() && x.ino() == y.ino()
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        },
        _ => false,
    }
}

/// An output that would replace an input of the same command (`export
/// peg.task -o peg.task`, a report over the manifest): refused before
/// anything runs, whatever name or link it is reached by.
pub(crate) fn refuse_inputs(
    outputs: &[(&str, &Path)],
    inputs: &[impl AsRef<Path>],
) -> Result<(), OutputError> {
    for &(flag, out) in outputs {
        if let Some(input) = inputs.iter().find(|i| same_file(out, i.as_ref())) {
            return Err(OutputError(format!(
                "{flag} {}: that is {}, an input of this command: writing it would replace it",
                out.display(),
                input.as_ref().display()
            )));
        }
    }
    Ok(())
}

/// What every file taskframe exports begins with: how [`replace_dir`] tells
/// an earlier export's files from a user's.
pub(crate) const EXPORT_MARK: &[u8] = b"# Generated by taskframe";

/// Why a folder cannot be replaced by an export.
fn foreign(entry: &Path) -> Option<&'static str> {
    let Ok(meta) = std::fs::symlink_metadata(entry) else {
        return Some("unreadable");
    };
    if meta.file_type().is_symlink() {
        return Some("a symbolic link");
    }
    if !meta.is_file() {
        return Some(if meta.is_dir() {
            "a folder"
        } else {
            "not a regular file"
        });
    }
    let mut head = [0u8; EXPORT_MARK.len()];
    let read = std::fs::File::open(entry).and_then(|mut f| io::Read::read_exact(&mut f, &mut head));
    if read.is_err() || head != EXPORT_MARK {
        return Some("a file taskframe did not export");
    }
    None
}

/// Write a multi-file export into the folder `dir` as one set: the files
/// are written into a new folder beside it (`.NAME.XXXXXX.tmp`, `O_EXCL`
/// names, `fsync`ed), which then takes `dir`'s place in one rename
/// (`renameat2(RENAME_EXCHANGE)` on Linux, two renames elsewhere), and the
/// old folder is removed. So an export leaves no stale phase file of an
/// earlier one, writes through no link planted in the folder, and an
/// interrupt leaves the old set or the new. A folder that holds anything
/// but an earlier export's files (a link, a subfolder, a file taskframe did
/// not write) is refused: replacing it would lose the user's file.
pub(crate) fn replace_dir(dir: &Path, files: &[(&str, &[u8])]) -> io::Result<()> {
    use io::Write;
    // `-o` itself may be a link to a folder: the folder it names is replaced
    let dir = match std::fs::canonicalize(dir) {
        Ok(d) => d,
        Err(e) if e.kind() == io::ErrorKind::NotFound => dir.to_path_buf(),
        Err(e) => return Err(e),
    };
    let exists = dir.exists();
    if exists {
        if !dir.is_dir() {
            return Err(io::Error::new(
                io::ErrorKind::NotADirectory,
                "is not a folder",
            ));
        }
        let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()?;
        entries.sort();
        for e in &entries {
            if let Some(why) = foreign(e) {
                return Err(io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    format!(
                        "{} is {why}: an export replaces the whole folder, so it writes only into a new folder or one holding an earlier export",
                        e.display()
                    ),
                ));
            }
        }
    }
    let name = dir
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned();
    let parent = dir_of(&dir).to_path_buf();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    builder.permissions(match std::fs::metadata(&dir) {
        Ok(m) => m.permissions(),
        Err(_) => std::os::unix::fs::PermissionsExt::from_mode(0o777),
    });
    let mut list = temporaries();
    let tmp = builder.tempdir_in(&parent)?.keep();
    list.push(tmp.clone());
    drop(list);
    let written = (|| {
        for (file, contents) in files {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(tmp.join(file))?;
            f.write_all(contents)?;
            f.sync_all()?;
        }
        std::fs::File::open(&tmp)?.sync_all()
    })();
    let mut list = temporaries();
    let result = written.and_then(|()| {
        if exists {
            exchange(&tmp, &dir)?;
            // the old export is where the new one was written
            std::fs::remove_dir_all(&tmp)
        } else {
            std::fs::rename(&tmp, &dir)
        }
    });
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    list.retain(|p| *p != tmp);
    result
}

/// Swap two folders' names in one step where the system can.
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = |p: &Path| {
            std::ffi::CString::new(p.as_os_str().as_bytes())
                .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a path with a NUL byte"))
        };
        let (ca, cb) = (c(a)?, c(b)?);
        // SAFETY: two NUL-terminated paths that outlive the call
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                ca.as_ptr(),
                libc::AT_FDCWD,
                cb.as_ptr(),
                libc::RENAME_EXCHANGE,
            )
        };
        if r == 0 {
            return Ok(());
        }
        let e = io::Error::last_os_error();
        // a file system without the exchange: two renames
        if !matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) {
            return Err(e);
        }
    }
    let aside = a.with_extension("old");
    std::fs::rename(b, &aside)?;
    std::fs::rename(a, b)?;
    std::fs::rename(&aside, a)
}
