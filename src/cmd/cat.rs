//! `gcz cat FILE.gcz [--from-layer N | --from-line N | --from-offset B]`:
//! stream the G-code of a `.gcz` to standard output, block by block (memory
//! bounded by the blocks, not the file), optionally starting at a layer, a
//! line or a byte offset of the decoded G-code (resume after a power loss).
//! Every block is checked before its bytes are written; a damaged block
//! stops the output there with an error naming the block.

use std::fs;
use std::io::{self, BufRead, Write};
use std::path::{Path, PathBuf};

use gcz_stream::{Decoder, Error};

use crate::util::{show, CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// The .gcz file (`-` for standard input; then no --from-* option).
    pub input: PathBuf,
    /// Start at the first line of this layer (0 = the start; layers as in FORMAT.md section 6).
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
