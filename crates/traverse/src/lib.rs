//! gcz-traverse: the planner's graph -> path stage, on a plain graph.
//!
//! A layer of a Voronoi print is a planar graph (cell corners and cell
//! edges). Every edge is doubled so that every node has even degree and the
//! graph is Eulerian; a layer's path is then a closed walk that traverses
//! every edge exactly twice (Yaman et al., as used by the seed thesis). Two
//! things make such a walk print well: no fast travel inside a connected
//! region (the nozzle never stops extruding) and no U-turn (going u->v and
//! straight back v->u, which needs a full stop).
//!
//! This crate implements the thesis's algorithms on a plain [`Graph`]
//! (nodes with caller-given stable ids and x, y; undirected simple edges),
//! so they serve coverage robots as well as printers:
//!
//! | name | module | thesis |
//! |---|---|---|
//! | `naive` | [`naive`] | 4.1.1, Algorithm 9 |
//! | `improved-naive` | [`improved_naive`] | 4.1.2, Algorithm 10 |
//! | `yaman` | [`yaman`] | 4.1.3, Algorithm 11 |
//! | `hierholzer` | [`hierholzer`] | 3.1.1, Algorithm 1 |
//! | `modified-hierholzer` | [`modified_hierholzer`] | 3.1.2, Algorithm 2 |
//! | `converter` | [`converter`] | 3.2, Algorithms 3-4 (on top of hierholzer) |
//! | `proposed` | [`proposed`] | 3.3, Algorithms 5-7 (layer after layer: a [`ProposedUpdater`], the [`LayerUpdater`]) |
//!
//! [`ProposedCells`] is the proposed method read literally (the thesis's
//! cell test and enlarger), for following or comparing with the thesis; it
//! is not one of the names above.
//!
//! Several connected components (islands) are visited nearest-first, joined
//! by one [`Step::Travel`] each, and a walk starts at the node nearest to the
//! `start` point (where the previous layer ended, thesis 4.7.1).
//!
//! Guarantees (tested): every walk passes [`validate`]; all but the two
//! naive algorithms make no travel inside a component; modified-hierholzer,
//! converter and proposed leave only forced U-turns (one per degree-1 node
//! not at a walk's start), so none on graphs of minimum degree 2 (the proof
//! is in the `transitions` module). [`Traversal::plan_report`] says how many
//! U-turns an algorithm left before its fallback and how many are forced.
//! [`json`] reads and writes the `gcz plan-graph` format, [`generate`] makes
//! grids, sliced discs, random planar and random graphs and the thesis's
//! example graphs.
//!
//! ```
//! use gcz_traverse::{by_name, generate, metrics, validate};
//!
//! let g = generate::grid(3); // 3 x 3 square cells
//! let alg = by_name("modified-hierholzer").unwrap();
//! let walk = alg.plan(&g, None).unwrap();
//! validate(&g, &walk).unwrap(); // every edge exactly twice
//! let m = metrics(&g, &walk);
//! assert_eq!(m.fast_travels, 0);
//! assert_eq!(m.u_turns, 0);
//! assert_eq!(m.edges_doubled, g.edge_count());
//! ```

mod components;
pub mod converter;
pub(crate) mod faces;
pub mod generate;
mod graph;
pub mod hierholzer;
pub mod improved_naive;
pub mod json;
pub mod modified_hierholzer;
pub mod naive;
pub mod proposed;
mod splice;
pub(crate) mod transitions;
mod walk;
pub mod yaman;

pub use graph::{Graph, NodeId, Point};
pub use proposed::{Proposed, ProposedCells, ProposedUpdater, UpdateStats};
pub use walk::{metrics, validate, Metrics, Step, Walk};

/// Everything that can go wrong. Graph-building errors name the node or
/// edge by its position in the input; walk errors name the step.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    #[error("node {node} (id {id}): id used twice")]
    DuplicateNode { node: usize, id: NodeId },
    #[error("node {node} (id {id}): coordinate is not a finite number")]
    NonFinite { node: usize, id: NodeId },
    #[error("edge {edge}: node id {id} is not defined")]
    UnknownNode { edge: usize, id: NodeId },
    #[error("edge {edge}: joins node {id} to itself")]
    SelfLoop { edge: usize, id: NodeId },
    #[error("edge {edge}: {a}-{b} is given twice (edges are undirected and simple)")]
    DuplicateEdge { edge: usize, a: NodeId, b: NodeId },
    #[error("too many {what} (more than 2^30)")]
    TooLarge { what: &'static str },
    #[error("graph JSON, line {line} column {column}: {message}")]
    Json {
        line: usize,
        column: usize,
        message: String,
    },
    #[error("walk step {step}: node {id} is not in the graph")]
    UnknownStep { step: usize, id: NodeId },
    #[error("walk step {step}: {a}-{b} is not an edge")]
    NotAnEdge { step: usize, a: NodeId, b: NodeId },
    #[error("edge {a}-{b} is traversed {count} times, not twice{}", step.map(|s| format!(" (at step {s})")).unwrap_or_default())]
    EdgeCount {
        a: NodeId,
        b: NodeId,
        count: usize,
        step: Option<usize>,
    },
    #[error("walk step {step}: a travel must join two segments")]
    BadTravel { step: usize },
    #[error("walk step {step}: a segment of a single node")]
    LoneNode { step: usize },
    #[error("unknown algorithm {0:?} (known: {known})", known = ALGORITHMS.join(", "))]
    UnknownAlgorithm(String),
}

/// An algorithm that plans one layer's walk from scratch.
pub trait Traversal {
    /// The name [`by_name`] knows it by.
    fn name(&self) -> &'static str;
    /// A walk that traverses every edge of `g` exactly twice, starting at
    /// the node nearest to `start` (or at the first node with an edge).
    fn plan(&self, g: &Graph, start: Option<Point>) -> Result<Walk, Error> {
        self.plan_report(g, start).map(|p| p.walk)
    }
    /// [`Traversal::plan`] plus what the algorithm had to do to get there.
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error>;
}

/// A walk and how it was obtained.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Planned {
    pub walk: Walk,
    /// U-turns the algorithm itself left before the converter fallback
    /// removed those it could (0 when no fallback was needed or the
    /// algorithm has none).
    pub u_turns_before_fallback: usize,
    /// U-turns no walk can avoid: one per degree-1 node, except when the
    /// walk starts at that node.
    pub forced_u_turns: usize,
}

impl Planned {
    /// A walk of `g` from an algorithm without a fallback: the forced
    /// U-turns counted, none left before a fallback.
    pub(crate) fn without_fallback(g: &Graph, walk: Walk) -> Planned {
        let forced_u_turns = components::forced_u_turns(g, &walk);
        Planned {
            walk,
            u_turns_before_fallback: 0,
            forced_u_turns,
        }
    }
}

/// The thesis's between-layer method: plan layer n+1 by updating the walk
/// of layer n. An updater may keep what it needs from one layer to the
/// next (hence `&mut self`): use one per sequence of layers, planning the
/// first layer with [`LayerUpdater::plan_first`].
pub trait LayerUpdater {
    /// Plans a layer from scratch (the first of a sequence), as
    /// [`Traversal::plan`] does.
    fn plan_first(&mut self, g: &Graph, start: Option<Point>) -> Result<Walk, Error>;
    /// A walk of `next` (as [`Traversal::plan`] gives) made from
    /// `prev_walk`, a walk of `prev_graph` (the one this updater returned
    /// last, or any other, which is then checked step by step).
    fn update(
        &mut self,
        prev_graph: &Graph,
        prev_walk: &Walk,
        next: &Graph,
        start: Option<Point>,
    ) -> Result<Walk, Error>;
}

/// CPU time of the calling thread, in seconds from an arbitrary origin
/// (`CLOCK_THREAD_CPUTIME_ID` on Unix, so time spent waiting for a core on
/// a loaded machine does not count; wall time since the first call
/// elsewhere). For timing the algorithms: `gcz plan --bench` and the
/// examples use it.
pub fn thread_cpu_seconds() -> f64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime only writes the timespec we own.
        let r = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        if r == 0 {
            return ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9;
        }
    }
    static T0: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    T0.get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}

/// Names of all algorithms, in the thesis's table order.
pub const ALGORITHMS: &[&str] = &[
    "naive",
    "improved-naive",
    "yaman",
    "hierholzer",
    "modified-hierholzer",
    "converter",
    "proposed",
];

/// The algorithm with this name (see [`ALGORITHMS`]).
pub fn by_name(name: &str) -> Option<Box<dyn Traversal + Send + Sync>> {
    match name {
        "hierholzer" => Some(Box::new(hierholzer::Hierholzer)),
        "modified-hierholzer" => Some(Box::new(modified_hierholzer::ModifiedHierholzer)),
        "converter" => Some(Box::new(converter::Converter)),
        "naive" => Some(Box::new(naive::Naive)),
        "improved-naive" => Some(Box::new(improved_naive::ImprovedNaive)),
        "yaman" => Some(Box::new(yaman::Yaman)),
        "proposed" => Some(Box::new(proposed::Proposed)),
        _ => None,
    }
}

#[cfg(test)]
pub(crate) mod test_graphs {
    pub use crate::generate::thesis::*;
    pub use crate::generate::*;
}
