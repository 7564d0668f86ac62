//! `gcz._gcz`: the Rust half of the `gcz` Python package (PyO3).
//!
//! The Python package (`python/gcz/__init__.py`) wraps this module; users
//! import `gcz`, never `gcz._gcz`. Every function here releases the GIL
//! while it encodes, decodes or reads, and maps gcz's errors to Python
//! exceptions: damage, truncation, a foreign file or a seek beyond the file
//! is `gcz.GczError` (a `ValueError`, with a `block` attribute naming the
//! damaged block when there is one); a failure of the operating system is
//! `OSError` with the path.
//!
//! The reader ([`Reader`]) is `gcz_stream::Decoder` over a buffered file: it
//! holds one decoded block at a time (at most the block size, 2 MiB by
//! default, 8 KiB for the embedded profile) whatever the file's size, and
//! seeks through the file's index.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use gcz_codec::{EncodeOptions, Level, Limits, ModelChoice};
use gcz_stream::Decoder;

// Named `gcz.GczError` (where users catch it), defined here.
create_exception!(
    gcz,
    GczError,
    PyValueError,
    "A .gcz file is damaged, truncated or not a .gcz, or a request is beyond what it holds."
);

/// A failure before it reaches Python (built without the GIL).
enum Failure {
    /// Bad input: damage, truncation, a foreign file, a seek out of range.
    Input { msg: String, block: Option<u64> },
    /// The operating system refused (open, read, write, rename).
    Os {
        err: io::Error,
        path: Option<PathBuf>,
    },
}

impl Failure {
    fn os(err: io::Error, path: &Path) -> Self {
        Failure::Os {
            err,
            path: Some(path.to_path_buf()),
        }
    }

    fn stream(e: gcz_stream::Error, path: &Path) -> Self {
        if e.is_bad_input() {
            Failure::Input {
                msg: format!("{}: {e}", path.display()),
                block: e.block(),
            }
        } else {
            match e {
                gcz_stream::Error::Codec(gcz_codec::Error::Io(err)) => Failure::os(err, path),
                e => Failure::os(io::Error::other(e.to_string()), path),
            }
        }
    }

    fn codec(e: gcz_codec::Error, path: &Path) -> Self {
        Self::stream(gcz_stream::Error::Codec(e), path)
    }

    fn into_py(self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Input { msg, block } => {
                let e = GczError::new_err(msg);
                // An attribute on the instance; setting it cannot fail on an
                // exception object.
                let _ = e.value(py).setattr("block", block);
                e
            }
            Failure::Os { err, path } => {
                let errno = err.raw_os_error().unwrap_or(0);
                let text = match err.raw_os_error() {
                    Some(_) => io_text(&err),
                    None => err.to_string(),
                };
                match path {
                    // OSError(errno, strerror, filename) becomes the
                    // matching subclass (FileNotFoundError, ...).
                    Some(p) => PyOSError::new_err((errno, text, p.display().to_string())),
                    None => PyOSError::new_err((errno, text)),
                }
            }
        }
    }
}

/// The OS's message without Rust's " (os error N)" suffix.
fn io_text(e: &io::Error) -> String {
    let s = e.to_string();
    match s.rfind(" (os error ") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

type Res<T> = Result<T, Failure>;

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// Writes `dest` through a temporary file beside it, renamed over it only
/// when `body` succeeds; on failure nothing is left behind.
fn write_atomic<T>(dest: &Path, body: impl FnOnce(&mut dyn Write) -> Res<T>) -> Res<T> {
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = tempfile::Builder::new()
        .prefix(".gcz-tmp-")
        .tempfile_in(&dir)
        .map_err(|e| Failure::os(e, &dir))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let perms = std::fs::metadata(dest)
            .map(|m| m.permissions())
            .unwrap_or_else(|_| std::fs::Permissions::from_mode(0o644));
        tmp.as_file()
            .set_permissions(perms)
            .map_err(|e| Failure::os(e, dest))?;
    }
    let file = tmp
        .as_file()
        .try_clone()
        .map_err(|e| Failure::os(e, dest))?;
    let mut w = io::BufWriter::with_capacity(1 << 16, file);
    let out = body(&mut w)?;
    w.flush().map_err(|e| Failure::os(e, dest))?;
    drop(w);
    tmp.persist(dest).map_err(|e| Failure::os(e.error, dest))?;
    Ok(out)
}

fn open_file(path: &Path) -> Res<(File, u64)> {
    let f = File::open(path).map_err(|e| Failure::os(e, path))?;
    let m = f.metadata().map_err(|e| Failure::os(e, path))?;
    if m.is_dir() {
        return Err(Failure::Input {
            msg: format!("{} is a directory, not a file", path.display()),
            block: None,
        });
    }
    Ok((f, m.len()))
}

fn stats_dict<'py>(py: Python<'py>, items: &[(&str, u64)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in items {
        d.set_item(*k, *v)?;
    }
    Ok(d)
}

/// Compresses the G-code file `src` to `dst` (see `gcz.encode`).
#[pyfunction]
#[pyo3(signature = (src, dst, profile = "default", level = None, block_size = None, threads = None))]
fn encode<'py>(
    py: Python<'py>,
    src: PathBuf,
    dst: PathBuf,
    profile: &str,
    level: Option<i32>,
    block_size: Option<usize>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = options(profile, level, block_size)?;
    let threads = threads.unwrap_or_else(default_threads).max(1);
    let st = py
        .detach(|| -> Res<gcz_codec::EncodeStats> {
            let (f, len) = open_file(&src)?;
            let r = BufReader::with_capacity(1 << 16, f);
            write_atomic(&dst, |w| {
                gcz_codec::encode_reader_threads(r, w, &opts, Some(len), threads, |_| {}).map_err(
                    |e| match e {
                        gcz_codec::Error::Io(err) => Failure::os(err, &src),
                        e => Failure::codec(e, &src),
                    },
                )
            })
        })
        .map_err(|f| f.into_py(py))?;
    stats_dict(
        py,
        &[
            ("original_size", st.original_size),
            ("encoded_size", st.encoded_size),
            ("blocks", st.blocks),
            ("lines", st.lines),
            ("layers", st.layers),
        ],
    )
}

fn options(
    profile: &str,
    level: Option<i32>,
    block_size: Option<usize>,
) -> PyResult<EncodeOptions> {
    let mut opts = match profile {
        "default" => EncodeOptions::default(),
        "fast" => EncodeOptions::level(Level::Fast),
        "max" => EncodeOptions::level(Level::Max),
        "embedded" => EncodeOptions::embedded(),
        "verbatim" => EncodeOptions {
            model: ModelChoice::Verbatim,
            ..EncodeOptions::default()
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "profile must be 'default', 'fast', 'max', 'embedded' or 'verbatim', not {other:?}"
            )))
        }
    };
    if let Some(level) = level {
        if !(1..=22).contains(&level) {
            return Err(PyValueError::new_err(format!(
                "level must be between 1 and 22, not {level}"
            )));
        }
        opts.zstd_level = level;
    }
    if let Some(b) = block_size {
        if b == 0 || b > gcz_codec::encoder::MAX_BLOCK_SIZE {
            return Err(PyValueError::new_err(format!(
                "block_size must be between 1 and {} bytes, not {b}",
                gcz_codec::encoder::MAX_BLOCK_SIZE
            )));
        }
        opts.block_size = b;
    }
    Ok(opts)
}

/// Restores the original of the `.gcz` file `src` to `dst` (see `gcz.decode`).
#[pyfunction]
#[pyo3(signature = (src, dst, threads = None))]
fn decode<'py>(
    py: Python<'py>,
    src: PathBuf,
    dst: PathBuf,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = threads.unwrap_or_else(default_threads).max(1);
    let st = py
        .detach(|| -> Res<gcz_codec::DecodeStats> {
            let (f, _) = open_file(&src)?;
            let r = BufReader::with_capacity(1 << 16, f);
            write_atomic(&dst, |w| {
                gcz_codec::decode_to_threads(r, w, &Limits::DEFAULT, threads, |_| {})
                    .map_err(|e| Failure::codec(e, &src))
            })
        })
        .map_err(|f| f.into_py(py))?;
    stats_dict(
        py,
        &[("original_size", st.original_size), ("blocks", st.blocks)],
    )
}

/// Decodes `path` and checks every checksum without writing (see `gcz.verify`).
#[pyfunction]
#[pyo3(signature = (path, threads = None))]
fn verify<'py>(
    py: Python<'py>,
    path: PathBuf,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = threads.unwrap_or_else(default_threads).max(1);
    let st = py
        .detach(|| -> Res<gcz_codec::DecodeStats> {
            let (f, _) = open_file(&path)?;
            let r = BufReader::with_capacity(1 << 16, f);
            gcz_codec::decode_to_threads(r, io::sink(), &Limits::DEFAULT, threads, |_| {})
                .map_err(|e| Failure::codec(e, &path))
        })
        .map_err(|f| f.into_py(py))?;
    stats_dict(
        py,
        &[("original_size", st.original_size), ("blocks", st.blocks)],
    )
}

/// What `gcz info --json` prints for `path`, as a JSON text (the Python
/// side parses it).
#[pyfunction]
fn info_json(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    py.detach(|| -> Res<String> {
        let (f, _) = open_file(&path)?;
        // SAFETY: the map is read-only and dropped before returning; a file
        // changed underneath by another process gives wrong bytes (caught by
        // the checksums), not undefined behaviour in safe code we rely on.
        let map = unsafe { memmap2::Mmap::map(&f) }.map_err(|e| Failure::os(e, &path))?;
        let info =
            gcz_codec::inspect(&map, &Limits::DEFAULT).map_err(|e| Failure::codec(e, &path))?;
        serde_json::to_string(&info).map_err(|e| Failure::Os {
            err: io::Error::other(e),
            path: Some(path.clone()),
        })
    })
    .map_err(|f| f.into_py(py))
}

/// Compresses G-code held in memory (see `gcz.compress`).
#[pyfunction]
#[pyo3(signature = (data, profile = "default", level = None, block_size = None))]
fn compress<'py>(
    py: Python<'py>,
    data: &[u8],
    profile: &str,
    level: Option<i32>,
    block_size: Option<usize>,
) -> PyResult<Bound<'py, PyBytes>> {
    let opts = options(profile, level, block_size)?;
    let out = py
        .detach(|| gcz_codec::encode(data, &opts))
        .map_err(|e| Failure::codec(e, Path::new("<bytes>")).into_py(py))?;
    Ok(PyBytes::new(py, &out))
}

/// Restores G-code from a `.gcz` held in memory (see `gcz.decompress`).
#[pyfunction]
fn decompress<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyBytes>> {
    let out = py
        .detach(|| gcz_codec::decode(data))
        .map_err(|e| Failure::codec(e, Path::new("<bytes>")).into_py(py))?;
    Ok(PyBytes::new(py, &out))
}

/// An open `.gcz` decoded on demand.
struct Open {
    dec: Decoder<BufReader<File>>,
    /// Offset of the next byte handed out (may be past the end after a seek
    /// there, as for a Python file).
    pos: u64,
    size: u64,
}

/// A binary, seekable, read-only view of a `.gcz` file's decoded G-code.
/// Python code uses it through `gcz.open`, which wraps it in an
/// `io.BufferedIOBase`.
#[pyclass(module = "gcz._gcz", name = "Reader")]
struct Reader {
    path: PathBuf,
    state: Mutex<Option<Open>>,
}

fn closed() -> Failure {
    Failure::Input {
        msg: "I/O operation on a closed gcz reader".into(),
        block: None,
    }
}

impl Reader {
    fn lock(&self) -> MutexGuard<'_, Option<Open>> {
        // A panic inside a read cannot leave the decoder half-updated in a
        // way that matters more than the error already raised.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Runs `f` on the open decoder with the GIL released. The lock is
    /// taken after the GIL is released, so a thread waiting for it never
    /// holds the GIL the owner needs to return.
    fn with<'py, T: Send>(
        &self,
        py: Python<'py>,
        f: impl FnOnce(&mut Open, &Path) -> Res<T> + Send,
    ) -> PyResult<T> {
        py.detach(|| {
            let mut g = self.lock();
            match g.as_mut() {
                Some(o) => f(o, &self.path),
                None => Err(closed()),
            }
        })
        .map_err(|e| e.into_py(py))
    }
}

fn read_up_to(o: &mut Open, n: usize, path: &Path) -> Res<Vec<u8>> {
    let want = n.min(o.size.saturating_sub(o.pos) as usize);
    let mut buf = vec![0u8; want];
    let mut got = 0;
    while got < want {
        match o.dec.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(read_failure(e, path)),
        }
    }
    buf.truncate(got);
    o.pos += got as u64;
    Ok(buf)
}

/// The decoder's `io::Read` wraps its errors in `InvalidData`; unwrap them
/// back into gcz's own.
fn read_failure(e: io::Error, path: &Path) -> Failure {
    if e.kind() == io::ErrorKind::InvalidData {
        if let Some(inner) = e
            .get_ref()
            .and_then(|x| x.downcast_ref::<gcz_stream::Error>())
        {
            return Failure::Input {
                msg: format!("{}: {inner}", path.display()),
                block: inner.block(),
            };
        }
    }
    Failure::os(e, path)
}

#[pymethods]
impl Reader {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let open = py
            .detach(|| -> Res<Open> {
                let (f, _) = open_file(&path)?;
                let dec = Decoder::open_seekable(BufReader::with_capacity(1 << 16, f))
                    .map_err(|e| Failure::stream(e, &path))?;
                let size = dec.original_size().unwrap_or(0);
                Ok(Open { dec, pos: 0, size })
            })
            .map_err(|e| e.into_py(py))?;
        Ok(Reader {
            path,
            state: Mutex::new(Some(open)),
        })
    }

    /// Size of the decoded G-code in bytes (from the index).
    #[getter]
    fn size(&self, py: Python<'_>) -> PyResult<u64> {
        self.with(py, |o, _| Ok(o.size))
    }

    /// Number of lines of the decoded G-code (`\n` count, plus one for an
    /// unterminated last line).
    #[getter]
    fn lines(&self, py: Python<'_>) -> PyResult<u64> {
        self.with(py, |o, p| {
            let ends = o.dec.line_ends().map_err(|e| Failure::stream(e, p))?;
            // The index counts `\n`; an unterminated last line is one
            // more. Look at the last byte, then come back.
            let last_open = if o.size == 0 {
                false
            } else {
                let keep = o.pos;
                seek_offset(o, o.size - 1, p)?;
                let last = read_up_to(o, 1, p)?;
                seek_offset(o, keep, p)?;
                last != b"\n"
            };
            Ok(ends + u64::from(last_open))
        })
    }

    /// Number of layers: the last layer's number + 1 (layer 0 is the start
    /// G-code; FORMAT.md section 6). Decodes the last block.
    #[getter]
    fn layers(&self, py: Python<'_>) -> PyResult<u64> {
        self.with(py, |o, p| {
            o.dec.layer_count().map_err(|e| Failure::stream(e, p))
        })
    }

    /// Reads up to `n` bytes (all that remain if `n` is negative or None).
    #[pyo3(signature = (n = -1))]
    fn read<'py>(&self, py: Python<'py>, n: Option<i64>) -> PyResult<Bound<'py, PyBytes>> {
        let n = match n {
            Some(k) if k >= 0 => usize::try_from(k).unwrap_or(usize::MAX),
            _ => usize::MAX,
        };
        let v = self.with(py, |o, p| read_up_to(o, n, p))?;
        Ok(PyBytes::new(py, &v))
    }

    /// Reads one line, `\n` included (at most `limit` bytes if `limit` >= 0);
    /// empty at the end.
    #[pyo3(signature = (limit = -1))]
    fn readline<'py>(&self, py: Python<'py>, limit: Option<i64>) -> PyResult<Bound<'py, PyBytes>> {
        let limit = match limit {
            Some(k) if k >= 0 => usize::try_from(k).unwrap_or(usize::MAX),
            _ => usize::MAX,
        };
        let v = self.with(py, |o, p| {
            let mut out = Vec::new();
            if o.pos >= o.size {
                return Ok(out);
            }
            while out.len() < limit {
                let buf = o.dec.fill_buf().map_err(|e| read_failure(e, p))?;
                if buf.is_empty() {
                    break;
                }
                let room = limit - out.len();
                let (take, done) = match buf.iter().take(room).position(|&c| c == b'\n') {
                    Some(i) => (i + 1, true),
                    None => (buf.len().min(room), false),
                };
                out.extend_from_slice(&buf[..take]);
                o.dec.consume(take);
                o.pos += take as u64;
                if done {
                    break;
                }
            }
            Ok(out)
        })?;
        Ok(PyBytes::new(py, &v))
    }

    /// Offset of the next byte in the decoded G-code.
    fn tell(&self, py: Python<'_>) -> PyResult<u64> {
        self.with(py, |o, _| Ok(o.pos))
    }

    /// Moves to `offset` (whence 0: from the start, 1: from here, 2: from
    /// the end) and returns the new offset. Seeks through the index: the
    /// block holding the offset is decoded, nothing before it.
    #[pyo3(signature = (offset, whence = 0))]
    fn seek(&self, py: Python<'_>, offset: i64, whence: i32) -> PyResult<u64> {
        if !(0..=2).contains(&whence) {
            return Err(PyValueError::new_err(format!(
                "whence must be 0, 1 or 2, not {whence}"
            )));
        }
        self.with(py, |o, p| {
            let base = match whence {
                0 => 0,
                1 => o.pos as i128,
                _ => o.size as i128,
            };
            let target = base + offset as i128;
            if target < 0 {
                return Err(Failure::Input {
                    msg: format!("negative seek position {target}"),
                    block: None,
                });
            }
            let target = u64::try_from(target).unwrap_or(u64::MAX);
            seek_offset(o, target, p)?;
            Ok(target)
        })
    }

    /// Moves to the first line of layer `n` (0 is the start of the file)
    /// and returns its byte offset.
    fn seek_layer(&self, py: Python<'_>, n: u64) -> PyResult<u64> {
        self.with(py, |o, p| {
            o.dec.seek_to_layer(n).map_err(|e| Failure::stream(e, p))?;
            o.pos = o.dec.position().map_err(|e| Failure::stream(e, p))?.offset;
            Ok(o.pos)
        })
    }

    /// Moves to the start of line `n` (0-based) and returns its byte offset.
    fn seek_line(&self, py: Python<'_>, n: u64) -> PyResult<u64> {
        self.with(py, |o, p| {
            o.dec.seek_to_line(n).map_err(|e| Failure::stream(e, p))?;
            o.pos = o.dec.position().map_err(|e| Failure::stream(e, p))?.offset;
            Ok(o.pos)
        })
    }

    /// Where the reader stands: block, offset in the block, byte offset,
    /// 0-based line and layer of the next byte.
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let at = self.with(py, |o, p| {
            if o.pos >= o.size {
                seek_offset(o, o.size, p)?;
            }
            o.dec.position().map_err(|e| Failure::stream(e, p))
        })?;
        stats_dict(
            py,
            &[
                ("block", at.block),
                ("offset_in_block", at.offset_in_block),
                ("offset", at.offset),
                ("line", at.line),
                ("layer", at.layer),
            ],
        )
    }

    /// Releases the file; later calls raise.
    fn close(&self, py: Python<'_>) {
        py.detach(|| {
            self.lock().take();
        });
    }

    /// True once closed.
    #[getter]
    fn closed(&self, py: Python<'_>) -> bool {
        py.detach(|| self.lock().is_none())
    }
}

fn seek_offset(o: &mut Open, target: u64, p: &Path) -> Res<()> {
    o.dec
        .seek_to_offset(target.min(o.size))
        .map_err(|e| Failure::stream(e, p))?;
    o.pos = target;
    Ok(())
}

/// The Rust half of the `gcz` package.
#[pymodule]
fn _gcz(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GczError", m.py().get_type::<GczError>())?;
    m.add_class::<Reader>()?;
    m.add_function(wrap_pyfunction!(encode, m)?)?;
    m.add_function(wrap_pyfunction!(decode, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(info_json, m)?)?;
    m.add_function(wrap_pyfunction!(compress, m)?)?;
    m.add_function(wrap_pyfunction!(decompress, m)?)?;
    Ok(())
}
