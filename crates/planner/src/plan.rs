//! Orchestration: solid + cells -> per-layer graphs -> per-layer walks ->
//! paths.txt/corners.txt model and metrics.

use crate::cells::{CellSpec, Cells};
use crate::layer::{self, LayerGraph, Numbering};
use crate::solid::Solid;
use crate::PlanError;
use gcz_traverse::{by_name, metrics, Graph, Point, Step, Walk};
use std::time::Duration;

/// One layer's geometry, numbered.
#[derive(Clone, Debug)]
pub struct LayerGeom {
    /// Height of the cutting plane (middle of the layer).
    pub z_cut: f64,
    /// Height the nozzle prints at (top of the layer).
    pub z: f64,
    pub graph: LayerGraph,
    /// Print-wide node number of each `graph.nodes[i]`.
    pub numbers: Vec<u32>,
    /// Solid skin lines of the layer (see [`crate::skin`]), printed once
    /// each after the walk; empty without skin.
    pub skin: SkinLines,
    /// The whole inner area is skin: the graph has the outline and the
    /// shells but no cell walls.
    pub skin_full: bool,
}

/// One layer's skin lines: polylines in the solid's coordinates, mm.
pub type SkinLines = Vec<Vec<[f64; 2]>>;

impl LayerGeom {
    /// The layer as a plain traversal graph (node ids = node numbers).
    pub fn to_graph(&self) -> Result<Graph, PlanError> {
        let nodes = self
            .graph
            .nodes
            .iter()
            .zip(&self.numbers)
            .map(|((_, p), &n)| (n, Point::new(p[0], p[1])));
        let mut seen = std::collections::HashSet::new();
        let edges: Vec<(u32, u32)> = self
            .graph
            .edges
            .iter()
            .map(|e| (self.numbers[e.a as usize], self.numbers[e.b as usize]))
            .filter(|&(a, b)| a != b && seen.insert((a.min(b), a.max(b))))
            .collect();
        Graph::new(nodes, edges).map_err(|e| PlanError::Invalid(format!("layer z={}: {e}", self.z)))
    }
}

/// The layer heights of a solid: planes at `(k + 1/2) lh`, printed at
/// `(k + 1) lh`, for every layer whose top is within the solid.
pub fn layer_heights(solid: &Solid, layer_height: f64) -> Vec<(f64, f64)> {
    let b = solid.bbox();
    let h = b.max[2] - b.min[2];
    let n = ((h / layer_height) + 1e-9).floor().max(0.0) as usize;
    (0..n)
        .map(|k| {
            (
                b.min[2] + (k as f64 + 0.5) * layer_height,
                b.min[2] + (k as f64 + 1.0) * layer_height,
            )
        })
        .collect()
}

/// All layers' geometry (sections, cell diagrams, overlay, numbering).
/// Empty sections are left out. A prism (cube, holed block) with grid cells
/// has the same graph on every layer, so it is built once and copied.
pub fn build_geometry(
    solid: &Solid,
    spec: &CellSpec,
    layer_height: f64,
) -> Result<Vec<LayerGeom>, PlanError> {
    build_geometry_with(solid, spec, layer_height, &GeomOptions::default())
}

/// Most nodes (summed over layers) a print may have: the layer graphs are
/// kept in memory (about 100 bytes a node), so this bounds memory near 1 GB.
pub const MAX_TOTAL_NODES: usize = 10_000_000;

/// Most layers a print may have: 1000 mm (a large printer's build height)
/// at 0.05 mm. Every layer's section is held at once, so this bounds the
/// memory of the slicing as [`MAX_TOTAL_NODES`] bounds that of the graphs.
pub const MAX_LAYERS: usize = 20_000;

/// Options of [`build_geometry_with`].
#[derive(Clone, Copy, Debug, Default)]
pub struct GeomOptions<'a> {
    /// Solid base (thesis 4.7.2): this many first layers with these cells.
    pub base: Option<(usize, &'a CellSpec)>,
    /// Perimeter shells (thesis 4.7.3): this many loops inside the outline...
    pub shells: usize,
    /// ... this far apart (mm; the thesis used 0.5).
    pub shell_spacing: f64,
    /// Solid bottom and top layers ([`crate::skin`]); `None`: none.
    pub skin: Option<crate::skin::SkinOptions>,
}

/// [`build_geometry`] with options: a solid base (thesis 4.7.2: the first
/// `base.0` layers use the dense cells `base.1`, for instance a 1 mm grid,
/// the rest `spec`) and perimeter shells (4.7.3: closed loops inside the
/// outline, joined to the graph where cell walls cross them). The numbering restarts at the switch (all nodes are new
/// there; the updater's walk stays valid, it just finds no unchanged cell).
pub fn build_geometry_with(
    solid: &Solid,
    spec: &CellSpec,
    layer_height: f64,
    opts: &GeomOptions<'_>,
) -> Result<Vec<LayerGeom>, PlanError> {
    build_geometry_noting(solid, spec, layer_height, opts).map(|(g, _)| g)
}

pub use crate::closing::{ClosedGaps, OpenOutline};

/// What slicing did to a mesh's outline (see [`crate::closing`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct OutlineReport {
    /// Layers that lost open pieces (None for a closed surface).
    pub open: Option<OpenOutline>,
    /// Layers whose open pieces were closed across gaps.
    pub closed: Option<ClosedGaps>,
}

/// [`build_geometry_with`], and which layers lost open outline pieces
/// (None for a closed surface). A plan with no closed outline at all is
/// an error.
pub fn build_geometry_noting(
    solid: &Solid,
    spec: &CellSpec,
    layer_height: f64,
    opts: &GeomOptions<'_>,
) -> Result<(Vec<LayerGeom>, Option<OpenOutline>), PlanError> {
    build_geometry_outline(solid, spec, layer_height, opts).map(|(g, o)| (g, o.open))
}

/// [`build_geometry_noting`], with the gaps of the outline that were
/// closed too.
pub fn build_geometry_outline(
    solid: &Solid,
    spec: &CellSpec,
    layer_height: f64,
    opts: &GeomOptions<'_>,
) -> Result<(Vec<LayerGeom>, OutlineReport), PlanError> {
    let base = opts.base;
    if !(layer_height.is_finite() && layer_height > 0.0) {
        return Err(PlanError::Input(format!(
            "layer height {layer_height} must be > 0"
        )));
    }
    let heights = layer_heights(solid, layer_height);
    if heights.len() > MAX_LAYERS {
        return Err(PlanError::Input(format!(
            "{} layers is too many (at most {MAX_LAYERS}): use thicker layers or a smaller part",
            heights.len()
        )));
    }
    let b = solid.bbox();
    let main = Cells::new(spec, b.min, b.max);
    let (base_layers, base_cells) = match base {
        Some((n, s)) if n > 0 => (n, Some(Cells::new(s, b.min, b.max))),
        _ => (0, None),
    };
    let cuts: Vec<f64> = heights.iter().map(|h| h.0).collect();
    let mut sections = solid.sections(&cuts);
    if opts.shells > 0 {
        if !(opts.shell_spacing.is_finite() && opts.shell_spacing > 0.0) {
            return Err(PlanError::Input(format!(
                "shell spacing {} must be > 0",
                opts.shell_spacing
            )));
        }
        for s in &mut sections {
            crate::solid::add_shells(s, opts.shells, opts.shell_spacing);
        }
    }
    let skins = match opts.skin {
        Some(so) if so.top + so.bottom > 0 => {
            if !(so.line_width.is_finite() && so.line_width > 0.0) {
                return Err(PlanError::Input(format!(
                    "skin line width {} must be > 0",
                    so.line_width
                )));
            }
            crate::skin::skins(&sections, opts.shells, opts.shell_spacing, &so)
        }
        _ => Vec::new(),
    };
    let no_walls = crate::cells::Diagram {
        verts: Vec::new(),
        edges: Vec::new(),
    };
    let mut numbering = Numbering::new();
    let mut out = Vec::with_capacity(heights.len());
    // one cached graph per pattern for prisms with grid cells
    let mut first: [Option<LayerGraph>; 2] = [None, None];
    let mut printed = 0usize;
    let mut total_nodes = 0usize;
    for (li, (sec, &(z_cut, z))) in sections.iter().zip(&heights).enumerate() {
        if sec.rings.is_empty() {
            continue;
        }
        let skin = skins.get(li).filter(|s| !s.is_empty());
        let in_base = printed < base_layers;
        if printed == base_layers && base_layers > 0 {
            // every node changes here: start the numbers afresh, so the
            // main part does not carry the base's large numbers (and `x`
            // entries) for the rest of the print
            numbering = Numbering::new();
        }
        printed += 1;
        let (cells, slot) = match (&base_cells, in_base) {
            (Some(c), true) => (c, 0),
            _ => (&main, 1),
        };
        let same_every_layer = solid.is_prism() && matches!(cells.spec, CellSpec::Grid { .. });
        let graph = match skin {
            // all skin: the outline and the shells, no cell walls
            Some(sk) if sk.full => layer::build(sec, &no_walls, cells)?,
            Some(sk) => {
                let mut g = layer::build(sec, &cells.diagram(z_cut), cells)?;
                crate::skin::trim_walls(&mut g, &sk.region);
                g
            }
            None => match (&first[slot], same_every_layer) {
                (Some(g), true) => {
                    let mut g = g.clone();
                    g.z = z_cut;
                    g
                }
                _ => {
                    let g = layer::build(sec, &cells.diagram(z_cut), cells)?;
                    if same_every_layer {
                        first[slot] = Some(g.clone());
                    }
                    g
                }
            },
        };
        total_nodes += graph.nodes.len();
        // a prism's layers are all alike: refuse early from the first one
        let estimate = if solid.is_prism() && base_layers == 0 && skin.is_none() {
            graph.nodes.len().saturating_mul(heights.len())
        } else {
            total_nodes
        };
        if total_nodes.max(estimate) > MAX_TOTAL_NODES {
            return Err(PlanError::Input(format!(
                "the print would have more than {MAX_TOTAL_NODES} nodes over its layers (reached at z={z:.3}); use fewer cells or thicker layers"
            )));
        }
        let keys: Vec<_> = graph.nodes.iter().map(|n| n.0).collect();
        let numbers = numbering.assign(&keys);
        out.push(LayerGeom {
            z_cut,
            z,
            graph,
            numbers,
            skin: skin.map(|s| s.lines.clone()).unwrap_or_default(),
            skin_full: skin.is_some_and(|s| s.full),
        });
    }
    // a mesh whose outline never closes (holes, or edges shared by more
    // than two triangles) would otherwise give an empty plan without a word
    let (open, closed) = crate::closing::summarize(&sections);
    if out.is_empty() {
        if let Some(OpenOutline {
            layers,
            first_z,
            widest_gap,
            ..
        }) = open
        {
            let r = match solid {
                Solid::Mesh(m) => m.closing_radius,
                _ => 0.0,
            };
            return Err(PlanError::Input(format!(
                "no layer has a closed outline: the mesh is not a closed surface (it has holes, or edges of more than two triangles; open outline pieces on {layers} of {} layers, the first at z={:.3}, even with gaps up to {r} mm closed; the widest gap is {widest_gap:.3} mm)",
                sections.len(),
                first_z
            )));
        }
    }
    Ok((out, OutlineReport { open, closed }))
}

/// Per-layer numbers of a planned layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LayerMetrics {
    pub nodes: usize,
    pub edges: usize,
    pub fast_travels: usize,
    pub u_turns: usize,
    pub length: f64,
    pub travel_length: f64,
    pub islands: usize,
}

/// A planned layer: its graph and walk.
#[derive(Clone, Debug)]
pub struct PlannedLayer {
    pub z: f64,
    /// The layer's skin lines (printed after the walk).
    pub skin: SkinLines,
    /// The whole inner area is skin (no cell walls).
    pub skin_full: bool,
    pub graph: Graph,
    pub walk: Walk,
    pub metrics: LayerMetrics,
}

/// Totals over a print. `fast_travels` counts travels inside layers plus one
/// per layer change (the thesis's convention: its minimum is the number of
/// layers for one island per layer).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Totals {
    pub layers: usize,
    pub nodes: usize,
    pub edges: usize,
    pub fast_travels: usize,
    pub fast_travels_in_layers: usize,
    /// The least any walk can do in the same convention: the sum over
    /// layers of the islands (islands - 1 travels, plus the layer change).
    pub min_fast_travels: usize,
    pub u_turns: usize,
    pub length: f64,
    pub travel_length: f64,
}

/// A planned print.
#[derive(Clone, Debug)]
pub struct Plan {
    pub algorithm: String,
    pub layers: Vec<PlannedLayer>,
    pub totals: Totals,
    /// Time spent in the traversal algorithm (all layers): CPU time of the
    /// planning thread ([`gcz_traverse::thread_cpu_seconds`]), so other
    /// work on a loaded machine does not count.
    pub plan_time: Duration,
}

/// Names accepted by [`plan_layers`]: those of gcz-traverse that its
/// `by_name` provides, in the thesis's table order.
pub fn algorithms() -> Vec<&'static str> {
    gcz_traverse::ALGORITHMS
        .iter()
        .copied()
        .filter(|n| by_name(n).is_some())
        .collect()
}

fn islands(g: &Graph) -> usize {
    g.component_count()
}

/// Plans every layer with `algorithm`. Each layer starts at the node
/// nearest to where the previous one ended; islands are visited
/// nearest-first (by gcz-traverse). `proposed` plans the first layer from
/// scratch and updates the walk of layer n for layer n+1.
pub fn plan_layers(geoms: &[LayerGeom], algorithm: &str) -> Result<Plan, PlanError> {
    let alg = by_name(algorithm).ok_or_else(|| {
        PlanError::Invalid(format!(
            "unknown algorithm {algorithm:?} (known: {})",
            algorithms().join(", ")
        ))
    })?;
    // (one updater per plan: it keeps the walk it returned for the next
    // layer, see gcz_traverse::ProposedUpdater)
    let mut updater = updater_for(algorithm);
    let mut layers: Vec<PlannedLayer> = Vec::with_capacity(geoms.len());
    let mut t = 0.0f64;
    let mut end: Option<Point> = None;
    for geom in geoms {
        let graph = geom.to_graph()?;
        let t0 = gcz_traverse::thread_cpu_seconds();
        let walk = match (updater.as_mut(), layers.last()) {
            (Some(u), Some(prev)) => u.update(&prev.graph, &prev.walk, &graph, end),
            (Some(u), None) => u.plan_first(&graph, end),
            (None, _) => alg.plan(&graph, end),
        }
        .map_err(|e| PlanError::Invalid(format!("{algorithm} at z={}: {e}", geom.z)))?;
        t += gcz_traverse::thread_cpu_seconds() - t0;
        let m = metrics(&graph, &walk);
        if let Some(last) = walk.last() {
            end = graph.position(last);
        }
        let metrics = LayerMetrics {
            nodes: graph.node_count(),
            edges: graph.edge_count(),
            fast_travels: m.fast_travels,
            u_turns: m.u_turns,
            length: m.length,
            travel_length: m.travel_length,
            islands: islands(&graph),
        };
        layers.push(PlannedLayer {
            z: geom.z,
            skin: geom.skin.clone(),
            skin_full: geom.skin_full,
            graph,
            walk,
            metrics,
        });
    }
    let mut totals = Totals {
        layers: layers.len(),
        ..Default::default()
    };
    for l in &layers {
        let m = &l.metrics;
        totals.nodes += m.nodes;
        totals.edges += m.edges;
        totals.fast_travels_in_layers += m.fast_travels;
        totals.min_fast_travels += m.islands;
        totals.u_turns += m.u_turns;
        totals.length += m.length;
        totals.travel_length += m.travel_length;
    }
    totals.fast_travels = totals.fast_travels_in_layers + layers.len();
    Ok(Plan {
        algorithm: algorithm.to_string(),
        layers,
        totals,
        plan_time: Duration::from_secs_f64(t.max(0.0)),
    })
}

fn updater_for(algorithm: &str) -> Option<Box<dyn gcz_traverse::LayerUpdater>> {
    match algorithm {
        "proposed" => Some(Box::new(gcz_traverse::ProposedUpdater::new())),
        _ => None,
    }
}

/// One layer's corners.txt content: the node table (index = node number)
/// and the height, formatted with a fixed number of decimals.
pub type NodeTable = (Vec<Option<gcz_paths::Point>>, gcz_paths::Coord);

/// Formats every layer's node table once; the tables do not depend on the
/// algorithm, so a comparison formats them once for all.
pub fn node_tables(geoms: &[LayerGeom], decimals: usize) -> Result<Vec<NodeTable>, PlanError> {
    let coord = |v: f64| {
        gcz_paths::Coord::from_f64(v, decimals)
            .ok_or_else(|| PlanError::Invalid(format!("coordinate {v} is not finite")))
    };
    geoms
        .iter()
        .map(|g| {
            let max = g.numbers.iter().max().map_or(0, |&m| m as usize + 1);
            let mut nodes = vec![None; max];
            for ((_, p), &n) in g.graph.nodes.iter().zip(&g.numbers) {
                nodes[n as usize] = Some(gcz_paths::Point {
                    x: coord(p[0])?,
                    y: coord(p[1])?,
                });
            }
            Ok((nodes, coord(g.z)?))
        })
        .collect()
}

/// The plan as a paths.txt/corners.txt model, coordinates with `decimals`
/// digits.
pub fn to_path_file(plan: &Plan, decimals: usize) -> Result<gcz_paths::PathFile, PlanError> {
    let coord = |v: f64| {
        gcz_paths::Coord::from_f64(v, decimals)
            .ok_or_else(|| PlanError::Invalid(format!("coordinate {v} is not finite")))
    };
    let mut tables = Vec::with_capacity(plan.layers.len());
    for l in &plan.layers {
        let max = l
            .graph
            .nodes()
            .map(|(id, _)| id)
            .max()
            .map_or(0, |m| m as usize + 1);
        let mut nodes = vec![None; max];
        for (id, p) in l.graph.nodes() {
            nodes[id as usize] = Some(gcz_paths::Point {
                x: coord(p.x)?,
                y: coord(p.y)?,
            });
        }
        tables.push((nodes, coord(l.z)?));
    }
    to_path_file_with(plan, &tables)
}

/// The plan as a paths model, with node tables made by [`node_tables`] for
/// the same layers.
pub fn to_path_file_with(
    plan: &Plan,
    tables: &[NodeTable],
) -> Result<gcz_paths::PathFile, PlanError> {
    use gcz_paths::{Layer, PathFile, Step as PStep};
    if tables.len() != plan.layers.len() {
        return Err(PlanError::Invalid(format!(
            "{} node tables for {} layers",
            tables.len(),
            plan.layers.len()
        )));
    }
    let mut pf = PathFile::default();
    for (l, (nodes, z)) in plan.layers.iter().zip(tables) {
        let path: Vec<PStep> = l
            .walk
            .steps
            .iter()
            .map(|s| match *s {
                Step::Node(n) => PStep::Node(n),
                Step::Travel => PStep::Travel,
            })
            .collect();
        // the table ends at the largest number the path uses
        let used = path
            .iter()
            .filter_map(|s| match s {
                PStep::Node(n) => Some(*n as usize + 1),
                PStep::Travel => None,
            })
            .max()
            .unwrap_or(0);
        let nodes = nodes[..used.min(nodes.len())].to_vec();
        pf.layers.push(Layer::new(path, nodes, z.clone()));
    }
    Ok(pf)
}

/// Sizes of paths.txt and corners.txt, with 2.5D lines and without (every
/// layer written in full).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct FileSizes {
    pub paths: usize,
    pub corners: usize,
    pub paths_no_25d: usize,
    pub corners_no_25d: usize,
    pub repeated_layers: usize,
}

pub fn file_sizes(pf: &gcz_paths::PathFile) -> Result<(FileSizes, Vec<u8>, Vec<u8>), PlanError> {
    let (p, c) = pf
        .write()
        .map_err(|e| PlanError::Invalid(format!("paths model: {e}")))?;
    let mut s = FileSizes {
        paths: p.len(),
        corners: c.len(),
        ..Default::default()
    };
    // Without 2.5D lines a repeated layer is written in full: the paths
    // line and the corners line (without z) of the layer it repeats, plus
    // its own z.
    let plines: Vec<&[u8]> = p.split(|&b| b == b'\n').collect();
    let clines: Vec<&[u8]> = c.split(|&b| b == b'\n').collect();
    let mut last = (0usize, 0usize); // (paths line, corners line without z)
    for (i, layer) in pf.layers.iter().enumerate() {
        let z = layer.z.text().len();
        let (pl, cl) = (plines[i].len(), clines[i].len());
        if pf.is_repeat(i) {
            s.repeated_layers += 1;
        } else {
            last = (pl, cl - z);
        }
        s.paths_no_25d += last.0 + 1;
        s.corners_no_25d += last.1 + z + 1;
    }
    Ok((s, p, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_without_25d_equal_full_writes() {
        // thesis 3.4.1: a path valid for three layers, then another for two
        let paths = b"1 2 0 2 1 G 3 2 3\n\n\n3 2 3\n\n";
        let corners = b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\n5.10\n5.20\nx x 1.85,2.20 2.95,1.60 5.30\n5.40\n";
        let pf = gcz_paths::PathFile::read(paths, corners).unwrap();
        let (s, p, c) = file_sizes(&pf).unwrap();
        assert_eq!((p.as_slice(), c.as_slice()), (&paths[..], &corners[..]));
        assert_eq!(s.repeated_layers, 3);
        let (mut pn, mut cn) = (0, 0);
        for l in &pf.layers {
            let one = gcz_paths::PathFile {
                layers: vec![l.clone()],
            };
            let (p1, c1) = one.write().unwrap();
            pn += p1.len();
            cn += c1.len();
        }
        assert_eq!((s.paths_no_25d, s.corners_no_25d), (pn, cn));
        assert_eq!(s.paths_no_25d, 3 * 18 + 2 * 6);
    }

    #[test]
    fn layer_heights_count() {
        assert_eq!(layer_heights(&Solid::cube(30.0), 0.1).len(), 300);
        assert_eq!(layer_heights(&Solid::holed_block(), 0.1).len(), 350);
        assert_eq!(layer_heights(&Solid::sphere(20.0), 0.1).len(), 400);
        let h = layer_heights(&Solid::cube(1.0), 0.25);
        assert_eq!(
            h,
            vec![(0.125, 0.25), (0.375, 0.5), (0.625, 0.75), (0.875, 1.0)]
        );
    }
}
