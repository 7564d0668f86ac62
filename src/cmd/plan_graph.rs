//! `gcz plan-graph GRAPH.json [--algorithm NAME] [--start X,Y] [--json]`:
//! reads a graph (`{"nodes":[{"id":0,"x":..,"y":..},...],"edges":[[0,1],...]}`),
//! finds a walk that traverses every edge twice (closed walks per connected
//! component, joined by fast travels) and prints it with its metrics.

use crate::util::{read_input, show, CliError, CliResult};
use gcz_traverse::json::{parse_graph, plan_report};
use gcz_traverse::{Error, Point, ALGORITHMS};
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(after_help = "Algorithms: naive, improved-naive, yaman, hierholzer, \
modified-hierholzer, converter, proposed (default; on one graph it is \
modified-hierholzer with the converter fallback).\n\nExample:\n  gcz plan-graph \
field.json --algorithm modified-hierholzer --start 0,0 --json")]
pub struct Args {
    /// The graph as JSON ('-' for standard input).
    pub graph: PathBuf,
    /// Which algorithm plans the walk.
    #[arg(long, default_value = "proposed")]
    pub algorithm: String,
    /// Start at the node nearest to this point ("X,Y"); default: the first
    /// node with an edge.
    #[arg(long, value_parser = parse_point)]
    pub start: Option<Point>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Run every algorithm and print one line (text) or object (JSON) each.
    #[arg(long, conflicts_with = "algorithm")]
    pub all: bool,
}

fn parse_point(s: &str) -> Result<Point, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("{s:?} is not X,Y"))?;
    let p = Point::new(
        x.trim().parse().map_err(|e| format!("{x:?}: {e}"))?,
        y.trim().parse().map_err(|e| format!("{y:?}: {e}"))?,
    );
    if p.x.is_finite() && p.y.is_finite() {
        Ok(p)
    } else {
        Err(format!("{s:?} is not a finite point"))
    }
}

pub fn run(a: Args) -> CliResult {
    let bytes = read_input(&a.graph)?;
    let g = parse_graph(&bytes).map_err(|e| CliError::input(format!("{}: {e}", show(&a.graph))))?;
    let names: Vec<&str> = if a.all {
        ALGORITHMS.to_vec()
    } else {
        vec![a.algorithm.as_str()]
    };
    let mut out = String::new();
    let mut reports = Vec::new();
    for name in names {
        let r = plan_report(&g, name, a.start).map_err(|e| match e {
            Error::UnknownAlgorithm(_) => CliError::input(e.to_string()),
            e => CliError::other(format!("{name}: {e}")),
        })?;
        if a.json {
            reports.push(r);
        } else {
            out.push_str(&r.to_text());
        }
    }
    if a.json {
        let body = if a.all {
            let v: Vec<String> = reports.iter().map(|r| r.to_json()).collect();
            format!("[{}]", v.join(","))
        } else {
            reports.first().map(|r| r.to_json()).unwrap_or_default()
        };
        out.push_str(&body);
        out.push('\n');
    }
    let mut so = std::io::stdout().lock();
    so.write_all(out.as_bytes())
        .and_then(|_| so.flush())
        .map_err(|e| CliError::other(format!("cannot write standard output: {e}")))
}
