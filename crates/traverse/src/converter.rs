//! The path converter (thesis 3.2, Algorithms 3-4): turns a U-turn-heavy
//! closed walk into a U-turn-free one. (Being written: for now the
//! guaranteed transition repair of [`crate::transitions`].)

use crate::components::{forced_u_turns, plan_by_component};
use crate::graph::Graph;
use crate::walk::u_turns_in;
use crate::{Error, Planned, Point, Traversal};

/// Hierholzer's walk, then the converter.
#[derive(Clone, Copy, Debug, Default)]
pub struct Converter;

/// Converts a closed walk of one component (internal indices) into one
/// starting at `s` without U-turns at nodes of degree >= 2.
pub(crate) fn convert_closed(g: &Graph, seq: Vec<u32>, s: u32) -> Vec<u32> {
    crate::transitions::finish(seq, s, g.node_count())
}

impl Traversal for Converter {
    fn name(&self) -> &'static str {
        "converter"
    }
    fn plan_report(&self, g: &Graph, start: Option<Point>) -> Result<Planned, Error> {
        let mut rem = vec![2u8; g.edge_count()];
        let mut ptr: Vec<u32> = g.adj_start[..g.node_count()].to_vec();
        let mut before = 0;
        let walk = plan_by_component(g, start, |s| {
            let c = crate::hierholzer::circuit(g, s, &mut rem, &mut ptr, None);
            before += u_turns_in(&c);
            Ok(vec![convert_closed(g, c, s)])
        })?;
        let forced = forced_u_turns(g, &walk);
        Ok(Planned {
            walk,
            u_turns_before_fallback: before,
            forced_u_turns: forced,
        })
    }
}
