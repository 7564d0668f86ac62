//! `gcz`: the command-line front end. It only parses arguments and calls the
//! libraries in `crates/`; every subcommand lives in its own module under
//! `src/cmd/`.

mod cmd;
mod util;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// gcz: a toolkit for 3D-printer G-code.
///
/// Compress G-code losslessly (`encode`/`decode`), convert it to and from the
/// paths.txt/corners.txt format, plan continuous Voronoi toolpaths, and stream
/// `.gcz` files to printers.
#[derive(Parser)]
#[command(name = "gcz", version, about, long_about = None)]
#[command(
    after_help = "Examples:\n  gcz encode part.gcode            # writes part.gcode.gcz\n  gcz decode part.gcode.gcz -o part.gcode\n  gcz to-paths part.gcode -o out/  # writes out/paths.txt and out/corners.txt\n  gcz from-paths out/ -o part2.gcode\n\nUse '-' for standard input or output."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compress G-code (or any file) losslessly to .gcz.
    Encode(cmd::encode::Args),
    /// Restore the original file from a .gcz, byte for byte.
    Decode(cmd::decode::Args),
    /// Show what a .gcz holds: sizes per stream and block, ratio, layers.
    Info(cmd::info::Args),
    /// Decode a .gcz and check its checksums without writing anything.
    Verify(cmd::verify::Args),
    /// Compare gcz with gzip/xz/zstd/bgcode over a directory of G-code.
    Bench(cmd::bench::Args),
    /// Convert G-code to the two-file paths.txt/corners.txt format.
    ToPaths(cmd::to_paths::Args),
    /// Convert paths.txt/corners.txt back to printable G-code.
    FromPaths(cmd::from_paths::Args),
    /// Plan continuous, U-turn-free Voronoi toolpaths for a solid.
    Plan(cmd::plan::Args),
    /// Find a closed walk covering every edge of a graph twice (JSON in).
    PlanGraph(cmd::plan_graph::Args),
    /// Draw one layer of a plan or a paths/corners pair as SVG.
    Render(cmd::render::Args),
    /// Convert Prusa binary G-code (.bgcode) to plain G-code, or plain G-code to .bgcode.
    Convert(cmd::convert::Args),
    /// Stream the G-code of a .gcz to standard output, optionally from a layer.
    Cat(cmd::cat::Args),
    /// Stream G-code or .gcz to a printer over the Marlin serial protocol.
    Send(cmd::send::Args),
}

/// glibc's malloc raises its mmap threshold to the largest block freed so
/// far, so after the first block the encoder's per-block buffers (up to
/// ~8 MiB each) come from its per-thread heaps, whose resident size creeps up
/// with the length of the file (measured: `encode -T 2` of a 1 GB file
/// 60-67 MB resident with the default, 50-52 MB with this). A fixed threshold
/// keeps buffers of 1 MiB and more in their own mappings, returned to the
/// system when freed.
fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes a malloc parameter; it is called before
    // any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

fn main() -> ExitCode {
    tune_allocator();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Encode(a) => cmd::encode::run(a),
        Command::Decode(a) => cmd::decode::run(a),
        Command::Info(a) => cmd::info::run(a),
        Command::Verify(a) => cmd::verify::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::ToPaths(a) => cmd::to_paths::run(a),
        Command::FromPaths(a) => cmd::from_paths::run(a),
        Command::Plan(a) => cmd::plan::run(a),
        Command::PlanGraph(a) => cmd::plan_graph::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Cat(a) => cmd::cat::run(a),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Send(a) => cmd::send::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gcz: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
