//! Where outputs go: never over an input, through symlinks to their targets, by way of temporary files and
//! folders that appear whole or not at all.
//!
//! Every output, MCAP or not, file or folder, is written to a temporary beside its destination, named
//! `.argus-<pid>-<n>.<name>.tmp`, and renamed into place when complete. A temporary dropped unfinished (an
//! error) deletes itself; SIGINT and SIGTERM delete every live temporary and exit with 130 or 143; what a
//! SIGKILL leaves is removed by the next argus that writes into the same folder (its pid is dead and the file
//! predates this process), which says so on stderr. A destination is refused when it is one of the inputs
//! (same canonical path, or same device and inode: symlinks and hard links included), when it exists and is
//! not a regular file or folder, or when its folder does not exist; a symlink's target is replaced, not the
//! link.

use crate::log::error::LogError;
use std::collections::BTreeSet;
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, Once, OnceLock};
use std::time::SystemTime;

/// The start of every temporary's name; the writing pid follows.
pub const TEMP_PREFIX: &str = ".argus-";
const TEMP_SUFFIX: &str = ".tmp";

/// The temporaries alive in this process, deleted by the signal handler (file or folder).
static LIVE: Mutex<Vec<(PathBuf, bool)>> = Mutex::new(Vec::new());
/// Folders already swept of stale temporaries by this process.
static SWEPT: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());
/// When this process first wrote: stale temporaries are older.
static STARTED: OnceLock<SystemTime> = OnceLock::new();
static NEXT: AtomicU64 = AtomicU64::new(0);
static HANDLERS: Once = Once::new();

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The folder a path lives in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// `path` with its symlinks followed to the file they name (which may not exist yet).
fn follow_links(path: &Path) -> Result<PathBuf, LogError> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p).map_err(|source| LogError::Io {
                    path: p.clone(),
                    source,
                })?;
                p = folder_of(&p).join(link);
            }
            _ => return Ok(p),
        }
    }
    Err(LogError::Output {
        path: path.to_path_buf(),
        detail: "too many levels of symbolic links".into(),
    })
}

/// The canonical path of `path`, also when the file itself does not exist yet (its folder must).
fn canonical(path: &Path) -> Option<PathBuf> {
    path.canonicalize()
        .ok()
        .or_else(|| Some(folder_of(path).canonicalize().ok()?.join(path.file_name()?)))
}

#[cfg(unix)]
fn same_inode(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}
#[cfg(not(unix))]
fn same_inode(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    false
}

/// Where an output at `path` is renamed to: `path` with its symlinks followed. Refused when its folder is
/// missing, when it exists and is neither a regular file nor (for `folder`) a folder, and when it is one of
/// `inputs` or (for a folder) holds one of them.
pub fn destination(path: &Path, inputs: &[PathBuf], folder: bool) -> Result<PathBuf, LogError> {
    let target = follow_links(path)?;
    let parent = folder_of(&target);
    if !parent.is_dir() {
        return Err(LogError::Output {
            path: path.to_path_buf(),
            detail: format!("the output folder {} does not exist", parent.display()),
        });
    }
    let existing = std::fs::metadata(&target).ok();
    if let Some(m) = &existing {
        let kind_ok = if folder { m.is_dir() } else { m.is_file() };
        if !kind_ok {
            let expected = if folder { "a folder" } else { "a regular file" };
            return Err(LogError::Output {
                path: path.to_path_buf(),
                detail: format!("exists and is not {expected}; refusing to replace it"),
            });
        }
    }
    let target_canonical = canonical(&target);
    for input in inputs {
        let same_path = match (&target_canonical, canonical(input)) {
            (Some(t), Some(i)) if folder => i.starts_with(t),
            (Some(t), Some(i)) => *t == i,
            _ => false,
        };
        let same_file = match (&existing, std::fs::metadata(input)) {
            (Some(t), Ok(i)) => same_inode(t, &i),
            _ => false,
        };
        if same_path || same_file {
            let what = if folder && !same_file { "holds" } else { "is" };
            return Err(LogError::Output {
                path: path.to_path_buf(),
                detail: format!(
                    "the output {what} the input {}; refusing to overwrite an input (choose another output path)",
                    input.display()
                ),
            });
        }
    }
    Ok(target)
}

/// Installs the SIGINT and SIGTERM handler once: it deletes every live temporary and exits with 128 + the
/// signal's number.
fn install_handlers() {
    HANDLERS.call_once(|| {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
            return;
        };
        let _ = std::thread::Builder::new().name("argus-signals".into()).spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held until exit: no temporary can be made or renamed meanwhile.
                let live = lock(&LIVE);
                for (path, folder) in live.iter() {
                    let _ = if *folder {
                        std::fs::remove_dir_all(path)
                    } else {
                        std::fs::remove_file(path)
                    };
                }
                std::process::exit(128 + signal);
            }
        });
    });
}

/// The pid in a temporary's name, when `name` is one.
fn temp_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix(TEMP_PREFIX)?;
    if !rest.ends_with(TEMP_SUFFIX) {
        return None;
    }
    rest.split('-').next()?.parse().ok()
}

fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            return false;
        };
        // Signal 0 checks that the process exists; EPERM means it does, under another user.
        // SAFETY: kill with signal 0 sends nothing.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Removes, once per folder and process, the temporaries that dead argus processes left in `folder` before
/// this one started, saying so on stderr. A live process's temporaries are never touched.
fn sweep(folder: &Path) {
    let started = *STARTED.get_or_init(SystemTime::now);
    let key = folder.canonicalize().unwrap_or_else(|_| folder.to_path_buf());
    if !lock(&SWEPT).insert(key) {
        return;
    }
    let Ok(entries) = std::fs::read_dir(folder) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_pid) else {
            continue;
        };
        if pid == std::process::id() || alive(pid) {
            continue;
        }
        let Ok(metadata) = entry.metadata() else {
            continue;
        };
        if metadata.modified().map_or(true, |t| t >= started) {
            continue;
        }
        let path = entry.path();
        let removed = if metadata.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if removed.is_ok() {
            eprintln!(
                "argus: removed {}, left by argus process {pid} (no longer running)",
                path.display()
            );
        }
    }
}

/// A temporary file or folder beside an output: deleted when dropped, renamed into place by `persist`.
pub struct Temp {
    path: PathBuf,
    folder: bool,
    live: bool,
}

impl Temp {
    /// Makes a temporary beside `destination`, a file (returned open) or a folder.
    fn create(destination: &Path, folder: bool) -> io::Result<(Temp, Option<File>)> {
        install_handlers();
        let dir = folder_of(destination);
        sweep(dir);
        let name = destination
            .file_name()
            .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
        loop {
            let n = NEXT.fetch_add(1, Ordering::Relaxed);
            let path = dir.join(format!("{TEMP_PREFIX}{}-{n}.{name}{TEMP_SUFFIX}", std::process::id()));
            let mut live = lock(&LIVE);
            // An ordinary file or folder: 0666 or 0777 less the umask, as `File::create` and `create_dir` make.
            let made = if folder {
                std::fs::create_dir(&path).map(|()| None)
            } else {
                File::options().write(true).create_new(true).open(&path).map(Some)
            };
            match made {
                Ok(file) => {
                    live.push((path.clone(), folder));
                    return Ok((
                        Temp {
                            path,
                            folder,
                            live: true,
                        },
                        file,
                    ));
                }
                // A leftover of an earlier process with this pid.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// A temporary file beside `destination`, open for writing.
    pub fn file(destination: &Path) -> io::Result<(Temp, File)> {
        let (temp, file) = Self::create(destination, false)?;
        Ok((temp, file.expect("a temporary file is opened")))
    }

    /// A temporary folder beside `destination`.
    pub fn folder(destination: &Path) -> io::Result<Temp> {
        Ok(Self::create(destination, true)?.0)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn forget(&mut self) {
        self.live = false;
        let mut live = lock(&LIVE);
        live.retain(|(p, _)| *p != self.path);
    }

    /// Renames the temporary to `destination` (atomically replacing a file there).
    pub fn persist(mut self, destination: &Path) -> io::Result<()> {
        let mut live = lock(&LIVE);
        std::fs::rename(&self.path, destination)?;
        live.retain(|(p, _)| *p != self.path);
        drop(live);
        self.live = false;
        Ok(())
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if self.live {
            let _ = if self.folder {
                std::fs::remove_dir_all(&self.path)
            } else {
                std::fs::remove_file(&self.path)
            };
            self.forget();
        }
    }
}

/// An output file written whole: `create` checks the destination, `finish` renames the temporary into place.
pub struct OutputFile {
    temp: Temp,
    file: Option<io::BufWriter<File>>,
    shown: PathBuf,
    destination: PathBuf,
}

impl OutputFile {
    /// Starts the output `path` of a command that reads `inputs`.
    pub fn create(path: &Path, inputs: &[PathBuf]) -> Result<Self, LogError> {
        let destination = destination(path, inputs, false)?;
        let (temp, file) = Temp::file(&destination).map_err(|source| io_error(path, source))?;
        Ok(OutputFile {
            temp,
            file: Some(io::BufWriter::with_capacity(1 << 16, file)),
            shown: path.to_path_buf(),
            destination,
        })
    }

    /// Writes the whole file and puts it in place.
    pub fn write(path: &Path, inputs: &[PathBuf], bytes: &[u8]) -> Result<PathBuf, LogError> {
        let mut out = Self::create(path, inputs)?;
        io::Write::write_all(out.writer(), bytes).map_err(|source| io_error(path, source))?;
        out.finish()
    }

    pub fn writer(&mut self) -> &mut io::BufWriter<File> {
        self.file.as_mut().expect("the file lives until finish")
    }

    /// Flushes, syncs and renames the file into place; returns the path as given.
    pub fn finish(mut self) -> Result<PathBuf, LogError> {
        let shown = self.shown.clone();
        let file = self.file.take().expect("the file lives until finish");
        let file = file.into_inner().map_err(|e| io_error(&shown, e.into_error()))?;
        file.sync_all().map_err(|source| io_error(&shown, source))?;
        drop(file);
        self.temp
            .persist(&self.destination)
            .map_err(|source| io_error(&shown, source))?;
        Ok(shown)
    }
}

/// An output folder written whole: files go into a temporary folder beside it, which `finish` renames into
/// place. An existing folder is replaced only when it holds nothing but files of the kinds (extensions) that
/// the new one holds, or (`replacing`) when the command recognises it as its own earlier output, so that a
/// folder of other things is never deleted.
pub struct OutputFolder {
    temp: Temp,
    shown: PathBuf,
    destination: PathBuf,
    earlier: Option<fn(&Path) -> bool>,
}

impl OutputFolder {
    /// Starts the output folder `path` of a command that reads `inputs`; the folders above it are made
    /// as needed.
    pub fn create(path: &Path, inputs: &[PathBuf]) -> Result<Self, LogError> {
        let parent = folder_of(path);
        std::fs::create_dir_all(parent).map_err(|source| io_error(parent, source))?;
        let destination = destination(path, inputs, true)?;
        let temp = Temp::folder(&destination).map_err(|source| io_error(path, source))?;
        Ok(OutputFolder {
            temp,
            shown: path.to_path_buf(),
            destination,
            earlier: None,
        })
    }

    /// As [`OutputFolder::create`], replacing an existing folder only when it is empty or `earlier` recognises
    /// it as this command's own earlier output.
    pub fn replacing(path: &Path, inputs: &[PathBuf], earlier: fn(&Path) -> bool) -> Result<Self, LogError> {
        Ok(OutputFolder {
            earlier: Some(earlier),
            ..Self::create(path, inputs)?
        })
    }

    /// Writes the folder `path` of `files` (relative path, bytes) whole.
    pub fn write_files<N: AsRef<str>, B: AsRef<[u8]>>(
        path: &Path,
        inputs: &[PathBuf],
        files: impl IntoIterator<Item = (N, B)>,
    ) -> Result<PathBuf, LogError> {
        let folder = Self::create(path, inputs)?;
        for (name, bytes) in files {
            folder.write(name.as_ref(), bytes.as_ref())?;
        }
        folder.finish()
    }

    /// Where the folder's files are written until `finish`.
    pub fn path(&self) -> &Path {
        self.temp.path()
    }

    /// Writes `relative` (subfolders made as needed). Errors name the file as it will be called.
    pub fn write(&self, relative: &str, bytes: &[u8]) -> Result<(), LogError> {
        let path = self.temp.path().join(relative);
        let shown = self.shown.join(relative);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|source| io_error(&shown, source))?;
        }
        std::fs::write(&path, bytes).map_err(|source| io_error(&shown, source))
    }

    /// The name an error gives a file of the folder.
    pub fn shown(&self, relative: &str) -> PathBuf {
        self.shown.join(relative)
    }

    /// Renames the folder into place, replacing an older one of the same kinds of files.
    pub fn finish(self) -> Result<PathBuf, LogError> {
        let shown = self.shown.clone();
        let io = |source| io_error(&shown, source);
        if self.destination.is_dir() {
            if let Some(earlier) = self.earlier {
                let empty = std::fs::read_dir(&self.destination).map_err(io)?.next().is_none();
                if !empty && !earlier(&self.destination) {
                    return Err(LogError::Output {
                        path: shown.clone(),
                        detail: "exists and is not an earlier output of this command; refusing to replace it".into(),
                    });
                }
            } else {
                let kinds = extensions(self.temp.path()).map_err(io)?;
                let old = extensions(&self.destination).map_err(io)?;
                if let Some(other) = old.difference(&kinds).next() {
                    return Err(LogError::Output {
                        path: shown.clone(),
                        detail: format!(
                            "exists and holds files this command does not write (*.{other}); refusing to replace it"
                        ),
                    });
                }
            }
            // Move the old folder aside onto an empty temporary (rename replaces an empty folder), put the new
            // one in its place, then delete the old one (dropped).
            let aside = Temp::folder(&self.destination).map_err(io)?;
            {
                // Held across both renames, so that a signal never deletes the old folder moved aside
                // before the new one is in its place.
                let _live = lock(&LIVE);
                std::fs::rename(&self.destination, aside.path()).map_err(io)?;
                if let Err(e) = std::fs::rename(self.temp.path(), &self.destination) {
                    let _ = std::fs::rename(aside.path(), &self.destination);
                    return Err(io(e));
                }
            }
            let mut temp = self.temp;
            temp.forget();
        } else {
            self.temp.persist(&self.destination).map_err(io)?;
        }
        Ok(shown)
    }
}

/// The extensions of the files under `dir` (a file without one counts as the empty extension).
fn extensions(dir: &Path) -> io::Result<BTreeSet<String>> {
    let mut found = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d)? {
            let entry = entry?;
            if entry.file_type()?.is_dir() {
                stack.push(entry.path());
            } else {
                let path = entry.path();
                found.insert(
                    path.extension()
                        .map_or_else(String::new, |e| e.to_string_lossy().into_owned()),
                );
            }
        }
    }
    Ok(found)
}

fn io_error(path: &Path, source: io::Error) -> LogError {
    LogError::Io {
        path: path.to_path_buf(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_name_their_pid() {
        assert_eq!(temp_pid(".argus-1234-0.scene.mcap.tmp"), Some(1234));
        assert_eq!(temp_pid(".argus-x-0.scene.mcap.tmp"), None);
        assert_eq!(temp_pid(".argus-1234-0.scene.mcap"), None);
        assert_eq!(temp_pid("scene.mcap"), None);
    }

    #[test]
    fn a_hard_link_to_an_input_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.mcap");
        std::fs::write(&input, b"x").unwrap();
        let link = dir.path().join("link.mcap");
        std::fs::hard_link(&input, &link).unwrap();
        let e = destination(&link, std::slice::from_ref(&input), false).unwrap_err();
        assert!(e.to_string().contains("refusing to overwrite an input"), "{e}");
        assert!(destination(&dir.path().join("new.mcap"), &[input], false).is_ok());
    }

    #[test]
    fn a_dropped_folder_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = OutputFolder::create(&dir.path().join("report"), &[]).unwrap();
        out.write("a/b.svg", b"<svg/>").unwrap();
        drop(out);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
