//! `gcz cat FILE.gcz [--from-layer N | --from-line N | --from-offset B]`:
//! stream the G-code of a `.gcz` to standard output, block by block (memory
//! bounded by the blocks, not the file), optionally starting at a layer, a
//! line or a byte offset of the decoded G-code (resume after a power loss).
//! Every block is checked before its bytes are written; a damaged block
//! stops the output there with an error naming the block.
//!
//! A plain G-code file works too (`gcz cat part.gcode --from-layer 12`; a
//! file without the `.gcz` magic, unless its name ends in `.gcz`):
//! the same layer numbering (FORMAT.md section 6, `gcz_gcode::layers`), so
//! `--from-layer N` starts at the same line for a `.gcz` and for the G-code
//! it was made from, and where `gcz send --from-layer N` starts.

use std::fs;
use std::io::{self, BufRead, Read, Seek, Write};
use std::path::{Path, PathBuf};

use gcz_stream::{Decoder, Error};

use crate::util::{read_input, show, CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// The .gcz file, or a plain G-code file (`-` for a .gcz on standard
    /// input; then no --from-* option).
    pub input: PathBuf,
    /// Start at the first line of this layer (0 = the start G-code, 1 = the
    /// first printed layer; layers as in FORMAT.md section 6).
    #[arg(long, value_name = "N", conflicts_with_all = ["from_line", "from_offset"])]
    pub from_layer: Option<u64>,
    /// Start at this line (0-based: the line after the N-th newline).
    #[arg(long, value_name = "N", conflicts_with = "from_offset")]
    pub from_line: Option<u64>,
    /// Start at this byte of the decoded G-code (e.g. Marlin's sdpos).
    #[arg(long, value_name = "B")]
    pub from_offset: Option<u64>,
}

fn stream_error(path: &Path, e: Error) -> CliError {
    let msg = format!("{}: {e}", show(path));
    if e.is_bad_input() {
        CliError::input(msg)
    } else {
        CliError::other(msg)
    }
}

/// Copies the decoder's bytes to `out`; a closed pipe (`gcz cat | head`) ends quietly.
fn pump<R: io::Read>(path: &Path, d: &mut Decoder<R>, out: &mut impl Write) -> CliResult {
    loop {
        let buf = d.fill_block().map_err(|e| stream_error(path, e))?;
        if buf.is_empty() {
            break;
        }
        let n = buf.len();
        match out.write_all(buf) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => return Ok(()),
            Err(e) => {
                return Err(CliError::other(format!("writing standard output: {e}")));
            }
        }
        d.consume(n);
    }
    match out.flush() {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::other(format!("writing standard output: {e}"))),
    }
}

/// True if the file starts with the `.gcz` magic.
fn is_gcz(f: &mut fs::File) -> io::Result<bool> {
    let magic = gcz_codec::container::MAGIC;
    let mut head = [0u8; 8];
    let mut got = 0;
    while got < head.len() {
        match f.read(&mut head[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    f.seek(io::SeekFrom::Start(0))?;
    Ok(got == magic.len() && head == magic)
}

/// Where `--from-layer` / `--from-line` / `--from-offset` start in plain
/// G-code.
fn plain_start(a: &Args, data: &[u8]) -> CliResult<usize> {
    if let Some(b) = a.from_offset {
        return match usize::try_from(b) {
            Ok(b) if b <= data.len() => Ok(b),
            _ => Err(CliError::input(format!(
                "{}: byte {b} is past the end (the file has {} bytes)",
                show(&a.input),
                data.len()
            ))),
        };
    }
    if let Some(n) = a.from_line {
        if n == 0 {
            return Ok(0);
        }
        return match memchr_nth(data, n) {
            Some(at) => Ok(at),
            None => Err(CliError::input(format!(
                "{}: line {n} is past the end",
                show(&a.input)
            ))),
        };
    }
    let Some(layer) = a.from_layer else {
        return Ok(0);
    };
    gcz_gcode::layers::layer_start(data, layer).map_err(|last| {
        CliError::input(format!(
            "{}: layer {layer} is past the end (the file has layers 0..={last})",
            show(&a.input),
        ))
    })
}

/// The offset after the `n`-th `\n` (n >= 1), if there is a byte or the
/// end of the file there.
fn memchr_nth(data: &[u8], n: u64) -> Option<usize> {
    let mut k = 0u64;
    for (i, c) in data.iter().enumerate() {
        if *c == b'\n' {
            k += 1;
            if k == n {
                return Some(i + 1);
            }
        }
    }
    None
}

/// `gcz cat` of a plain G-code file.
fn plain(a: &Args, out: &mut impl Write) -> CliResult {
    let data = read_input(&a.input)?;
    let at = plain_start(a, &data)?;
    match out.write_all(&data[at..]).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::other(format!("writing standard output: {e}"))),
    }
}

pub fn run(a: Args) -> CliResult {
    let stdout = io::stdout();
    let mut out = io::BufWriter::with_capacity(1 << 16, stdout.lock());
    let seeking = a.from_layer.is_some() || a.from_line.is_some() || a.from_offset.is_some();
    if a.input == Path::new("-") {
        if seeking {
            return Err(CliError::input(
                "--from-layer/--from-line/--from-offset need a .gcz file, not standard input (it cannot seek)",
            ));
        }
        let stdin = io::stdin();
        let r = io::BufReader::with_capacity(1 << 16, stdin.lock());
        let mut d = Decoder::open(r).map_err(|e| stream_error(&a.input, e))?;
        return pump(&a.input, &mut d, &mut out);
    }
    let f = fs::File::open(&a.input)
        .map_err(|e| CliError::other(format!("cannot open {}: {e}", a.input.display())))?;
    let meta = f
        .metadata()
        .map_err(|e| CliError::other(format!("cannot read {}: {e}", a.input.display())))?;
    if meta.is_dir() {
        return Err(CliError::input(format!(
            "{} is a directory, not a file",
            a.input.display()
        )));
    }
    // Plain G-code: a file without the magic, unless it is named `.gcz`
    // (then it is a damaged or foreign file, and decoding says so).
    let named_gcz = a
        .input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gcz"));
    let mut f = f;
    if !named_gcz
        && !is_gcz(&mut f)
            .map_err(|e| CliError::other(format!("cannot read {}: {e}", a.input.display())))?
    {
        return plain(&a, &mut out);
    }
    let r = io::BufReader::with_capacity(1 << 16, f);
    if !seeking {
        // Front to back: the whole-file checks (index, footer, content xxh3) run too.
        let mut d = Decoder::open(r).map_err(|e| stream_error(&a.input, e))?;
        return pump(&a.input, &mut d, &mut out);
    }
    let mut d = Decoder::open_seekable(r).map_err(|e| stream_error(&a.input, e))?;
    let sought = if let Some(l) = a.from_layer {
        d.seek_to_layer(l)
    } else if let Some(l) = a.from_line {
        d.seek_to_line(l)
    } else if let Some(b) = a.from_offset {
        d.seek_to_offset(b)
    } else {
        Ok(())
    };
    sought.map_err(|e| stream_error(&a.input, e))?;
    pump(&a.input, &mut d, &mut out)
}
