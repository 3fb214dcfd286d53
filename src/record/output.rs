//! Committing a command's output files: one [`OutputSet`] per command validates every output
//! path before any work (directory, writability, no output onto an input or onto another
//! output), then commits the rendered bytes all together (temp files, then renames) or not at
//! all. Owns the registry of live temp files that SIGINT/SIGTERM remove. Renders nothing.
//!
//! Targets: a regular file (or a symlink to one) is replaced atomically by a temp file in the
//! directory of the file itself plus a rename, so a symlink is kept and its target replaced; a
//! character device or FIFO is written through and never replaced; a dangling symlink, a block
//! device, a socket or a directory is refused.

use std::fs::File;
use std::io::Write as _;
use std::os::unix::ffi::OsStrExt as _;
use std::os::unix::fs::{FileTypeExt as _, MetadataExt as _, OpenOptionsExt as _};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::files::file_kind;

/// Why an output cannot be validated or committed. `flag` is the command-line option that named
/// the path (`--report`), so the user sees which argument to change.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{flag} {}: the directory {} does not exist", path.display(), dir.display())]
    /// The parent directory of an output does not exist.
    MissingDir {
        /// The command-line flag that named the output (e.g. `--report`).
        flag: String,
        /// The output path as given.
        path: PathBuf,
        /// The missing directory.
        dir: PathBuf,
    },
    #[error("{flag} {}: {} is a {kind}, not a directory", path.display(), dir.display())]
    /// The parent of an output exists but is not a directory.
    ParentNotDirectory {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        /// The parent that is not a directory.
        dir: PathBuf,
        /// What the parent is (`file`, `FIFO`, ...).
        kind: &'static str,
    },
    #[error("{flag} {}: cannot write into the directory {}", path.display(), dir.display())]
    /// The process may not create files in the output's directory.
    NotWritable {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        /// The directory that refused.
        dir: PathBuf,
        #[source]
        /// The permission check's error.
        source: std::io::Error,
    },
    #[error("{flag} {}: is a directory; expected a file path", path.display())]
    /// A file output names an existing directory.
    IsDirectory {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
    },
    #[error("{flag} `{}`: names no file (empty or ending in `..`); expected a file path", path.display())]
    /// A file output path has no file name (empty or ending in `..`).
    NoFileName {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
    },
    #[error("{flag} `{}`: ends in `/` or `/.`, which names a directory; expected a file path (drop the trailing `/`)", path.display())]
    /// A file output path ends in `/` or `/.`.
    EndsAsDirectory {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
    },
    #[error("{flag} {}: is a {kind}; expected a directory (it receives one file per arm)", path.display())]
    /// A directory output names something that is not a directory.
    NotDirectory {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        /// What the path is instead (`file`, `FIFO`, ...).
        kind: &'static str,
    },
    #[error(
        "{flag} {}: is a dangling symbolic link (to {}); create its target first or name another path",
        path.display(),
        target.display()
    )]
    /// The output is a symbolic link whose target does not exist.
    DanglingLink {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        /// The link's target.
        target: PathBuf,
    },
    #[error(
        "{flag} {}: is a {kind}; expected a regular file, a new path, a character device or a FIFO",
        path.display()
    )]
    /// The output is a kind of file we do not write through (socket, block device, ...).
    Unsupported {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        /// What the path is.
        kind: &'static str,
    },
    #[error(
        "{flag} {}: is the same file as the input {input} {}; refusing to overwrite an input",
        path.display(),
        input_path.display()
    )]
    /// The output resolves to one of the command's inputs.
    OverwritesInput {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        /// What the input is (`scene`, `plan`, `robot`, ...).
        input: String,
        /// The input's path.
        input_path: PathBuf,
    },
    #[error(
        "{flag} {} and {other_flag} {}: are the same file; give each output its own path",
        path.display(),
        other_path.display()
    )]
    /// Two outputs of one command resolve to the same file.
    SameOutput {
        /// The command-line flag of this output.
        flag: String,
        /// This output's path as given.
        path: PathBuf,
        /// The flag of the output it collides with.
        other_flag: String,
        /// The other output's path as given.
        other_path: PathBuf,
    },
    #[error("{flag} {}: is a FIFO with no reader; start the reader first", path.display())]
    /// The output is a FIFO that nobody reads.
    NoReader {
        /// The command-line flag that named the output.
        flag: String,
        /// The FIFO's path.
        path: PathBuf,
    },
    #[error("{flag} {}: cannot open", path.display())]
    /// The output (or its temp file) could not be opened.
    Open {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        #[source]
        /// The open error.
        source: std::io::Error,
    },
    #[error("{flag} {}: cannot write; no output of this command was committed", path.display())]
    /// Writing an output failed; nothing of this command was committed.
    Write {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        #[source]
        /// The write error.
        source: std::io::Error,
    },
    #[error(
        "{flag} {}: cannot rename the finished temp file into place; the outputs listed before it were written",
        path.display()
    )]
    /// Renaming a temp file onto its output failed.
    Rename {
        /// The command-line flag that named the output.
        flag: String,
        /// The output path as given.
        path: PathBuf,
        #[source]
        /// The rename error.
        source: std::io::Error,
    },
}

/// Which file a path is, to tell whether two paths name the same file: device and inode when it
/// exists, else the canonical path it would be created at.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Identity {
    dev_ino: Option<(u64, u64)>,
    canonical: Option<PathBuf>,
}

impl Identity {
    fn same(&self, other: &Identity) -> bool {
        match (self.dev_ino, other.dev_ino) {
            (Some(a), Some(b)) => a == b,
            _ => self.canonical.is_some() && self.canonical == other.canonical,
        }
    }
}

fn identity_of_existing(path: &Path) -> Option<Identity> {
    let meta = std::fs::metadata(path).ok()?;
    Some(Identity {
        dev_ino: Some((meta.dev(), meta.ino())),
        canonical: std::fs::canonicalize(path).ok(),
    })
}

/// Where an output goes.
#[derive(Debug)]
enum Target {
    /// A regular file (existing or new), replaced by a temp file in its directory and a rename.
    /// `file` is the path with every symlink resolved, so a link is kept and its target replaced.
    Replace { file: PathBuf },
    /// A character device or FIFO, opened at validation and written through.
    Through { file: File },
    /// The process's own stdout (`/dev/stdout`, `/proc/self/fd/1`, or the file stdout is
    /// redirected to): written through the stdout handle, so it neither replaces the file
    /// the shell opened nor overwrites the text printed after it.
    Stdout,
}

/// Device and inode of the process's stdout, if it has one.
fn stdout_dev_ino() -> Option<(u64, u64)> {
    use std::os::fd::AsFd as _;
    let fd = std::io::stdout().as_fd().try_clone_to_owned().ok()?;
    let meta = File::from(fd).metadata().ok()?;
    Some((meta.dev(), meta.ino()))
}

#[derive(Debug)]
struct Output {
    flag: String,
    path: PathBuf,
    identity: Identity,
    target: Target,
}

/// Names one output of an [`OutputSet`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputId(usize);

/// Every output file of one command, validated up front and committed together.
#[derive(Debug)]
pub struct OutputSet {
    inputs: Vec<(String, PathBuf, Identity)>,
    outputs: Vec<Output>,
    /// Directories to create at commit (`--cspace-out` that does not exist yet), with the flag
    /// and their would-be canonical path.
    new_dirs: Vec<(String, PathBuf, PathBuf)>,
}

/// The temp files and new directories of a commit in progress; the signal handler removes them.
static LIVE: Mutex<Live> = Mutex::new(Live {
    temps: Vec::new(),
    dirs: Vec::new(),
});

struct Live {
    temps: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
}

fn live() -> std::sync::MutexGuard<'static, Live> {
    // A panic while holding the lock leaves the list intact; keep using it.
    LIVE.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Removes the live temp files (and the directories a commit created) on SIGINT or SIGTERM and
/// exits with 128 + the signal number (130, 143), as a shell reports a process killed by it.
/// Call once, from `main`.
pub fn install_interrupt_cleanup() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("interrupt-cleanup".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Holding the lock until exit: no commit can create a temp file after this.
                let live = live();
                for t in &live.temps {
                    let _ = std::fs::remove_file(t);
                }
                for d in live.dirs.iter().rev() {
                    let _ = std::fs::remove_dir(d);
                }
                std::process::exit(128 + signal);
            }
        })?;
    Ok(())
}

/// The longest file name most file systems take (`NAME_MAX`).
const NAME_MAX: usize = 255;

/// `.NAME.PID.tmp` beside `file`. A name near [`NAME_MAX`] would make the temp name too long
/// only at commit, after all the work, so a long name is cut (on a character boundary) and
/// the output's index `i` keeps two cut names of one command apart.
fn temp_name(file: &Path, i: usize) -> String {
    let name = file
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let pid = std::process::id();
    let whole = format!(".{name}.{pid}.tmp");
    if whole.len() <= NAME_MAX {
        return whole;
    }
    let mut cut = NAME_MAX - 40;
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    format!(".{}.{pid}.{i}.tmp", &name[..cut])
}

/// Whether the text of `path` ends the way only a directory can be named: `/` or `/.`.
fn ends_as_directory(path: &Path) -> bool {
    let bytes = path.as_os_str().as_bytes();
    bytes.ends_with(b"/") || bytes.ends_with(b"/.") || bytes == b"."
}

fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Checks that the process may create files in `dir` (write and search permission).
fn check_writable(dir: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt as _;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes())
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    // SAFETY: `c` is a valid NUL-terminated string that outlives the call; access only reads it.
    let rc = unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Opens a device or FIFO for writing without blocking (a FIFO without a reader fails with
/// ENXIO instead of waiting forever), then makes the handle blocking so large writes complete.
fn open_through(path: &Path) -> std::io::Result<File> {
    use std::os::fd::AsRawFd as _;
    let file = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)?;
    let fd = file.as_raw_fd();
    // SAFETY: `fd` is open for the lifetime of `file`; F_GETFL/F_SETFL take and return ints.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    // SAFETY: as above; F_SETFL only changes the status flags of the open descriptor.
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) } < 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(file)
}

/// An exclusive `flock` on a directory, or `None` when the file system does not support it (the
/// renames then go ahead unlocked: the lock only orders concurrent workcell processes).
fn lock_dir(dir: &Path) -> Option<File> {
    use std::os::fd::AsRawFd as _;
    let file = File::open(dir).ok()?;
    // SAFETY: the descriptor is open for the lifetime of `file`; flock takes an int and flags.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) };
    (rc == 0).then_some(file)
}

impl OutputSet {
    /// A set whose outputs may not resolve to any of `inputs` (`(what, path)`, e.g.
    /// `("scene", scenes/a.toml)`). Inputs that do not exist are ignored (they were read already).
    pub fn new(inputs: &[(String, &Path)]) -> Self {
        let inputs = inputs
            .iter()
            .filter_map(|(what, path)| {
                identity_of_existing(path).map(|id| (what.clone(), path.to_path_buf(), id))
            })
            .collect();
        Self {
            inputs,
            outputs: Vec::new(),
            new_dirs: Vec::new(),
        }
    }

    /// Validates a directory that receives several outputs (`--cspace-out`): an existing,
    /// writable directory, or a new one in an existing, writable directory (created at commit).
    pub fn add_dir(&mut self, flag: &str, dir: &Path) -> Result<(), OutputError> {
        match std::fs::metadata(dir) {
            Ok(meta) if meta.is_dir() => {
                check_writable(dir).map_err(|source| OutputError::NotWritable {
                    flag: flag.into(),
                    path: dir.into(),
                    dir: dir.into(),
                    source,
                })
            }
            Ok(meta) => Err(OutputError::NotDirectory {
                flag: flag.into(),
                path: dir.into(),
                kind: file_kind(&meta.file_type()),
            }),
            Err(_) => {
                if let Ok(link) = std::fs::read_link(dir) {
                    return Err(OutputError::DanglingLink {
                        flag: flag.into(),
                        path: dir.into(),
                        target: link,
                    });
                }
                let canonical = self.new_path(flag, dir)?;
                self.new_dirs.push((flag.into(), dir.into(), canonical));
                Ok(())
            }
        }
    }

    /// The canonical path a new file or directory `path` would have; its directory must exist
    /// (or be a directory this set creates) and be writable.
    fn new_path(&self, flag: &str, path: &Path) -> Result<PathBuf, OutputError> {
        let dir = parent_dir(path);
        let name = path.file_name().ok_or_else(|| OutputError::NoFileName {
            flag: flag.into(),
            path: path.into(),
        })?;
        if let Some((_, _, canonical)) = self.new_dirs.iter().find(|(_, d, _)| d == dir) {
            return Ok(canonical.join(name));
        }
        match std::fs::metadata(dir) {
            Ok(meta) if meta.is_dir() => {}
            Ok(meta) => {
                return Err(OutputError::ParentNotDirectory {
                    flag: flag.into(),
                    path: path.into(),
                    dir: dir.into(),
                    kind: file_kind(&meta.file_type()),
                });
            }
            Err(_) => {
                return Err(OutputError::MissingDir {
                    flag: flag.into(),
                    path: path.into(),
                    dir: dir.into(),
                });
            }
        }
        check_writable(dir).map_err(|source| OutputError::NotWritable {
            flag: flag.into(),
            path: path.into(),
            dir: dir.into(),
            source,
        })?;
        let canonical_dir = std::fs::canonicalize(dir).map_err(|source| OutputError::Open {
            flag: flag.into(),
            path: path.into(),
            source,
        })?;
        Ok(canonical_dir.join(name))
    }

    /// Validates one output file named by `flag`. Opens a device or FIFO target right away (so
    /// a FIFO without a reader is reported before any work).
    pub fn add(&mut self, flag: &str, path: &Path) -> Result<OutputId, OutputError> {
        // `Path` drops a trailing `/` or `/.` (`file_name("p.json/")` is `p.json`), so without
        // this a path the user wrote as a directory would be created as a file.
        if ends_as_directory(path) {
            return Err(OutputError::EndsAsDirectory {
                flag: flag.into(),
                path: path.into(),
            });
        }
        let (identity, target) = self.target(flag, path)?;
        self.check_unshared(flag, path, &identity, &target)?;
        self.outputs.push(Output {
            flag: flag.into(),
            path: path.into(),
            identity,
            target,
        });
        Ok(OutputId(self.outputs.len() - 1))
    }

    /// What writing `path` means: a new file (its directory must exist and be writable), or
    /// for an existing path, the target of [`existing_target`]; with the identity that
    /// finds the same file named twice.
    fn target(&self, flag: &str, path: &Path) -> Result<(Identity, Target), OutputError> {
        match std::fs::metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if let Ok(link) = std::fs::read_link(path) {
                    return Err(OutputError::DanglingLink {
                        flag: flag.into(),
                        path: path.into(),
                        target: link,
                    });
                }
                let canonical = self.new_path(flag, path)?;
                let identity = Identity {
                    dev_ino: None,
                    canonical: Some(canonical.clone()),
                };
                Ok((identity, Target::Replace { file: canonical }))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotADirectory => {
                // Some ancestor is a file: report the nearest missing or non-directory parent.
                Err(self
                    .new_path(flag, path)
                    .err()
                    .unwrap_or_else(|| OutputError::MissingDir {
                        flag: flag.into(),
                        path: path.into(),
                        dir: parent_dir(path).into(),
                    }))
            }
            Err(source) => Err(OutputError::Open {
                flag: flag.into(),
                path: path.into(),
                source,
            }),
            Ok(meta) => existing_target(flag, path, &meta),
        }
    }

    /// Refuses an output that is one of the inputs, or the same file as an earlier output
    /// (two outputs through one character device, `/dev/null` twice, are fine).
    fn check_unshared(
        &self,
        flag: &str,
        path: &Path,
        identity: &Identity,
        target: &Target,
    ) -> Result<(), OutputError> {
        if let Some((what, input_path, _)) = self.inputs.iter().find(|(_, _, id)| id.same(identity))
        {
            return Err(OutputError::OverwritesInput {
                flag: flag.into(),
                path: path.into(),
                input: what.clone(),
                input_path: input_path.clone(),
            });
        }
        // Two outputs through one character device (`/dev/null` twice) cannot mix up files;
        // anything else shared would leave only one of them.
        let shareable = match target {
            Target::Through { file } => file
                .metadata()
                .is_ok_and(|m| m.file_type().is_char_device()),
            Target::Stdout => false,
            Target::Replace { .. } => false,
        };
        if !shareable && let Some(other) = self.outputs.iter().find(|o| o.identity.same(identity)) {
            return Err(OutputError::SameOutput {
                flag: flag.into(),
                path: path.into(),
                other_flag: other.flag.clone(),
                other_path: other.path.clone(),
            });
        }
        Ok(())
    }

    /// The path an output was named with.
    pub fn path(&self, id: OutputId) -> &Path {
        &self.outputs[id.0].path
    }

    /// Writes `contents` (outputs without contents are skipped) all or nothing, as far as the
    /// file system allows: new directories, then every temp file (written and synced), then
    /// the devices and FIFOs, then every rename. A failure before the renames removes the temp
    /// files and new directories and leaves every target as it was. Returns the paths written,
    /// in the order the outputs were added.
    pub fn commit(self, contents: Vec<(OutputId, Vec<u8>)>) -> Result<Vec<PathBuf>, OutputError> {
        let mut bytes: Vec<Option<Vec<u8>>> = (0..self.outputs.len()).map(|_| None).collect();
        for (id, b) in contents {
            bytes[id.0] = Some(b);
        }
        let mut staged: Vec<(usize, PathBuf)> = Vec::new();
        let mut created_dirs: Vec<PathBuf> = Vec::new();
        let result = self.stage(&bytes, &mut staged, &mut created_dirs);
        let result = result.and_then(|()| self.rename_all(&staged));
        let mut live = live();
        for (_, tmp) in &staged {
            // After a successful rename the temp path no longer exists; this is a no-op then.
            let _ = std::fs::remove_file(tmp);
            live.temps.retain(|t| t != tmp);
        }
        if result.is_err() {
            for d in created_dirs.iter().rev() {
                let _ = std::fs::remove_dir(d);
            }
        }
        live.dirs.retain(|d| !created_dirs.contains(d));
        drop(live);
        result?;
        Ok(self
            .outputs
            .iter()
            .zip(&bytes)
            .filter(|(_, b)| b.is_some())
            .map(|(o, _)| o.path.clone())
            .collect())
    }

    fn stage(
        &self,
        bytes: &[Option<Vec<u8>>],
        staged: &mut Vec<(usize, PathBuf)>,
        created_dirs: &mut Vec<PathBuf>,
    ) -> Result<(), OutputError> {
        for (flag, dir, _) in &self.new_dirs {
            let mut live = live();
            match std::fs::create_dir(dir) {
                Ok(()) => {
                    live.dirs.push(dir.clone());
                    created_dirs.push(dir.clone());
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => {}
                Err(source) => {
                    return Err(OutputError::Write {
                        flag: flag.clone(),
                        path: dir.clone(),
                        source,
                    });
                }
            }
        }
        for (i, (o, b)) in self.outputs.iter().zip(bytes).enumerate() {
            let (Target::Replace { file }, Some(b)) = (&o.target, b) else {
                continue;
            };
            let tmp = parent_dir(file).join(temp_name(file, i));
            let write_err = |source| OutputError::Write {
                flag: o.flag.clone(),
                path: o.path.clone(),
                source,
            };
            let mut f = {
                // Create under the lock so an interrupt either sees the path or no file.
                let mut live = live();
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(&tmp)
                    .map_err(write_err)?;
                live.temps.push(tmp.clone());
                f
            };
            staged.push((i, tmp));
            f.write_all(b)
                .and_then(|()| f.sync_all())
                .map_err(write_err)?;
        }
        for (o, b) in self.outputs.iter().zip(bytes) {
            let Some(b) = b else { continue };
            let written = match &o.target {
                Target::Replace { .. } => continue,
                Target::Through { file } => {
                    let mut f = file;
                    f.write_all(b).and_then(|()| f.flush())
                }
                Target::Stdout => {
                    let mut out = std::io::stdout().lock();
                    out.write_all(b).and_then(|()| out.flush())
                }
            };
            written.map_err(|source| OutputError::Write {
                flag: o.flag.clone(),
                path: o.path.clone(),
                source,
            })?;
        }
        Ok(())
    }

    fn rename_all(&self, staged: &[(usize, PathBuf)]) -> Result<(), OutputError> {
        // Two commands committing to the same paths (two `run`s with one `--out`) must not
        // interleave their renames and leave a plan from one with a trace from the other: hold
        // an exclusive advisory lock on every target directory (in sorted order, so two sets
        // cannot deadlock) while renaming. The locks are released when `_locks` is dropped.
        let mut dirs: Vec<&Path> = staged
            .iter()
            .filter_map(|(i, _)| match &self.outputs[*i].target {
                Target::Replace { file } => Some(parent_dir(file)),
                _ => None,
            })
            .collect();
        dirs.sort();
        dirs.dedup();
        let _locks: Vec<File> = dirs.into_iter().filter_map(lock_dir).collect();
        for (i, tmp) in staged {
            let o = &self.outputs[*i];
            let Target::Replace { file } = &o.target else {
                continue;
            };
            let mut live = live();
            std::fs::rename(tmp, file).map_err(|source| OutputError::Rename {
                flag: o.flag.clone(),
                path: o.path.clone(),
                source,
            })?;
            live.temps.retain(|t| t != tmp);
        }
        Ok(())
    }
}

/// The target of an output `path` that exists with metadata `meta`: our stdout, a device or
/// FIFO opened now and written through, or a regular file replaced in its writable
/// directory; a directory or another kind of file is refused.
fn existing_target(
    flag: &str,
    path: &Path,
    meta: &std::fs::Metadata,
) -> Result<(Identity, Target), OutputError> {
    let err_open = |source| OutputError::Open {
        flag: flag.into(),
        path: path.into(),
        source,
    };
    let ft = meta.file_type();
    let identity = Identity {
        dev_ino: Some((meta.dev(), meta.ino())),
        canonical: std::fs::canonicalize(path).ok(),
    };
    if ft.is_dir() {
        Err(OutputError::IsDirectory {
            flag: flag.into(),
            path: path.into(),
        })
    } else if identity.dev_ino.is_some() && identity.dev_ino == stdout_dev_ino() {
        Ok((identity, Target::Stdout))
    } else if ft.is_char_device() || ft.is_fifo() {
        let file = open_through(path).map_err(|e| {
            if e.raw_os_error() == Some(libc::ENXIO) && ft.is_fifo() {
                OutputError::NoReader {
                    flag: flag.into(),
                    path: path.into(),
                }
            } else {
                err_open(e)
            }
        })?;
        Ok((identity, Target::Through { file }))
    } else if ft.is_file() {
        let file = identity
            .canonical
            .clone()
            .ok_or_else(|| err_open(std::io::Error::other("cannot resolve the path")))?;
        let dir = parent_dir(&file);
        check_writable(dir).map_err(|source| OutputError::NotWritable {
            flag: flag.into(),
            path: path.into(),
            dir: dir.into(),
            source,
        })?;
        Ok((identity, Target::Replace { file }))
    } else {
        Err(OutputError::Unsupported {
            flag: flag.into(),
            path: path.into(),
            kind: file_kind(&ft),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(test: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("workcell-output-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .expect("read dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn an_output_onto_an_input_is_refused() {
        let dir = scratch("input");
        let input = dir.join("scene.toml");
        std::fs::write(&input, "x").expect("write");
        let link = dir.join("link.toml");
        std::os::unix::fs::symlink(&input, &link).expect("symlink");
        let mut set = OutputSet::new(&[("scene".into(), input.as_path())]);
        let err = set.add("--plot", &link).unwrap_err();
        assert!(matches!(err, OutputError::OverwritesInput { .. }), "{err}");
        let err = set.add("--plot", &dir.join("./scene.toml")).unwrap_err();
        assert!(
            err.to_string().contains("refusing to overwrite an input"),
            "{err}"
        );
    }

    #[test]
    fn two_outputs_onto_one_new_path_are_refused() {
        let dir = scratch("same");
        let mut set = OutputSet::new(&[]);
        set.add("--report", &dir.join("r.json")).expect("first");
        let err = set.add("--junit", &dir.join("sub/../r.json"));
        // `sub` does not exist, so that path has a missing directory; the plain duplicate:
        assert!(err.is_err());
        let err = set.add("--junit", &dir.join("r.json")).unwrap_err();
        assert!(matches!(err, OutputError::SameOutput { .. }), "{err}");
    }

    #[test]
    fn a_symlink_keeps_pointing_at_the_replaced_file() {
        let dir = scratch("link");
        let real = dir.join("real.json");
        std::fs::write(&real, "old").expect("write");
        let link = dir.join("link.json");
        std::os::unix::fs::symlink("real.json", &link).expect("symlink");
        let mut set = OutputSet::new(&[]);
        let id = set.add("--out", &link).expect("valid");
        set.commit(vec![(id, b"new".to_vec())]).expect("commit");
        assert!(
            std::fs::symlink_metadata(&link)
                .expect("link")
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).expect("read"), b"new");
        assert_eq!(entries(&dir), ["link.json", "real.json"]);
    }

    #[test]
    fn a_failing_device_commits_nothing_else() {
        let dir = scratch("full");
        let mut set = OutputSet::new(&[]);
        let a = set.add("--report", &dir.join("a.json")).expect("valid");
        let full = set.add("--plot", Path::new("/dev/full")).expect("valid");
        let err = set
            .commit(vec![(a, b"a".to_vec()), (full, b"b".to_vec())])
            .unwrap_err();
        assert!(matches!(err, OutputError::Write { .. }), "{err}");
        assert!(entries(&dir).is_empty(), "{:?}", entries(&dir));
    }

    #[test]
    fn a_fifo_without_reader_is_reported_not_waited_for() {
        let dir = scratch("fifo");
        let fifo = dir.join("f");
        let c = std::ffi::CString::new(fifo.to_str().expect("utf-8")).expect("c string");
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let err = OutputSet::new(&[]).add("--out", &fifo).unwrap_err();
        assert!(matches!(err, OutputError::NoReader { .. }), "{err}");
    }

    #[test]
    fn a_new_directory_is_created_only_at_commit() {
        let dir = scratch("newdir");
        let sub = dir.join("cs");
        let mut set = OutputSet::new(&[]);
        set.add_dir("--cspace-out", &sub).expect("valid");
        let id = set.add("--cspace-out", &sub.join("R1.ply")).expect("valid");
        assert!(!sub.exists());
        set.commit(vec![(id, b"ply".to_vec())]).expect("commit");
        assert_eq!(entries(&sub), ["R1.ply"]);
    }
}
