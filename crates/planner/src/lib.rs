//! gcz-planner: the geometry and orchestration stage of the Voronoi planner.
//!
//! Pipeline: a [`Solid`] (built-in cube, sphere, holed block, or an STL
//! mesh) is cut into horizontal [`Section`]s; [`Cells`] (random 3D sites,
//! a vertical square grid) are cut at the same heights (the section of a 3D
//! Voronoi diagram is a 2D power diagram, see [`cells`]); the two are
//! overlaid into a [`LayerGraph`] whose nodes carry topological identities
//! ([`NodeKey`]) and compact numbers stable from layer to layer
//! ([`Numbering`]). Solid base layers and perimeter shells are options of
//! [`plan::build_geometry_with`].
//!
//! ```
//! use gcz_planner::{layer, Cells, CellSpec, Solid};
//! let cube = Solid::cube(30.0);
//! let b = cube.bbox();
//! let cells = Cells::new(&CellSpec::Grid { nx: 8, ny: 8 }, b.min, b.max);
//! let sec = &cube.sections(&[0.05])[0];
//! let g = layer::build(sec, &cells.diagram(0.05), &cells).unwrap();
//! assert_eq!(g.nodes.len(), 81); // the 9 x 9 lattice of an 8 x 8 grid
//! assert_eq!(g.cells.len(), 64);
//!
//! // The whole print: geometry once, then any algorithm of gcz-traverse.
//! let geoms = gcz_planner::plan::build_geometry(&cube, &CellSpec::Grid { nx: 8, ny: 8 }, 1.0)?;
//! let p = gcz_planner::plan::plan_layers(&geoms, "proposed")?;
//! assert_eq!(p.totals.layers, 30);
//! assert_eq!(p.totals.u_turns, 0);
//! assert_eq!(p.totals.fast_travels, 30); // one per layer change, none inside a layer
//! let pf = gcz_planner::plan::to_path_file(&p, 3)?;
//! let (sizes, _paths_txt, _corners_txt) = gcz_planner::plan::file_sizes(&pf)?;
//! assert_eq!(sizes.repeated_layers, 29); // a prism with grid cells: 2.5D lines
//! # Ok::<(), gcz_planner::PlanError>(())
//! ```
//!
//! Also here: orchestration ([`plan`]: layer heights, numbering, walks via
//! gcz-traverse, the paths.txt/corners.txt model), reports and the thesis's
//! 16 cases ([`report`]), placement on the printer's bed ([`place`]), the
//! closing of an almost closed mesh's outline ([`closing`]), an SVG
//! drawing of a layer ([`svg`]) and an HTML page of every layer
//! ([`html`]). See
//! crates/planner/README.md for the design and measured numbers.

pub mod cells;
pub mod closing;
pub mod geom;
pub mod html;
pub mod layer;
pub mod place;
pub mod plan;
pub mod report;
pub mod skin;
pub mod solid;
pub mod svg;

pub use cells::{CellSpec, Cells};
pub use layer::{LayerGraph, NodeKey, Numbering};
pub use solid::{Mesh, Section, Solid};

/// Errors of the planner.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("STL: {0}")]
    Stl(String),
    #[error("cells {0}")]
    Cells(String),
    /// The inputs cannot be planned as given (layer height, layer count,
    /// shell spacing, the node limit, a mesh with no closed outline): the
    /// caller's to change, as opposed to [`PlanError::Invalid`].
    #[error("{0}")]
    Input(String),
    /// An internal inconsistency (a bug, refused rather than trusted).
    #[error("{0}")]
    Invalid(String),
}

impl PlanError {
    /// Is this error the inputs' (a bad STL, cells, sizes or limits) rather
    /// than the planner's own?
    pub fn is_input(&self) -> bool {
        !matches!(self, PlanError::Invalid(_))
    }
}
