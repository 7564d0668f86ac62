//! FORMAT.md is exact enough for a second decoder of the default profile:
//! a Python decoder that follows the text and nothing else
//! (`crates/core/tests/spec_decoder_default.py`: range coder, integer and
//! stream models, static rANS, stream codings 0-4, models 0, 1 and 2,
//! container) decodes what `gcz encode` writes by default, byte for byte:
//! every testdata file, a mix of G-code, random bytes and odd numbers,
//! small corpus files (PrusaSlicer, CuraEngine, thumbnails, relative E,
//! CNC, Slic3r, KISSlicer), and the same files with their model 2 blocks
//! rewritten as model 1 (version 1 files, as written before model 2).
//!
//! The decoder runs under `$GCZ_PYTHON` if set, else `python3`, and needs
//! the `zstandard` package. Without them the test is skipped with a
//! message, except when `GCZ_PYTHON` is set or `GCZ_REQUIRE_CORPUS=1`
//! (CI), where that fails it; missing corpus files fail it only with
//! `GCZ_REQUIRE_CORPUS=1`.

use gcz_codec::container::{frame_block, index_bytes, BlockHeader, FileHeader, Footer};
use gcz_codec::internals::{encode_stream, StreamOptions};
use gcz_codec::{EncodeOptions, Level, Limits, Place};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Small corpus files (relative to the corpus root): together about 2 MB,
/// chosen to cover the slicers and features the models treat specially.
const CORPUS: &[&str] = &[
    // PrusaSlicer 2.5, spiral vase: ;TYPE:/;WIDTH: comments, follow predictor
    "generated/prusaslicer/vase_0.2_spiralvase.gcode",
    // CuraEngine 4.13 (;TYPE: without ;WIDTH:)
    "generated/curaengine/vase_0.2_spiralize.gcode",
    // PrusaSlicer 2.6, relative E (M83), PNG thumbnails (opcode 9, stream
    // 6), ;WIDTH:/;HEIGHT: keys: the reference text of libbgcode's test file
    "public/prusa3d__libbgcode/tests_data_mini_cube_b_ref.gcode",
    // Slic3r 1.3
    "generated/slic3r/calibration_cube25_0.2_rectilinear.gcode",
    // KISSlicer: other comment style
    "public/demestav__3D-Printing/calibration_solidbox.gcode",
    // hand-written calibration G-code with N line numbers
    "public/cncjs__cncjs/examples_gcode_Circle_Diamond_Square_Calibration.gcode",
    // inch, G91 relative XYZ, G42
    "public/cncjs__cncjs/examples_gcode_helical-thread-milling.gcode",
    // BambuStudio 2.3, relative E
    "public/malekgxd__slicercompare/temp_plate_1.gcode",
    // Fusion 360 CNC, parenthesis comments
    "public/shooshx__led_floor/cad_nc_12mm_tests_1055_utab_265bit.nc",
    // Mr Beam laser
    "public/mrbeam__test_rsc/critical_designs_Fillings-in-defs.gco",
];

/// Rewrites every model 2 block of `gcz` as model 1 (per-letter number
/// streams, FORMAT.md 7.1) in a version 1 file, as encoders wrote before
/// model 2; the Rust decoder checks the result.
fn to_model1(gcz: &[u8], data: &[u8]) -> Option<Vec<u8>> {
    let fh = FileHeader::parse(gcz).unwrap();
    let index = gcz_codec::read_index(gcz, &Limits::DEFAULT).unwrap();
    let so = StreamOptions {
        zstd_level: 3,
        zstd_level_ints: 3,
        lzma: None,
        adaptive: true,
    };
    let mut out = FileHeader { version: 1, ..fh }.to_bytes().to_vec();
    let mut entries = Vec::new();
    let mut any = false;
    for (n, e) in index.blocks.iter().enumerate() {
        let at = e.block_offset as usize;
        let hlen = u32::from_le_bytes(gcz[at + 4..at + 8].try_into().unwrap()) as usize;
        let place = Place::Block {
            n: n as u64,
            offset: e.block_offset,
        };
        let mut h =
            BlockHeader::parse(&gcz[at + 8..at + 8 + hlen], place, &Limits::DEFAULT).unwrap();
        let plen = h.payload_len() as usize;
        let mut payload = vec![gcz[at + 8 + hlen..at + 8 + hlen + plen].to_vec()];
        if h.model == 2 {
            let block = &data[e.decoded_offset as usize..][..e.decoded_size as usize];
            let streams = gcz_codec::internals::columnar_encode_with(block, false)?;
            h.model = 1;
            h.streams.clear();
            payload.clear();
            for s in &streams {
                let (coding, bytes) = encode_stream(&s.data, s.kind, &so);
                h.streams.push(gcz_codec::container::StreamEntry {
                    id: s.id,
                    coding: coding as u8,
                    raw_len: s.data.len() as u64,
                    coded_len: bytes.len() as u64,
                });
                payload.push(bytes);
            }
            any = true;
        }
        entries.push(h.index_entry(out.len() as u64));
        let parts: Vec<&[u8]> = payload.iter().map(|p| p.as_slice()).collect();
        out.extend_from_slice(&frame_block(&h.to_bytes(), &parts));
    }
    if !any {
        return None;
    }
    let footer = Footer::parse(&gcz[gcz.len() - 40..]).unwrap();
    let index_offset = out.len() as u64;
    out.extend_from_slice(&index_bytes(&entries));
    out.extend_from_slice(
        &Footer {
            index_offset,
            ..footer
        }
        .to_bytes(),
    );
    assert_eq!(gcz_codec::decode(&out).unwrap(), data, "model 1 rewrite");
    Some(out)
}

struct Run<'a> {
    py: &'a str,
    dir: &'a Path,
    secs: f64,
    bytes: usize,
    files: usize,
    /// What the decoder said of each file (blocks, models, codings).
    said: Vec<String>,
}

impl Run<'_> {
    fn check(&mut self, name: &str, data: &[u8], gcz: &[u8]) {
        let (g, o) = (self.dir.join("f.gcz"), self.dir.join("f.orig"));
        std::fs::write(&g, gcz).unwrap();
        std::fs::write(&o, data).unwrap();
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("crates/core/tests/spec_decoder_default.py");
        let t = Instant::now();
        let out = Command::new(self.py)
            .arg(script)
            .arg(&g)
            .arg(&o)
            .output()
            .unwrap();
        let secs = t.elapsed().as_secs_f64();
        let msg = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}: {msg}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!(
            "{name}: {} bytes in {secs:.2} s: {}",
            data.len(),
            msg.trim()
        );
        self.said.push(msg.trim().to_string());
        self.secs += secs;
        self.bytes += data.len();
        self.files += 1;
    }

    /// The default encoding of `data` (also at `block` bytes per block
    /// if given), its model 1 rewrite, and its encodings at levels fast
    /// and max.
    fn all(&mut self, name: &str, data: &[u8], block: Option<usize>) {
        let mut opts = vec![EncodeOptions::default()];
        if let Some(b) = block {
            opts.push(EncodeOptions {
                block_size: b,
                ..EncodeOptions::default()
            });
        }
        for (i, o) in opts.iter().enumerate() {
            let gcz = gcz_codec::encode(data, o).unwrap();
            let tag = if i == 0 { "" } else { " (small blocks)" };
            self.check(&format!("{name}{tag}"), data, &gcz);
            if let Some(v1) = to_model1(&gcz, data) {
                self.check(&format!("{name}{tag} as model 1"), data, &v1);
            }
        }
        // The other levels as the encoder writes them: model 1 with static
        // rANS and zstd streams (fast), 8 MiB blocks with LZMA2 text (max).
        for l in [Level::Fast, Level::Max] {
            let gcz = gcz_codec::encode(data, &EncodeOptions::level(l)).unwrap();
            self.check(&format!("{name} at level {}", l.name()), data, &gcz);
        }
    }
}

/// Pseudo-random G-code that goes through the models' rarer branches:
/// layers that repeat a path (follow and travel predictors), G90/G91 and
/// M82/M83 switches, feature and width comments in every spelling the
/// rules read (and some they reject), comment keys, by-shape letters,
/// checksummed and numbered lines, arcs, lower case, odd numbers.
fn odd_gcode(seed: u64, layers: usize) -> Vec<u8> {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut rnd = move |n: u64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x % n
    };
    let mut out = String::new();
    let path: Vec<(i64, i64)> = (0..40)
        .map(|_| (rnd(200_000) as i64, rnd(200_000) as i64))
        .collect();
    let mm = |v: i64| format!("{}.{:03}", v / 1000, v.rem_euclid(1000));
    let comments = [
        ";TYPE:Perimeter",
        "; TYPE:Infill",
        ";FEATURE: Outer wall",
        ";WIDTH:0.45",
        "; WIDTH:0.5",
        ";WIDTH: 0.42",
        ";LINE_WIDTH: 0.4",
        ";LINE_WIDTH:.38",
        ";HEIGHT:0.2",
        ";LAYER_HEIGHT:0.3",
        ";WIDTH:abc",
        ";WIDTH:1e400",
        ";WIDTH:-2.5E-1",
        ";HEIGHT:nan",
        ";Z_HEIGHT: 0.6",
        "(paren WIDTH:0.3)",
        ";",
    ];
    let mut e = 0i64;
    for layer in 0..layers {
        out.push_str(&format!(
            ";LAYER_CHANGE\n;Z:{}\nG1 Z{} F9000\n",
            mm(200 * (layer as i64 + 1)),
            mm(200 * (layer as i64 + 1))
        ));
        let rel = rnd(4) == 0;
        out.push_str(if rel { "M83\n" } else { "M82\n" });
        for (i, &(px, py)) in path.iter().enumerate() {
            let (px, py) = (px + rnd(7) as i64 - 3, py + rnd(7) as i64 - 3);
            match rnd(24) {
                0 => out.push_str(comments[rnd(comments.len() as u64) as usize]),
                1 => out.push_str(&format!(
                    "G0 X{} Y{} F{}",
                    mm(px),
                    mm(py),
                    6000 + 600 * rnd(3)
                )),
                2 => out.push_str(&format!("M104 S{}\nM106 S{}", 200 + rnd(3), rnd(256))),
                3 => {
                    let l = format!("N{} G1 X{} Y{}", i, mm(px), mm(py));
                    let c = l.bytes().fold(0u8, |a, b| a ^ b);
                    out.push_str(&format!("{l}*{c}"));
                }
                4 => out.push_str(&format!(
                    "G2 X{} Y{} I{} J-{} E{}",
                    mm(px),
                    mm(py),
                    mm(5000),
                    mm(2500),
                    mm(300)
                )),
                5 => out.push_str(&format!("g1 x{} y{} ; lower case", mm(px), mm(py))),
                6 => out.push_str(&format!(
                    "G91\nG1 X{} Y-{} Z0.2\nG1 Z-0.2\nG90",
                    mm(1500),
                    mm(500)
                )),
                7 => out.push_str(&format!("G1 X-0 Y+{} E01 F{}.", mm(py), rnd(9000))),
                8 => out.push_str(&format!("G92 E0\nM73 P{} R{}", layer, layers - layer)),
                _ => {
                    let d = 20 + rnd(400) as i64;
                    e += d;
                    let ev = if rel { d } else { e };
                    out.push_str(&format!(
                        "G1 X{} Y{} E{}.{:05}",
                        mm(px),
                        mm(py),
                        ev / 100_000,
                        ev % 100_000
                    ));
                }
            }
            out.push_str(if rnd(30) == 0 { " \n" } else { "\n" });
        }
    }
    out.into_bytes()
}

fn files_under(d: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(d).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, out);
        } else if p.extension().is_none_or(|x| x != "py" && x != "md") {
            out.push(p);
        }
    }
}

#[test]
fn python_decoder_from_the_spec_decodes_the_default_profile() {
    let Some(py) = gcz_testkit::spec_python("default_spec", "import zstandard") else {
        return;
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let mut run = Run {
        py: &py,
        dir: dir.path(),
        secs: 0.0,
        bytes: 0,
        files: 0,
        said: Vec::new(),
    };
    let mut files = Vec::new();
    files_under(&root.join("testdata"), &mut files);
    files.sort();
    for f in &files {
        let name = f.strip_prefix(&root).unwrap().display().to_string();
        // One file also at 64 KiB blocks: blocks that start mid-file, and
        // a block with X variant 2 (the others use 0, 1 and 3).
        let small = name.ends_with("prusa_box10_grid.gcode").then_some(64 << 10);
        run.all(&name, &std::fs::read(f).unwrap(), small);
    }
    // G-code, pseudo-random bytes and numbers the tokenizer must keep as
    // text, in blocks of 1 KiB and of the default size.
    let hexnut = std::fs::read(root.join("testdata/prusa_hexnut_relE.gcode")).unwrap();
    let mut rng = gcz_testkit::XorShift64::new();
    let mix = gcz_testkit::mixed_input(&hexnut, &mut rng);
    run.all("mix", &mix, Some(1 << 10));
    // Moves to pseudo-random points: per-letter residuals without
    // structure, which the static rANS (coding 3) codes smallest in model 1.
    let mut rnd = Vec::new();
    for i in 0..6000u64 {
        let x = rng.next_u64();
        let (a, b, c) = (x % 200_000, (x >> 20) % 200_000, (x >> 40) % 4000);
        rnd.extend_from_slice(
            format!(
                "G1 X{}.{:03} Y{}.{:03} E{}.{:04}{}\n",
                a / 1000,
                a % 1000,
                b / 1000,
                b % 1000,
                c / 1000,
                c % 1000,
                if i % 7 == 0 { " F1800" } else { "" }
            )
            .as_bytes(),
        );
    }
    run.all("random moves", &rnd, None);
    // A thumbnail run with CRLF line ends (opcode 9 ending in `\r\n`), CRLF
    // G-code, and a last line without a line end.
    let read = |f: &str| std::fs::read(root.join(f)).unwrap();
    let mut crlf = read("testdata/handmade/klipper_thumbnail.gcode");
    crlf.extend(read("testdata/prusa_hexnut_relE.gcode"));
    let mut crlf: Vec<u8> = crlf
        .iter()
        .flat_map(|&c| if c == b'\n' { vec![b'\r', c] } else { vec![c] })
        .collect();
    crlf.extend(read("testdata/handmade/cnc_paren_crlf.nc"));
    run.all("thumbnail and G-code, CRLF", &crlf, None);
    for seed in 1..=4 {
        run.all(
            &format!("odd G-code {seed}"),
            &odd_gcode(seed, 60),
            Some(8 << 10),
        );
    }
    // The same script reads embedded-profile blocks (model 3) through
    // spec_decoder.py.
    let hex = std::fs::read(root.join("testdata/prusa_hexnut_relE.gcode")).unwrap();
    let gcz = gcz_codec::encode(&hex, &EncodeOptions::embedded()).unwrap();
    run.check("prusa_hexnut_relE.gcode, embedded profile", &hex, &gcz);
    for f in CORPUS {
        if let Some(p) = gcz_testkit::corpus_file("default_spec", f) {
            run.all(f, &std::fs::read(p).unwrap(), None);
        }
    }
    // Every stream coding was read by the spec decoder somewhere (coding 4,
    // LZMA2, in the text streams of the corpus files and of odd G-code).
    for c in 0..=4 {
        assert!(
            run.said.iter().any(|m| {
                let codings = m.split("codings [").nth(1).unwrap_or("");
                let list = codings.split(']').next().unwrap_or("");
                list.split(", ").any(|x| x == c.to_string())
            }),
            "no file used coding {c}"
        );
    }
    eprintln!(
        "python decoder: {} files, {:.1} MB in {:.1} s",
        run.files,
        run.bytes as f64 / 1e6,
        run.secs
    );
}
