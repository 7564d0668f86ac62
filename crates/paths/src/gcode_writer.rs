//! [`PathFile`] -> printable G-code for a generic Marlin printer.
//!
//! Per layer: `;LAYER_CHANGE`, `;Z:`, `;HEIGHT:`, `;LAYER:n` comments (the
//! PrusaSlicer and Cura conventions previews know), then each segment of
//! the path: a travel (`G0`, with retraction and optional z-hop) to its
//! first node and one `G1 X Y E` per edge. X, Y and Z are written with the
//! exact text of corners.txt, so converting the G-code back gives the same
//! files.
//!
//! Extrusion per edge: `E = line_width * layer_height * length / (pi *
//! (filament_diameter / 2)^2) * extrusion_multiplier`, where the layer
//! height of a layer is its z minus the highest z below it among the
//! earlier layers (the first layer's height is its z).

use crate::format::{write_path_line, Coord, ModelError, PathFile, Point, Step};
use crate::from_gcode::NODES_COMMENT;
use crate::numbering::{number_layer, segments_of};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Print settings. Speeds in mm/s, lengths in mm, temperatures in degrees
/// C. Every key has a default (a generic Marlin printer with a 0.4 mm
/// nozzle and 1.75 mm PLA); a TOML config file sets any subset of them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrintSettings {
    /// Filament diameter, mm.
    pub filament_diameter: f64,
    /// Extrusion line width, mm.
    pub line_width: f64,
    /// Factor on all extrusion (flow).
    pub extrusion_multiplier: f64,
    /// Printing speed, mm/s.
    pub print_speed: f64,
    /// Printing speed on the first layer, mm/s.
    pub first_layer_speed: f64,
    /// Travel speed, mm/s.
    pub travel_speed: f64,
    /// Speed of Z moves (layer changes, z-hops), mm/s.
    pub z_speed: f64,
    /// Retraction length, mm of filament (0 = no retraction).
    pub retract_length: f64,
    /// Retraction and unretraction speed, mm/s.
    pub retract_speed: f64,
    /// Travels shorter than this do not retract, mm.
    pub retract_min_travel: f64,
    /// Lift Z by this much during retracted travels, mm (0 = no z-hop).
    pub z_hop: f64,
    /// Relative E (`M83`) instead of absolute E (`M82`).
    pub relative_e: bool,
    /// Nozzle temperature (M104/M109), C.
    pub nozzle_temp: f64,
    /// Bed temperature (M140/M190), C; 0 = no bed heating.
    pub bed_temp: f64,
    /// Part-cooling fan speed 0..255 (M106), 0 = off.
    pub fan_speed: u8,
    /// First layer (0-based) with the fan on.
    pub fan_layer: usize,
    /// Print a purge line along the bed's front edge before the part
    /// ([`PrintSettings::prime_line_box`]). Note: converted back with
    /// to-paths, it is an extra layer (or part of the first one).
    pub prime_line: bool,
    /// Bed size, X (width) by Y (depth), mm, with the origin at its front
    /// left corner: where the prime line goes, and what `gcz plan` centres
    /// the part on and refuses a part that does not fit.
    pub bed: [f64; 2],
    /// The printer's Z height, mm: `gcz plan` refuses a taller part.
    pub max_z: f64,
    /// Write `;GCZ_NODES:` comments where to-paths would number a layer's
    /// nodes differently, so the paths/corners files come back unchanged.
    pub node_comments: bool,
    /// Replaces the generated start G-code. `{nozzle_temp}` and
    /// `{bed_temp}` are replaced by the temperatures.
    pub start_gcode: Option<String>,
    /// Replaces the generated end G-code (same placeholders).
    pub end_gcode: Option<String>,
}

impl Default for PrintSettings {
    fn default() -> Self {
        PrintSettings {
            filament_diameter: 1.75,
            line_width: 0.45,
            extrusion_multiplier: 1.0,
            print_speed: 40.0,
            first_layer_speed: 20.0,
            travel_speed: 150.0,
            z_speed: 10.0,
            retract_length: 0.8,
            retract_speed: 35.0,
            retract_min_travel: 1.0,
            z_hop: 0.0,
            relative_e: false,
            nozzle_temp: 210.0,
            bed_temp: 60.0,
            fan_speed: 255,
            fan_layer: 1,
            prime_line: false,
            bed: [220.0, 220.0],
            max_z: 250.0,
            node_comments: true,
            start_gcode: None,
            end_gcode: None,
        }
    }
}

/// A setting out of range, or a config file that does not parse.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    #[error("setting {key} = {value}: {why}")]
    Range {
        key: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("config file: {0}")]
    Toml(String),
}

/// Range of each side of [`PrintSettings::bed`], mm (the prime line needs
/// 10 mm either side of it).
pub const BED_MM: (f64, f64) = (50.0, 10_000.0);
/// Range of [`PrintSettings::max_z`], mm.
pub const MAX_Z_MM: (f64, f64) = (1.0, 10_000.0);

/// The prime line's height, mm.
const PRIME_Z: f64 = 0.3;

impl PrintSettings {
    /// The prime line's two passes, `(x0, x1, y0, y1)`: from `x0` to `x1`
    /// at `y0`, back at `y1 = y0 + 0.4`, 10 mm from the bed's left side and
    /// 5 mm from its front edge, at most 100 mm long (`bed` width - 20
    /// below 120 mm). The extrusion spans half a line width more on every
    /// side.
    pub fn prime_line_box(&self) -> (f64, f64, f64, f64) {
        let len = (self.bed[0] - 20.0).min(100.0);
        (10.0, 10.0 + len, 5.0, 5.4)
    }

    /// Reads settings from TOML text (any subset of the keys; unknown keys
    /// are an error, so typos do not go unnoticed).
    pub fn from_toml(text: &str) -> Result<PrintSettings, SettingsError> {
        let s: PrintSettings = toml::from_str(text)
            .map_err(|e| SettingsError::Toml(e.to_string().trim_end().replace('\n', " / ")))?;
        s.validate()?;
        Ok(s)
    }

    /// Does TOML text `text` set `key` (at its top level)? False for text
    /// that does not parse ([`PrintSettings::from_toml`] reports that).
    pub fn toml_sets(text: &str, key: &str) -> bool {
        toml::from_str::<toml::Table>(text).is_ok_and(|t| t.contains_key(key))
    }

    /// The settings as TOML (every key).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every number is in a sane range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let checks: [(&'static str, f64, f64, f64); 17] = [
            ("filament_diameter", self.filament_diameter, 0.1, 10.0),
            ("line_width", self.line_width, 0.01, 10.0),
            (
                "extrusion_multiplier",
                self.extrusion_multiplier,
                0.01,
                10.0,
            ),
            ("print_speed", self.print_speed, 0.1, 2000.0),
            ("first_layer_speed", self.first_layer_speed, 0.1, 2000.0),
            ("travel_speed", self.travel_speed, 0.1, 5000.0),
            ("z_speed", self.z_speed, 0.1, 1000.0),
            ("retract_length", self.retract_length, 0.0, 100.0),
            ("retract_speed", self.retract_speed, 0.1, 1000.0),
            ("retract_min_travel", self.retract_min_travel, 0.0, 1e6),
            ("z_hop", self.z_hop, 0.0, 100.0),
            ("nozzle_temp", self.nozzle_temp, 0.0, 500.0),
            ("bed_temp", self.bed_temp, 0.0, 200.0),
            ("fan_layer", self.fan_layer as f64, 0.0, 1e12),
            ("bed (width)", self.bed[0], BED_MM.0, BED_MM.1),
            ("bed (depth)", self.bed[1], BED_MM.0, BED_MM.1),
            ("max_z", self.max_z, MAX_Z_MM.0, MAX_Z_MM.1),
        ];
        for (key, value, lo, hi) in checks {
            if !(value >= lo && value <= hi) {
                return Err(SettingsError::Range {
                    key,
                    value,
                    why: if value.is_nan() {
                        "not a number"
                    } else if value < lo {
                        "too small"
                    } else {
                        "too large"
                    },
                });
            }
        }
        Ok(())
    }
}

/// Why a [`PathFile`] cannot be printed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WriteError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("layer {layer} (1-based) is at z {z}: a printed layer must be above 0")]
    NonPositiveZ { layer: usize, z: String },
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error("cannot write the G-code: {0}")]
    Io(String),
    /// Solid lines that cannot be printed (see [`SolidLines`]).
    #[error("solid lines: {0}")]
    Solid(String),
}

/// Lines printed once each, at their own extrusion multiplier, after a
/// layer's path (the planner's solid skins: its path prints every edge
/// twice at half volume, these lines once at full volume). They are not
/// part of the [`PathFile`]: converted back with to-paths, they come back
/// as more edges of their layer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolidLines {
    /// Factor on these lines' extrusion, in place of the settings'
    /// `extrusion_multiplier` (0.01 to 10).
    pub extrusion_multiplier: f64,
    /// Per layer of the [`PathFile`] (by index; missing layers have none),
    /// polylines in mm, each extruded from its first point to its last.
    pub layers: Vec<Vec<Vec<[f64; 2]>>>,
}

impl SolidLines {
    fn validate(&self, layers: usize) -> Result<(), WriteError> {
        let m = self.extrusion_multiplier;
        if !(0.01..=10.0).contains(&m) {
            return Err(WriteError::Solid(format!(
                "extrusion multiplier {m} is out of range (0.01 to 10)"
            )));
        }
        if self.layers.len() > layers {
            return Err(WriteError::Solid(format!(
                "lines for {} layers, but the paths have {layers}",
                self.layers.len()
            )));
        }
        for (i, l) in self.layers.iter().enumerate() {
            if l.iter().flatten().flatten().any(|v| !v.is_finite()) {
                return Err(WriteError::Solid(format!(
                    "layer {} (1-based) has a coordinate that is not finite",
                    i + 1
                )));
            }
        }
        Ok(())
    }
}

/// Writes G-code from a [`PathFile`] with [`PrintSettings`].
///
/// ```
/// use gcz_paths::{GcodeWriter, PathFile, PrintSettings};
/// let pf = PathFile::read(b"0 1 2 0\n\n", b"0,0 10,0 10,10 0.2\n0.4\n")?;
/// let gcode = GcodeWriter::new(PrintSettings::default())?.write(&pf)?;
/// let text = String::from_utf8(gcode)?;
/// assert!(text.contains(";LAYER:1\n"));
/// assert!(text.contains("G1 X10 Y0 E0.37418"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct GcodeWriter {
    s: PrintSettings,
}

/// 1 unit = 1e-5 mm of filament.
const E_SCALE: f64 = 1e5;

/// What [`GcodeWriter::write_with_stats`] wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WriteStats {
    pub layers: usize,
    /// `G1 X Y E` moves (path edges).
    pub edges: u64,
    /// `G0` travels.
    pub travels: u64,
    /// Retractions (each with its unretraction).
    pub retractions: u64,
    /// Filament pushed by the edges, mm (without the prime line).
    pub filament_mm: f64,
    /// Printed length of the edges, mm.
    pub print_mm: f64,
}

struct Cursor {
    stats: WriteStats,
    out: String,
    xy: Option<(f64, f64)>,
    z: Option<f64>,
    feed: Option<u64>,
    e: i64,
    extruded: bool,
}

fn fmt_e(units: i64) -> String {
    let sign = if units < 0 { "-" } else { "" };
    let a = units.unsigned_abs();
    format!("{sign}{}.{:05}", a / 100_000, a % 100_000)
}

/// A length in mm as G-code writes it: at most 3 decimals, no trailing
/// zeros, no `-0`.
pub fn fmt_mm(v: f64) -> String {
    let t = format!("{v:.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
}

impl GcodeWriter {
    pub fn new(settings: PrintSettings) -> Result<GcodeWriter, SettingsError> {
        settings.validate()?;
        Ok(GcodeWriter { s: settings })
    }

    pub fn settings(&self) -> &PrintSettings {
        &self.s
    }

    fn feed(c: &mut Cursor, mm_s: f64) {
        let f = (mm_s * 60.0).round().max(1.0) as u64;
        if c.feed != Some(f) {
            let _ = write!(c.out, " F{f}");
            c.feed = Some(f);
        }
    }

    fn e_word(&self, c: &mut Cursor, delta: i64) {
        c.e += delta;
        let v = if self.s.relative_e { delta } else { c.e };
        let _ = write!(c.out, " E{}", fmt_e(v));
    }

    fn retract(&self, c: &mut Cursor, sign: i64) {
        if sign < 0 {
            c.stats.retractions += 1;
        }
        let units = (self.s.retract_length * E_SCALE).round() as i64;
        c.out.push_str("G1");
        self.e_word(c, sign * units);
        Self::feed(c, self.s.retract_speed);
        c.out.push('\n');
    }

    fn z_move(&self, c: &mut Cursor, z_text: &str, z: f64) {
        let _ = write!(c.out, "G1 Z{z_text}");
        Self::feed(c, self.s.z_speed);
        c.out.push('\n');
        c.z = Some(z);
    }

    /// Travel to `p` at height `z` (retracting and hopping as set up).
    fn travel(&self, c: &mut Cursor, p: &Point, z: &Coord) {
        let (x, y) = (p.x.value(), p.y.value());
        let dist =
            c.xy.map_or(f64::INFINITY, |(cx, cy)| (x - cx).hypot(y - cy));
        let z_changes = c.z != Some(z.value());
        let retract = self.s.retract_length > 0.0
            && c.extruded
            && (dist >= self.s.retract_min_travel || z_changes);
        if retract {
            self.retract(c, -1);
        }
        match c.z {
            None => self.z_move(c, z.text(), z.value()),
            Some(cz) => {
                let hop = if retract { self.s.z_hop } else { 0.0 };
                let lift = cz.max(z.value()) + hop;
                if lift == z.value() {
                    if cz != lift {
                        self.z_move(c, z.text(), lift);
                    }
                } else if lift != cz {
                    self.z_move(c, &fmt_mm(lift), lift);
                }
            }
        }
        c.stats.travels += 1;
        let _ = write!(c.out, "G0 X{} Y{}", p.x.text(), p.y.text());
        Self::feed(c, self.s.travel_speed);
        c.out.push('\n');
        c.xy = Some((x, y));
        if c.z != Some(z.value()) {
            self.z_move(c, z.text(), z.value());
        }
        if retract {
            self.retract(c, 1);
        }
    }

    /// One solid polyline: a travel to its first point, then extrusion
    /// (coordinates written with 3 decimals).
    fn solid_line(&self, c: &mut Cursor, line: &[[f64; 2]], z: &Coord, per_mm: f64, speed: f64) {
        let pt = |p: &[f64; 2]| {
            Coord::from_f64(p[0], 3)
                .zip(Coord::from_f64(p[1], 3))
                .map(|(x, y)| Point { x, y })
        };
        let mut it = line.iter().filter_map(pt);
        let Some(first) = it.next() else { return };
        self.travel(c, &first, z);
        for p in it {
            let (x, y) = (p.x.value(), p.y.value());
            let (cx, cy) = c.xy.unwrap_or((x, y));
            let len = (x - cx).hypot(y - cy);
            let units = ((len * per_mm * E_SCALE).round() as i64).max(1);
            c.stats.edges += 1;
            c.stats.print_mm += len;
            c.stats.filament_mm += units as f64 / E_SCALE;
            let _ = write!(c.out, "G1 X{} Y{}", p.x.text(), p.y.text());
            self.e_word(c, units);
            Self::feed(c, speed);
            c.out.push('\n');
            c.xy = Some((x, y));
            c.extruded = true;
        }
    }

    fn placeholders(&self, t: &str) -> String {
        t.replace("{nozzle_temp}", &fmt_mm(self.s.nozzle_temp))
            .replace("{bed_temp}", &fmt_mm(self.s.bed_temp))
    }

    fn start_gcode(&self) -> String {
        if let Some(t) = &self.s.start_gcode {
            let mut t = self.placeholders(t);
            if !t.ends_with('\n') {
                t.push('\n');
            }
            return t;
        }
        let (n, b) = (fmt_mm(self.s.nozzle_temp), fmt_mm(self.s.bed_temp));
        let mut o = String::from("; start: generic Marlin printer\n");
        if self.s.bed_temp > 0.0 {
            let _ = writeln!(o, "M140 S{b} ; bed temperature, no wait");
        }
        let _ = writeln!(o, "M104 S{n} ; nozzle temperature, no wait");
        o.push_str("G28 ; home all axes\nG90 ; absolute X Y Z\n");
        if self.s.bed_temp > 0.0 {
            let _ = writeln!(o, "M190 S{b} ; wait for the bed");
        }
        let _ = writeln!(o, "M109 S{n} ; wait for the nozzle");
        o.push_str("G1 Z2 F600 ; lift\n");
        o
    }

    fn end_gcode(&self) -> String {
        if let Some(t) = &self.s.end_gcode {
            let mut t = self.placeholders(t);
            if !t.ends_with('\n') {
                t.push('\n');
            }
            return t;
        }
        let r = fmt_mm(self.s.retract_speed * 60.0);
        format!(
            "; end\nM107 ; fan off\nG91 ; relative moves\nG1 E-2 F{r} ; retract\nG1 Z10 F600 ; lift\n\
             G90 ; absolute moves\nM104 S0 ; nozzle off\nM140 S0 ; bed off\nM84 ; motors off\n"
        )
    }

    /// The G-code for `pf`. Fails for a model the format rejects
    /// ([`PathFile::validate`]) and for layers at z <= 0.
    pub fn write(&self, pf: &PathFile) -> Result<Vec<u8>, WriteError> {
        self.write_with_stats(pf).map(|(g, _)| g)
    }

    /// [`GcodeWriter::write`], with counts of what was written.
    pub fn write_with_stats(&self, pf: &PathFile) -> Result<(Vec<u8>, WriteStats), WriteError> {
        let mut v = Vec::new();
        let st = self.write_to(pf, &mut v)?;
        Ok((v, st))
    }

    /// [`GcodeWriter::write_with_stats`] with `solid` lines printed after
    /// each layer's path, under a `;TYPE:Solid infill` comment.
    pub fn write_with_solid(
        &self,
        pf: &PathFile,
        solid: &SolidLines,
    ) -> Result<(Vec<u8>, WriteStats), WriteError> {
        let mut v = Vec::new();
        let st = self.write_solid_to(pf, Some(solid), &mut v)?;
        Ok((v, st))
    }

    /// Streams the G-code to `out` (memory stays small however many 2.5D
    /// layers expand). The model is checked before the first byte is
    /// written, so a [`WriteError`] other than `Io` means nothing was.
    pub fn write_to<W: std::io::Write>(
        &self,
        pf: &PathFile,
        out: W,
    ) -> Result<WriteStats, WriteError> {
        self.write_solid_to(pf, None, out)
    }

    /// [`GcodeWriter::write_to`] with optional solid lines (see
    /// [`GcodeWriter::write_with_solid`]).
    pub fn write_solid_to<W: std::io::Write>(
        &self,
        pf: &PathFile,
        solid: Option<&SolidLines>,
        mut out: W,
    ) -> Result<WriteStats, WriteError> {
        pf.validate()?;
        if let Some(sl) = solid {
            sl.validate(pf.layers.len())?;
        }
        for (i, l) in pf.layers.iter().enumerate() {
            if l.z.value() <= 0.0 && !l.geometry.path.is_empty() {
                return Err(WriteError::NonPositiveZ {
                    layer: i + 1,
                    z: l.z.text().to_string(),
                });
            }
        }
        let s = &self.s;
        let area = std::f64::consts::PI * (s.filament_diameter / 2.0).powi(2);
        let mut c = Cursor {
            stats: WriteStats {
                layers: pf.layers.len(),
                ..WriteStats::default()
            },
            out: String::new(),
            xy: None,
            z: None,
            feed: None,
            e: 0,
            extruded: false,
        };
        let _ = writeln!(
            c.out,
            "; generated by gcz from-paths: {} layers\n; line width {} mm, filament {} mm, print {} mm/s, travel {} mm/s, retract {} mm",
            pf.layers.len(),
            fmt_mm(s.line_width),
            fmt_mm(s.filament_diameter),
            fmt_mm(s.print_speed),
            fmt_mm(s.travel_speed),
            fmt_mm(s.retract_length)
        );
        c.out.push_str(&self.start_gcode());
        c.out.push_str(if s.relative_e {
            "M83 ; relative E\n"
        } else {
            "M82 ; absolute E\n"
        });
        c.out.push_str("G92 E0\n");
        if s.prime_line {
            // Two passes along the front edge, z 0.3.
            let (x0, x1, y0, y1) = s.prime_line_box();
            let len = x1 - x0;
            let e = (s.line_width * PRIME_Z * len / area * E_SCALE).round() as i64;
            let _ = write!(
                c.out,
                ";PRIME_LINE\nG1 Z{} F600\nG0 X{} Y{} F6000\nG1 X{}",
                fmt_mm(PRIME_Z),
                fmt_mm(x0),
                fmt_mm(y0),
                fmt_mm(x1)
            );
            c.feed = None;
            self.e_word(&mut c, e);
            Self::feed(&mut c, 20.0);
            let _ = write!(c.out, "\nG0 Y{}\nG1 X{}", fmt_mm(y1), fmt_mm(x0));
            self.e_word(&mut c, e);
            c.out.push('\n');
            c.xy = Some((x0, y1));
            c.z = Some(PRIME_Z);
            c.extruded = true;
        }
        let _ = writeln!(c.out, ";LAYER_COUNT:{}", pf.layers.len());
        // Heights below each layer, for its thickness.
        let mut below: std::collections::BTreeSet<u64> = Default::default();
        let io = |e: std::io::Error| WriteError::Io(e.to_string());
        for (i, layer) in pf.layers.iter().enumerate() {
            out.write_all(c.out.as_bytes()).map_err(io)?;
            c.out.clear();
            let zv = layer.z.value();
            let under = below
                .range(..zv.to_bits())
                .next_back()
                .map(|b| f64::from_bits(*b));
            let thickness = zv - under.unwrap_or(0.0);
            if zv > 0.0 {
                below.insert(zv.to_bits());
            }
            let _ = writeln!(
                c.out,
                ";LAYER_CHANGE\n;Z:{}\n;HEIGHT:{}\n;LAYER:{i}",
                layer.z.text(),
                fmt_mm(thickness)
            );
            if s.node_comments {
                let prev: &[Option<Point>] = match i {
                    0 => &[],
                    _ => &pf.layers[i - 1].geometry.nodes,
                };
                let g = &layer.geometry;
                if !g.path.is_empty() && number_layer(&segments_of(g), prev) != **g {
                    let mut line = Vec::new();
                    write_path_line(&mut line, &g.path);
                    let _ = writeln!(c.out, "{NODES_COMMENT}{}", String::from_utf8_lossy(&line));
                }
            }
            if i == s.fan_layer && s.fan_speed > 0 {
                let _ = writeln!(c.out, "M106 S{}", s.fan_speed);
            }
            let speed = if i == 0 {
                s.first_layer_speed
            } else {
                s.print_speed
            };
            let per_mm = s.line_width * thickness / area * s.extrusion_multiplier;
            let g = &layer.geometry;
            let mut travel_next = true;
            for step in &g.path {
                let n = match step {
                    Step::Travel => {
                        travel_next = true;
                        continue;
                    }
                    Step::Node(n) => *n,
                };
                let Some(p) = g.node(n) else { continue };
                if travel_next {
                    self.travel(&mut c, p, &layer.z);
                    travel_next = false;
                    continue;
                }
                let (x, y) = (p.x.value(), p.y.value());
                let (cx, cy) = c.xy.unwrap_or((x, y));
                let len = (x - cx).hypot(y - cy);
                let units = ((len * per_mm * E_SCALE).round() as i64).max(1);
                c.stats.edges += 1;
                if c.out.len() >= 1 << 16 {
                    out.write_all(c.out.as_bytes()).map_err(io)?;
                    c.out.clear();
                }
                c.stats.print_mm += len;
                c.stats.filament_mm += units as f64 / E_SCALE;
                let _ = write!(c.out, "G1 X{} Y{}", p.x.text(), p.y.text());
                self.e_word(&mut c, units);
                Self::feed(&mut c, speed);
                c.out.push('\n');
                c.xy = Some((x, y));
                c.extruded = true;
            }
            let lines = solid.and_then(|sl| sl.layers.get(i).map(|l| (sl, l)));
            if let Some((sl, lines)) = lines.filter(|(_, l)| !l.is_empty()) {
                c.out.push_str(";TYPE:Solid infill\n");
                let per_mm = s.line_width * thickness / area * sl.extrusion_multiplier;
                for line in lines {
                    self.solid_line(&mut c, line, &layer.z, per_mm, speed);
                    if c.out.len() >= 1 << 16 {
                        out.write_all(c.out.as_bytes()).map_err(io)?;
                        c.out.clear();
                    }
                }
            }
        }
        c.out.push_str(&self.end_gcode());
        out.write_all(c.out.as_bytes()).map_err(io)?;
        out.flush().map_err(io)?;
        Ok(c.stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis() -> PathFile {
        PathFile::read(
            b"1 2 0 2 1 G 3 2 3\n3 2 3\n",
            b"1.25,2.75 2.25,3.50 1.75,2.00 3.00,1.50 5.00\nx x 1.85,2.20 2.95,1.60 5.10\n",
        )
        .unwrap()
    }

    fn body(g: &str) -> Vec<&str> {
        g.lines()
            .skip_while(|l| !l.starts_with(";LAYER_COUNT"))
            .take_while(|l| !l.starts_with("; end"))
            .collect()
    }

    #[test]
    fn thesis_example_gcode_by_hand() {
        let w = GcodeWriter::new(PrintSettings::default()).unwrap();
        let g = String::from_utf8(w.write(&thesis()).unwrap()).unwrap();
        // E per mm on layer 1 (thickness 5.00): 0.45 * 5 / (pi * 0.875^2) = 0.935 441.
        // Edge 1->2: (2.25,3.50)->(1.75,2.00): length sqrt(0.25 + 2.25) = 1.581 139,
        // E = 1.479 06; edge 2->0: (1.75,2.00)->(1.25,2.75): sqrt(0.25+0.5625) = 0.901 388,
        // E = 0.843 20 (total 2.32226).
        // Layer 2 thickness 0.10: 0.018 711 per mm.
        let want = [
            ";LAYER_COUNT:2",
            ";LAYER_CHANGE",
            ";Z:5.00",
            ";HEIGHT:5",
            ";LAYER:0",
            ";GCZ_NODES:1 2 0 2 1 G 3 2 3",
            "G1 Z5.00 F600",
            "G0 X2.25 Y3.50 F9000",
            "G1 X1.75 Y2.00 E1.47906 F1200",
            "G1 X1.25 Y2.75 E2.32226",
        ];
        let b = body(&g);
        assert_eq!(&b[..want.len()], &want[..], "{g}");
        // The travel to node 3 (3.00,1.50) from node 1 (2.25,3.50), 2.136 mm: retracts.
        let i = b
            .iter()
            .position(|l| l.starts_with("G0 X3.00 Y1.50"))
            .unwrap();
        assert!(
            b[i - 1].starts_with("G1 E") && b[i - 1].ends_with("F2100"),
            "{}",
            b[i - 1]
        );
        assert!(b[i + 1].starts_with("G1 E") && b[i + 1].ends_with("F2100"));
        // Layer 2: fan on, new height.
        let j = b.iter().position(|l| *l == ";LAYER:1").unwrap();
        assert_eq!(b[j - 2], ";Z:5.10");
        assert_eq!(b[j - 1], ";HEIGHT:0.1");
        assert_eq!(b[j + 1], ";GCZ_NODES:3 2 3");
        assert_eq!(b[j + 2], "M106 S255");
        assert!(g.contains("M109 S210") && g.contains("M190 S60") && g.contains("G28"));
    }

    #[test]
    fn stats() {
        let w = GcodeWriter::new(PrintSettings::default()).unwrap();
        let (_, st) = w.write_with_stats(&thesis()).unwrap();
        // Layer 1: 6 edges, 2 travels (start, to node 3) and 1 retraction;
        // layer 2: 2 edges, 1 travel, retracted (layer change).
        assert_eq!(
            (st.layers, st.edges, st.travels, st.retractions),
            (2, 8, 3, 2)
        );
        assert!(
            (st.filament_mm - (7.16328 + (7.21016 - 7.16328))).abs() < 1e-9,
            "{st:?}"
        );
    }

    #[test]
    fn relative_e_and_z_hop() {
        let s = PrintSettings {
            relative_e: true,
            z_hop: 0.4,
            node_comments: false,
            ..PrintSettings::default()
        };
        let g = String::from_utf8(GcodeWriter::new(s).unwrap().write(&thesis()).unwrap()).unwrap();
        assert!(g.contains("M83"));
        assert!(!g.contains("GCZ_NODES"));
        assert!(g.contains("G1 X1.75 Y2.00 E1.47906 F1200\nG1 X1.25 Y2.75 E0.84320\n"));
        assert!(g.contains("G1 E-0.80000 F2100\nG1 Z5.4 F600\nG0 X3.00 Y1.50 F9000\nG1 Z5.00 F600\nG1 E0.80000 F2100\n"), "{g}");
    }

    #[test]
    fn settings_toml_and_ranges() {
        let s = PrintSettings::from_toml("line_width = 0.5\nrelative_e = true\n").unwrap();
        assert_eq!(
            (s.line_width, s.relative_e, s.print_speed),
            (0.5, true, 40.0)
        );
        let e = PrintSettings::from_toml("line_widht = 0.5\n").unwrap_err();
        assert!(e.to_string().contains("line_widht"), "{e}");
        let e = PrintSettings::from_toml("filament_diameter = 0\n").unwrap_err();
        assert_eq!(e.to_string(), "setting filament_diameter = 0: too small");
        let d = PrintSettings::default();
        assert_eq!(PrintSettings::from_toml(&d.to_toml()).unwrap(), d);
        assert!(PrintSettings::toml_sets(
            "extrusion_multiplier = 1\n",
            "extrusion_multiplier"
        ));
        assert!(!PrintSettings::toml_sets(
            "line_width = 0.5\n",
            "extrusion_multiplier"
        ));
        assert!(!PrintSettings::toml_sets("[x\n", "extrusion_multiplier"));
    }

    #[test]
    fn prime_line_on_the_front_edge_of_the_bed() {
        let s =
            PrintSettings::from_toml("prime_line = true\nbed = [180, 180]\nmax_z = 180\n").unwrap();
        assert_eq!((s.bed, s.max_z), ([180.0, 180.0], 180.0));
        assert_eq!(s.prime_line_box(), (10.0, 110.0, 5.0, 5.4));
        let g = String::from_utf8(GcodeWriter::new(s).unwrap().write(&thesis()).unwrap()).unwrap();
        // 100 mm at 0.45 x 0.3 mm: 13.5 mm^3 / 2.40528 mm^2 = 5.61265 mm of filament
        assert!(
            g.contains(";PRIME_LINE\nG1 Z0.3 F600\nG0 X10 Y5 F6000\nG1 X110 E5.61265 F1200\nG0 Y5.4\nG1 X10 E11.22530\n"),
            "{g}"
        );
        // a small bed: 10 mm from either side
        let s = PrintSettings {
            bed: [60.0, 60.0],
            ..PrintSettings::default()
        };
        assert_eq!(s.prime_line_box(), (10.0, 50.0, 5.0, 5.4));
        let e = PrintSettings::from_toml("bed = [40, 200]\n").unwrap_err();
        assert_eq!(e.to_string(), "setting bed (width) = 40: too small");
        assert!(PrintSettings::from_toml("bed = 220\n").is_err());
    }

    #[test]
    fn refuses_bad_models() {
        let w = GcodeWriter::new(PrintSettings::default()).unwrap();
        let pf = PathFile::read(b"0 1\n", b"0,0 1,1 0\n").unwrap();
        assert!(matches!(
            w.write(&pf),
            Err(WriteError::NonPositiveZ { layer: 1, .. })
        ));
    }

    #[test]
    fn solid_lines_after_the_path_at_their_own_multiplier() {
        let s = PrintSettings {
            extrusion_multiplier: 0.5,
            node_comments: false,
            ..PrintSettings::default()
        };
        let w = GcodeWriter::new(s).unwrap();
        let pf = PathFile::read(b"0 1 0\n0 1 0\n", b"0,0 10,0 0.2\n0,0 10,0 0.4\n").unwrap();
        let solid = SolidLines {
            extrusion_multiplier: 1.0,
            layers: vec![vec![vec![[0.0, 1.0], [10.0, 1.0], [10.0, 1.5]]]],
        };
        let (g, st) = w.write_with_solid(&pf, &solid).unwrap();
        let g = String::from_utf8(g).unwrap();
        // layer 1: the path's two passes of 10 mm at half of 0.45 * 0.2 /
        // 2.40528 = 0.037418 per mm (0.18709 each), then the solid line at
        // full volume: 10 mm = 0.37418, 0.5 mm = 0.01871 (the 1 mm travel
        // to it retracts, as any travel of retract_min_travel)
        let want = "G1 X10 Y0 E0.18709 F1200\nG1 X0 Y0 E0.37418\n;TYPE:Solid infill\n\
                    G1 E-0.42582 F2100\nG0 X0.000 Y1.000 F9000\nG1 E0.37418 F2100\n\
                    G1 X10.000 Y1.000 E0.74836 F1200\nG1 X10.000 Y1.500 E0.76707\n";
        assert!(g.contains(want), "{g}");
        // only layer 1 has solid lines
        assert_eq!(g.matches(";TYPE:Solid infill").count(), 1);
        assert_eq!((st.edges, st.travels), (4 + 2, 2 + 1));
        // refused: lines for more layers than the paths, a bad multiplier
        let more = SolidLines {
            extrusion_multiplier: 1.0,
            layers: vec![vec![]; 3],
        };
        assert!(matches!(
            w.write_with_solid(&pf, &more),
            Err(WriteError::Solid(_))
        ));
        let bad = SolidLines {
            extrusion_multiplier: 0.0,
            layers: vec![],
        };
        assert!(matches!(
            w.write_with_solid(&pf, &bad),
            Err(WriteError::Solid(_))
        ));
        let nan = SolidLines {
            extrusion_multiplier: 1.0,
            layers: vec![vec![vec![[f64::NAN, 0.0]]]],
        };
        let e = w.write_with_solid(&pf, &nan).unwrap_err().to_string();
        assert_eq!(
            e,
            "solid lines: layer 1 (1-based) has a coordinate that is not finite"
        );
    }

    #[test]
    fn tiny_edges_still_extrude() {
        let w = GcodeWriter::new(PrintSettings::default()).unwrap();
        let pf = PathFile::read(b"0 1\n", b"0,0 0.000001,0 0.2\n").unwrap();
        let g = String::from_utf8(w.write(&pf).unwrap()).unwrap();
        assert!(g.contains("G1 X0.000001 Y0 E0.00001"), "{g}");
    }
}
