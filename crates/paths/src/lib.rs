//! gcz-paths: the two-file path format of the seed thesis (section 3.4,
//! "G-code Encryption", Algorithm 8), and conversion between it and G-code.
//!
//! A print is stored as two text files with one line per layer:
//!
//! * `paths.txt`: the path as node numbers separated by single spaces; `G`
//!   is a fast travel from the node before it to the node after it.
//! * `corners.txt`: for node numbers `0..=n`, `x,y` of each node or `x` for a
//!   number the layer does not use; the last token is the layer height z.
//!
//! A layer with the same path and the same x,y of every node as the layer
//! before (a 2.5D layer) has an empty paths line and only its height in
//! corners.txt.
//!
//! This stage sits between G-code and the planners: [`PathFile`] is the
//! model, [`PathFile::read`] the strict reader (errors name file, line and
//! token) and [`PathFile::write`] the writer; numbers keep their exact text.
//! [`gcode_to_paths`] converts G-code (extrusion moves become edges, travels
//! `G`; see [`ConvertOptions`] for spiral vases and arcs), and
//! [`GcodeWriter`] with [`PrintSettings`] writes printable Marlin G-code back
//! (used by `gcz from-paths` and the planner). The crate README has the
//! format's exact rules, the node-numbering rule and every setting.
//!
//! ```
//! use gcz_paths::{PathFile, Step};
//!
//! // The thesis's two-layer example (Tables 3.2 and 3.3).
//! let paths = b"1 2 0 2 1 G 3 2 3\n3 2 3\n";
//! let corners = b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\nx x 1.85,2.20 2.95,1.60 5.10\n";
//! let pf = PathFile::read(paths, corners)?;
//! assert_eq!(pf.layers[1].path(), &[Step::Node(3), Step::Node(2), Step::Node(3)]);
//! assert_eq!(pf.layers[0].geometry.node(1).unwrap().y.text(), "3.50");
//! assert_eq!(pf.layers[1].nodes()[0], None); // the `x`
//! // Written back byte for byte.
//! let (p, c) = pf.write()?;
//! assert_eq!((&p[..], &c[..]), (&paths[..], &corners[..]));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod doubled;
mod format;
mod from_gcode;
mod gcode_writer;
mod numbering;

pub use format::{
    Coord, CoordError, FileKind, Geometry, Layer, ModelError, PathFile, Point, ReadError,
    ReadErrorKind, Step,
};
pub use from_gcode::{
    gcode_to_paths, gcode_to_paths_streaming, ConvertError, ConvertOptions, ConvertReport,
    MAX_CHORDS, NODES_COMMENT,
};
pub use gcode_writer::{
    fmt_mm, GcodeWriter, PrintSettings, SettingsError, SolidLines, WriteError, WriteStats, BED_MM,
    MAX_Z_MM,
};

/// The README's Rust examples, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
