//! Golden tests with the thesis's examples (testdata/thesis/) and property
//! tests of the reader/writer.

use gcz_paths::{Coord, Geometry, Layer, PathFile, Point, Step};
use proptest::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

fn thesis(dir: &str) -> (Vec<u8>, Vec<u8>) {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../testdata/thesis")
        .join(dir);
    (
        std::fs::read(d.join("paths.txt")).unwrap(),
        std::fs::read(d.join("corners.txt")).unwrap(),
    )
}

fn pt(x: &str, y: &str) -> Option<Point> {
    Some(Point::parse(x, y).unwrap())
}
fn z(t: &str) -> Coord {
    Coord::parse(t).unwrap()
}
fn path(s: &str) -> Vec<Step> {
    s.split(' ')
        .map(|t| {
            if t == "G" {
                Step::Travel
            } else {
                Step::Node(t.parse().unwrap())
            }
        })
        .collect()
}

/// The model of Tables 3.2/3.3, built by hand from the thesis.
fn layer1() -> Geometry {
    Geometry {
        path: path("1 2 0 2 1 G 3 2 3"),
        nodes: vec![
            pt("1.25", "2.75"),
            pt("2.25", "3.50"),
            pt("1.75", "2.00"),
            pt("3.00", "1.50"),
        ],
    }
}
fn layer2() -> Geometry {
    Geometry {
        path: path("3 2 3"),
        nodes: vec![None, None, pt("1.85", "2.20"), pt("2.95", "1.60")],
    }
}

#[test]
fn thesis_two_layers() {
    let (p, c) = thesis("two_layers");
    let pf = PathFile::read(&p, &c).unwrap();
    let want = PathFile {
        layers: vec![
            Layer {
                geometry: Arc::new(layer1()),
                z: z("5.00"),
            },
            Layer {
                geometry: Arc::new(layer2()),
                z: z("5.10"),
            },
        ],
    };
    assert_eq!(pf, want);
    assert!(!pf.is_repeat(1));
    assert_eq!(pf.write().unwrap(), (p, c));
}

#[test]
fn thesis_five_layers_2_5d() {
    let (p, c) = thesis("five_layers_2_5d");
    let pf = PathFile::read(&p, &c).unwrap();
    let g1 = Arc::new(layer1());
    let g2 = Arc::new(layer2());
    // Built as separate copies: the writer must detect the repeats itself.
    let want = PathFile {
        layers: vec![
            Layer {
                geometry: g1.clone(),
                z: z("5.00"),
            },
            Layer {
                geometry: Arc::new(layer1()),
                z: z("5.10"),
            },
            Layer {
                geometry: g1,
                z: z("5.20"),
            },
            Layer {
                geometry: g2,
                z: z("5.30"),
            },
            Layer {
                geometry: Arc::new(layer2()),
                z: z("5.40"),
            },
        ],
    };
    assert_eq!(pf, want);
    let repeats: Vec<bool> = (0..5).map(|i| pf.is_repeat(i)).collect();
    assert_eq!(repeats, [false, true, true, false, true]);
    assert_eq!(want.write().unwrap(), (p.clone(), c.clone()));
    assert_eq!(pf.write().unwrap(), (p, c));
}

fn coord_text() -> impl Strategy<Value = String> {
    (any::<bool>(), 0u32..400, 0usize..5, any::<u64>()).prop_map(|(neg, int, dec, frac)| {
        let mut s = String::new();
        if neg {
            s.push('-');
        }
        s.push_str(&int.to_string());
        if dec > 0 {
            s.push('.');
            let f = format!("{:020}", frac);
            s.push_str(&f[..dec]);
        }
        s
    })
}

fn point() -> impl Strategy<Value = Point> {
    (coord_text(), coord_text()).prop_map(|(x, y)| Point::parse(&x, &y).unwrap())
}

/// A valid geometry: 1..10 nodes (some absent), a path of 0..4 segments.
fn geometry() -> impl Strategy<Value = Geometry> {
    prop::collection::vec(prop::option::weighted(0.8, point()), 1..10).prop_flat_map(|nodes| {
        let present: Vec<u32> = (0..nodes.len() as u32)
            .filter(|&i| nodes[i as usize].is_some())
            .collect();
        let segs = if present.len() >= 2 {
            prop::collection::vec(
                prop::collection::vec(prop::sample::select(present), 2..7),
                0..4,
            )
            .boxed()
        } else {
            Just(vec![]).boxed()
        };
        (Just(nodes), segs).prop_map(|(nodes, segs)| {
            let mut path = Vec::new();
            for seg in segs {
                let mut s: Vec<u32> = Vec::new();
                for n in seg {
                    if s.last() != Some(&n) {
                        s.push(n);
                    }
                }
                if s.len() < 2 {
                    continue;
                }
                if !path.is_empty() {
                    path.push(Step::Travel);
                }
                path.extend(s.into_iter().map(Step::Node));
            }
            Geometry { path, nodes }
        })
    })
}

/// Layers where about a third repeat the geometry before (2.5D).
fn pathfile() -> impl Strategy<Value = PathFile> {
    prop::collection::vec((geometry(), any::<u8>(), coord_text()), 0..8).prop_map(|ls| {
        let mut layers: Vec<Layer> = Vec::new();
        for (g, r, zt) in ls {
            let geometry = match layers.last() {
                Some(prev) if r % 3 == 0 => {
                    if r % 2 == 0 {
                        prev.geometry.clone()
                    } else {
                        Arc::new((*prev.geometry).clone())
                    }
                }
                _ => Arc::new(g),
            };
            layers.push(Layer {
                geometry,
                z: Coord::parse(&zt).unwrap(),
            });
        }
        PathFile { layers }
    })
}

proptest! {
    #[test]
    fn write_then_read_is_identity(pf in pathfile()) {
        let (p, c) = pf.write().unwrap();
        let back = PathFile::read(&p, &c).unwrap();
        prop_assert_eq!(&back, &pf);
        prop_assert_eq!(back.write().unwrap(), (p, c));
    }

    /// Damaged files: reading never panics, and whatever it accepts is
    /// written and read back stably.
    #[test]
    fn damaged_files_are_refused_or_stable(
        pf in pathfile(),
        edits in prop::collection::vec((any::<bool>(), any::<prop::sample::Index>(),
            prop::sample::select(&b" ,x.G0123\n-\r9\xff"[..])), 1..6),
    ) {
        let (mut p, mut c) = pf.write().unwrap();
        for (which, at, byte) in edits {
            let f = if which { &mut p } else { &mut c };
            if f.is_empty() { f.push(byte); continue; }
            let i = at.index(f.len());
            match byte % 3 { 0 => { f.remove(i); } 1 => f.insert(i, byte), _ => f[i] = byte }
        }
        if let Ok(m) = PathFile::read(&p, &c) {
            let (p2, c2) = m.write().unwrap();
            let m2 = PathFile::read(&p2, &c2).unwrap();
            prop_assert_eq!(&m2, &m);
            prop_assert_eq!(m2.write().unwrap(), (p2, c2));
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(p in prop::collection::vec(any::<u8>(), 0..200),
                                   c in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = PathFile::read(&p, &c);
    }
}
