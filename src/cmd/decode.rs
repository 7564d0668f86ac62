//! `gcz decode IN.gcz [-o OUT]`: restore the original, byte for byte.
//! Every checksum is checked; on any error the output is removed. With
//! `--salvage`, the intact blocks of a damaged file are written instead.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use gcz_codec::Limits;

use super::encode::{codec_error, Progress};
use crate::util::{read_input, show, AtomicOutput, CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {
    /// The .gcz file (`-` for standard input).
    pub input: PathBuf,
    /// Output file (`-` for standard output). Default: the input without `.gcz`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Overwrite an existing output file.
    #[arg(short, long)]
    pub force: bool,
    /// Write the blocks that are intact from a damaged file (exit code 2 if any were lost).
    #[arg(long)]
    pub salvage: bool,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
    /// Threads decoding blocks (default: 2, or 1 on one CPU; each adds
    /// about two blocks of memory). The output does not depend on it.
    #[arg(short = 'T', long)]
    pub threads: Option<usize>,
    /// `gcode`: write a .bgcode-derived .gcz as plain G-code (libbgcode's
    /// binary-to-ascii) instead of the .bgcode.
    #[arg(long, value_parser = ["gcode"])]
    pub to: Option<String>,
}

fn default_output(input: &Path) -> CliResult<PathBuf> {
    if input == Path::new("-") {
        return Ok(PathBuf::from("-"));
    }
    let s = input.to_string_lossy();
    match s.strip_suffix(".gcz") {
        Some(stem) if !stem.is_empty() && !stem.ends_with('/') => Ok(PathBuf::from(stem)),
        _ => Err(CliError::other(format!(
            "{} does not end in .gcz; name the output with -o",
            input.display()
        ))),
    }
}

pub fn run(a: Args) -> CliResult {
    let output = match &a.output {
        Some(o) => o.clone(),
        None if a.to.is_some() => {
            let o = default_output(&a.input)?;
            let s = o.to_string_lossy();
            PathBuf::from(match s.strip_suffix(".bgcode") {
                Some(stem) => format!("{stem}.gcode"),
                None => format!("{s}.gcode"),
            })
        }
        None => default_output(&a.input)?,
    };
    if a.to.is_some() {
        return to_gcode(&a, &output);
    }
    if a.salvage {
        return salvage(&a, &output);
    }
    let mut perms = None;
    let (reader, size): (Box<dyn io::Read>, u64) = if a.input == Path::new("-") {
        (
            Box::new(io::BufReader::with_capacity(1 << 16, io::stdin().lock())),
            0,
        )
    } else {
        let f = fs::File::open(&a.input)
            .map_err(|e| CliError::other(format!("cannot open {}: {e}", a.input.display())))?;
        let m = f
            .metadata()
            .map_err(|e| CliError::other(format!("cannot read {}: {e}", a.input.display())))?;
        if m.is_dir() {
            return Err(CliError::input(format!(
                "{} is a directory, not a file",
                a.input.display()
            )));
        }
        perms = Some(m.permissions());
        (Box::new(io::BufReader::with_capacity(1 << 16, f)), m.len())
    };
    let mut out = AtomicOutput::create_with_permissions(&output, a.force, perms)?;
    let mut bar = Progress::new(&a.input.display().to_string(), size, a.quiet);
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = a.threads.unwrap_or(cpus.min(2)).max(1);
    let res = gcz_codec::decode_to_threads(reader, &mut out, &Limits::DEFAULT, threads, |n| {
        bar.update(n)
    });
    bar.finish();
    res.map_err(|e| match e {
        gcz_codec::Error::Io(e) if e.kind() != io::ErrorKind::UnexpectedEof => CliError::other(
            format!("decoding {} to {}: {e}", show(&a.input), show(&output)),
        ),
        e => codec_error(&a.input, e),
    })?;
    out.commit()?;
    Ok(())
}

/// `--to gcode`: the G-code text, written as libbgcode's binary-to-ascii.
fn to_gcode(a: &Args, output: &Path) -> CliResult {
    let data = read_input(&a.input)?;
    let mut text = Vec::new();
    let (_, section) =
        gcz_codec::decode_text_to_threads(&data[..], &mut text, &Limits::DEFAULT, 2, |_| {})
            .map_err(|e| codec_error(&a.input, e))?;
    let Some(section) = section else {
        return Err(CliError::input(format!(
            "{} was not made from a .bgcode: `gcz decode` gives its G-code",
            show(&a.input)
        )));
    };
    let ascii = section
        .to_ascii(&text)
        .map_err(|e| codec_error(&a.input, e))?;
    let mut out = AtomicOutput::create(output, a.force)?;
    out.write_all(&ascii)
        .and_then(|()| out.flush())
        .map_err(|e| CliError::other(format!("writing {}: {e}", show(output))))?;
    out.commit()
}

fn salvage(a: &Args, output: &Path) -> CliResult {
    let data = read_input(&a.input)?;
    let mut out = AtomicOutput::create(output, a.force)?;
    let rep = gcz_codec::salvage(&data, &mut out, &Limits::DEFAULT)
        .map_err(|e| CliError::other(format!("writing {}: {e}", show(output))))?;
    out.flush()
        .map_err(|e| CliError::other(format!("writing {}: {e}", show(output))))?;
    out.commit()?;
    // A .gcz of a .bgcode (version 3): the blocks hold its G-code text.
    if data.len() >= 10 && data[8..10] == [3, 0] {
        eprintln!(
            "gcz: {}: made from a .bgcode: what is salvaged is its G-code text, not the .bgcode",
            show(&a.input)
        );
    }
    if rep.lost.is_empty() {
        eprintln!(
            "gcz: {}: all {} blocks intact, {} bytes written",
            show(&a.input),
            rep.intact,
            rep.written
        );
        return Ok(());
    }
    for (from, to, why) in &rep.lost {
        if *to == u64::MAX {
            eprintln!("gcz: lost original bytes from {from} on: {why}");
        } else {
            eprintln!("gcz: lost original bytes {from}..{to}: {why}");
        }
    }
    Err(CliError::input(format!(
        "{}: salvaged {} intact blocks ({} bytes) to {}; {} damaged region(s) left out",
        show(&a.input),
        rep.intact,
        rep.written,
        show(output),
        rep.lost.len()
    )))
}
