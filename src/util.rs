//! Shared helpers for the subcommands: the CLI error type (one sentence, an
//! exit code), reading an input path or `-`, and writing outputs atomically
//! (a temporary file in the destination directory, renamed on success), so a
//! failed command never leaves a half-written file.

use std::fmt;
use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

/// A failure of a subcommand: one clear sentence and an exit code
/// (2 = bad input, 1 = anything else).
#[derive(Debug)]
pub struct CliError {
    pub message: String,
    pub code: u8,
}

impl CliError {
    /// The input was bad (exit code 2).
    pub fn input(message: impl Into<String>) -> Self {
        CliError {
            message: message.into(),
            code: 2,
        }
    }
    /// Any other failure: I/O, refusing to overwrite, ... (exit code 1).
    pub fn other(message: impl Into<String>) -> Self {
        CliError {
            message: message.into(),
            code: 1,
        }
    }
    pub fn exit_code(&self) -> u8 {
        self.code
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

pub type CliResult<T = ()> = Result<T, CliError>;

/// Names a path for messages; `-` is standard input/output.
pub fn show(path: &Path) -> String {
    if path == Path::new("-") {
        "standard input/output".to_string()
    } else {
        path.display().to_string()
    }
}

/// Input bytes: a memory map of a regular file, or an owned buffer for `-`
/// and for files that cannot be mapped (pipes, empty files).
pub enum Input {
    Mapped(memmap2::Mmap),
    Owned(Vec<u8>),
}

impl std::ops::Deref for Input {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Input::Mapped(m) => m,
            Input::Owned(v) => v,
        }
    }
}

/// Reads a whole input, `-` meaning standard input.
pub fn read_input(path: &Path) -> CliResult<Input> {
    if path == Path::new("-") {
        let mut v = Vec::new();
        io::stdin()
            .lock()
            .read_to_end(&mut v)
            .map_err(|e| CliError::other(format!("cannot read standard input: {e}")))?;
        return Ok(Input::Owned(v));
    }
    let file = fs::File::open(path)
        .map_err(|e| CliError::other(format!("cannot open {}: {e}", path.display())))?;
    let meta = file
        .metadata()
        .map_err(|e| CliError::other(format!("cannot read {}: {e}", path.display())))?;
    if meta.is_dir() {
        return Err(CliError::input(format!(
            "{} is a directory, not a file",
            path.display()
        )));
    }
    if meta.is_file() && meta.len() > 0 {
        // SAFETY: the map is read-only; a file truncated by another process
        // while we read it is the documented hazard of memmap2, accepted by
        // every mmap-based tool (ripgrep, zstd --mmap).
        if let Ok(m) = unsafe { memmap2::Mmap::map(&file) } {
            return Ok(Input::Mapped(m));
        }
    }
    let mut v = Vec::new();
    let mut file = file;
    file.read_to_end(&mut v)
        .map_err(|e| CliError::other(format!("cannot read {}: {e}", path.display())))?;
    Ok(Input::Owned(v))
}

/// An output being written: a temporary file beside the destination, renamed
/// over it by [`AtomicOutput::commit`]. Dropped without commit, it is deleted.
pub enum AtomicOutput {
    Stdout(io::BufWriter<io::Stdout>),
    /// A destination that is not a regular file (`/dev/null`, a FIFO, a
    /// terminal): written in place, since renaming over it would replace
    /// the device node.
    Device(io::BufWriter<fs::File>, PathBuf),
    File {
        tmp: tempfile::NamedTempFile,
        writer: Option<io::BufWriter<fs::File>>,
        dest: PathBuf,
    },
}

impl AtomicOutput {
    /// Opens `dest` (or standard output for `-`). Refuses to replace an
    /// existing file unless `force`.
    pub fn create(dest: &Path, force: bool) -> CliResult<Self> {
        Self::create_with_permissions(dest, force, None)
    }

    /// Like [`AtomicOutput::create`], with the permissions the file gets
    /// (gzip-style: the input's); `None` keeps those of the file it replaces,
    /// or 0644. They are set on the temporary file before the rename, so the
    /// destination never has other permissions, even for a moment.
    pub fn create_with_permissions(
        dest: &Path,
        force: bool,
        permissions: Option<fs::Permissions>,
    ) -> CliResult<Self> {
        if dest == Path::new("-") {
            return Ok(AtomicOutput::Stdout(io::BufWriter::with_capacity(
                1 << 16,
                io::stdout(),
            )));
        }
        let existing = fs::metadata(dest).ok();
        if let Some(meta) = &existing {
            if meta.is_dir() {
                return Err(CliError::other(format!(
                    "{} is a directory; name an output file",
                    dest.display()
                )));
            }
            if !meta.is_file() {
                let f = fs::OpenOptions::new().write(true).open(dest).map_err(|e| {
                    CliError::other(format!("cannot write {}: {e}", dest.display()))
                })?;
                return Ok(AtomicOutput::Device(
                    io::BufWriter::with_capacity(1 << 16, f),
                    dest.to_path_buf(),
                ));
            }
            if !force {
                return Err(CliError::other(format!(
                    "{} already exists; use -f to overwrite it",
                    dest.display()
                )));
            }
        }
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".gcz-tmp-")
            .tempfile_in(&dir)
            .map_err(|e| {
                CliError::other(format!("cannot create a file in {}: {e}", dir.display()))
            })?;
        // tempfile creates files readable by the owner only; give the result
        // the permissions asked for, or those of the file it replaces, or the
        // usual 0644.
        #[cfg(not(unix))]
        let _ = permissions;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let perms = permissions
                .or_else(|| existing.map(|m| m.permissions()))
                .unwrap_or_else(|| fs::Permissions::from_mode(0o644));
            tmp.as_file()
                .set_permissions(perms)
                .map_err(|e| CliError::other(format!("cannot write {}: {e}", dest.display())))?;
        }
        let f = tmp
            .as_file()
            .try_clone()
            .map_err(|e| CliError::other(format!("cannot write {}: {e}", dest.display())))?;
        Ok(AtomicOutput::File {
            tmp,
            writer: Some(io::BufWriter::with_capacity(1 << 16, f)),
            dest: dest.to_path_buf(),
        })
    }

    /// Flushes and moves the file into place.
    pub fn commit(self) -> CliResult {
        match self {
            AtomicOutput::Stdout(mut w) => w
                .flush()
                .map_err(|e| CliError::other(format!("cannot write standard output: {e}"))),
            AtomicOutput::Device(mut w, dest) => w
                .flush()
                .map_err(|e| CliError::other(format!("cannot write {}: {e}", dest.display()))),
            AtomicOutput::File {
                tmp,
                mut writer,
                dest,
            } => {
                if let Some(mut w) = writer.take() {
                    w.flush().map_err(|e| {
                        CliError::other(format!("cannot write {}: {e}", dest.display()))
                    })?;
                }
                tmp.persist(&dest).map_err(|e| {
                    CliError::other(format!("cannot write {}: {}", dest.display(), e.error))
                })?;
                Ok(())
            }
        }
    }
}

impl Write for AtomicOutput {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            AtomicOutput::Stdout(w) => w.write(buf),
            AtomicOutput::Device(w, _) => w.write(buf),
            AtomicOutput::File { writer, .. } => writer
                .as_mut()
                .expect("writer present until commit")
                .write(buf),
        }
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        match self {
            AtomicOutput::Stdout(w) => w.write_all(buf),
            AtomicOutput::Device(w, _) => w.write_all(buf),
            AtomicOutput::File { writer, .. } => writer
                .as_mut()
                .expect("writer present until commit")
                .write_all(buf),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        match self {
            AtomicOutput::Stdout(w) => w.flush(),
            AtomicOutput::Device(w, _) => w.flush(),
            AtomicOutput::File { writer, .. } => writer
                .as_mut()
                .expect("writer present until commit")
                .flush(),
        }
    }
}

/// Writes a whole byte buffer to `dest` atomically.
pub fn write_output(dest: &Path, force: bool, bytes: &[u8]) -> CliResult {
    let mut out = AtomicOutput::create(dest, force)?;
    out.write_all(bytes)
        .map_err(|e| CliError::other(format!("cannot write {}: {e}", show(dest))))?;
    out.commit()
}
