//! `gcz cat` (being written by the streaming-decoder work).
use crate::util::{CliError, CliResult};

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_a: Args) -> CliResult {
    Err(CliError::other("this subcommand is not built yet"))
}
