//! The graph JSON format of `gcz plan-graph`, and the report it prints.
//!
//! Input: `{"nodes":[{"id":0,"x":0.0,"y":0.0},...],"edges":[[0,1],...]}`;
//! ids are unsigned 32-bit integers chosen by the caller, edges are
//! undirected pairs of ids. Unknown fields are ignored.
//!
//! ```
//! use gcz_traverse::json::{parse_graph, plan_report};
//! let g = parse_graph(br#"{"nodes":[{"id":0,"x":0,"y":0},{"id":1,"x":1,"y":0},
//!     {"id":2,"x":0,"y":1}],"edges":[[0,1],[1,2],[2,0]]}"#).unwrap();
//! let r = plan_report(&g, "proposed", None).unwrap();
//! assert_eq!(r.walks, vec![vec![0, 1, 2, 0, 1, 2, 0]]);
//! assert_eq!(r.metrics.u_turns, 0);
//! ```

use crate::{by_name, metrics, Error, Graph, NodeId, Point};
use serde::{Deserialize, Serialize};

#[derive(Deserialize)]
struct GraphJson {
    nodes: Vec<NodeJson>,
    edges: Vec<[NodeId; 2]>,
}

#[derive(Deserialize)]
struct NodeJson {
    id: NodeId,
    x: f64,
    y: f64,
}

/// Parses the graph JSON. Syntax errors name line and column; graph errors
/// name the node or edge by its position in the arrays.
pub fn parse_graph(bytes: &[u8]) -> Result<Graph, Error> {
    let gj: GraphJson = serde_json::from_slice(bytes).map_err(|e| Error::Json {
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    Graph::new(
        gj.nodes.iter().map(|n| (n.id, Point::new(n.x, n.y))),
        gj.edges.iter().map(|e| (e[0], e[1])),
    )
}

/// Writes a graph in the same format (for tests and tools).
pub fn graph_to_json(g: &Graph) -> String {
    #[derive(Serialize)]
    struct N {
        id: NodeId,
        x: f64,
        y: f64,
    }
    #[derive(Serialize)]
    struct G {
        nodes: Vec<N>,
        edges: Vec<[NodeId; 2]>,
    }
    let gj = G {
        nodes: g.nodes().map(|(id, p)| N { id, x: p.x, y: p.y }).collect(),
        edges: g.edges().map(|(a, b)| [a, b]).collect(),
    };
    serde_json::to_string(&gj).unwrap_or_default()
}

/// The metrics, serializable.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MetricsJson {
    pub edges_doubled: usize,
    pub fast_travels: usize,
    pub u_turns: usize,
    pub forced_u_turns: usize,
    pub u_turns_before_fallback: usize,
    pub length: f64,
    pub travel_length: f64,
}

/// What `gcz plan-graph` prints: the closed walks (one node-id list per
/// segment between fast travels) and the metrics.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Report {
    pub algorithm: String,
    pub nodes: usize,
    pub edges: usize,
    pub components: usize,
    pub walks: Vec<Vec<NodeId>>,
    pub metrics: MetricsJson,
}

/// Plans `g` with the named algorithm from `start` and checks the result
/// with [`crate::validate`] (an internal error if that ever fails).
pub fn plan_report(g: &Graph, algorithm: &str, start: Option<Point>) -> Result<Report, Error> {
    let alg = by_name(algorithm).ok_or_else(|| Error::UnknownAlgorithm(algorithm.to_string()))?;
    let p = alg.plan_report(g, start)?;
    crate::validate(g, &p.walk)?;
    let m = metrics(g, &p.walk);
    Ok(Report {
        algorithm: algorithm.to_string(),
        nodes: g.node_count(),
        edges: g.edge_count(),
        components: g.component_count(),
        walks: p.walk.segments(),
        metrics: MetricsJson {
            edges_doubled: m.edges_doubled,
            fast_travels: m.fast_travels,
            u_turns: m.u_turns,
            forced_u_turns: p.forced_u_turns,
            u_turns_before_fallback: p.u_turns_before_fallback,
            length: m.length,
            travel_length: m.travel_length,
        },
    })
}

impl Report {
    /// The report as one JSON object.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
    /// The report as text: the walks in the thesis's notation, then the
    /// metrics.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {} nodes, {} edges, {} component{}",
            self.algorithm,
            self.nodes,
            self.edges,
            self.components,
            if self.components == 1 { "" } else { "s" }
        );
        for (i, w) in self.walks.iter().enumerate() {
            let ids: Vec<String> = w.iter().map(|id| id.to_string()).collect();
            let _ = writeln!(s, "walk {}: {}", i + 1, ids.join("-"));
        }
        let m = &self.metrics;
        let _ = writeln!(
            s,
            "edges doubled {}, fast travels {}, u-turns {} (forced by degree-1 nodes: {}), length {:.3}, travel length {:.3}",
            m.edges_doubled, m.fast_travels, m.u_turns, m.forced_u_turns, m.length, m.travel_length
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_place() {
        match parse_graph(b"{\"nodes\":[{\"id\":0,\"x\":0,\"y\":0}],\n\"edges\":[[0,1,]]}") {
            Err(Error::Json { line: 2, .. }) => {}
            other => panic!("{other:?}"),
        }
        assert_eq!(
            parse_graph(br#"{"nodes":[{"id":0,"x":0,"y":0}],"edges":[[0,1]]}"#).unwrap_err(),
            Error::UnknownNode { edge: 0, id: 1 }
        );
        assert!(matches!(
            parse_graph(br#"{"nodes":[{"id":-1,"x":0,"y":0}],"edges":[]}"#),
            Err(Error::Json { .. })
        ));
        assert!(matches!(parse_graph(b""), Err(Error::Json { .. })));
    }

    #[test]
    fn round_trip() {
        let g = crate::generate::random_planar(4, 3);
        let g2 = parse_graph(graph_to_json(&g).as_bytes()).unwrap();
        // ids and edges exactly; coordinates to the last bits (serde_json's
        // default float parsing may differ from the printed value by an ulp)
        assert!(g.edges().eq(g2.edges()));
        for ((a, p), (b, q)) in g.nodes().zip(g2.nodes()) {
            assert_eq!(a, b);
            assert!(p.dist(q) < 1e-12);
        }
        let r = plan_report(&g2, "yaman", None).unwrap();
        assert!(r.to_text().contains("walk 1: "));
        assert_eq!(r.walks.len(), 1);
        let v: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
        assert_eq!(v["metrics"]["fast_travels"], 0);
    }
}
