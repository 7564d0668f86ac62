//! Property tests over block layouts and parameters: any `.bgcode` written
//! with any compression, encoding and checksum type, with thumbnails and
//! metadata, splits into text + skeleton and rebuilds byte for byte, every
//! block from its content; a skeleton survives its byte form.

use gcz_bgcode::{rebuild, split, write::write_with, Config, Skeleton};
use proptest::prelude::*;

/// G-code-like lines; `wild` adds lines of any printable characters (which
/// libbgcode's MeatPack may not give back as they were).
fn gcode(wild: bool) -> impl Strategy<Value = Vec<u8>> {
    let line = prop_oneof![
        (
            0u8..4,
            proptest::collection::vec(
                (proptest::sample::select(b"XYZEF".to_vec()), -5000i32..5000),
                0..4
            )
        )
            .prop_map(|(g, ws)| {
                let mut s = format!("G{g}");
                for (l, n) in ws {
                    s.push_str(&format!(" {}{}", l as char, f64::from(n) / 100.0));
                }
                s
            }),
        "M[0-9]{1,3}( [SPR][0-9]{1,3})?",
        ";[A-Z_:]{0,12}",
        "G1 X[0-9] ; [a-z ]{0,8}",
        Just(String::new()),
        if wild { "[ -~]{0,30}" } else { "M1[0-9]{2}" },
    ];
    proptest::collection::vec(line, 0..400).prop_map(|ls| {
        let mut v = Vec::new();
        for l in ls {
            v.extend_from_slice(l.as_bytes());
            v.push(b'\n');
        }
        v
    })
}

fn ini() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(("[a-z_ ]{1,12}", "[ -~]{0,20}"), 0..20).prop_map(|kv| {
        let mut v = Vec::new();
        for (k, val) in kv {
            v.extend_from_slice(format!("{k}={val}\n").as_bytes());
        }
        v
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn any_layout_rebuilds_every_block(
        (wild, text) in any::<bool>().prop_flat_map(|w| (Just(w), gcode(w))),
        mds in (ini(), ini(), ini(), ini()),
        thumbs in proptest::collection::vec((0u16..3, 1u16..400, 1u16..400, proptest::collection::vec(any::<u8>(), 0..300)), 0..3),
        gc in 0u16..4, ge in 0u16..3, sc in 0u16..4, mc in 0u16..4, ct in 0u16..2,
    ) {
        let cfg = Config { gcode_compression: gc, gcode_encoding: ge, slicer_compression: sc, metadata_compression: mc, checksum_type: ct };
        let th: Vec<([u8; 6], Vec<u8>)> = thumbs.into_iter().map(|(f, w, h, d)| {
            let mut p = [0u8; 6];
            p[..2].copy_from_slice(&f.to_le_bytes());
            p[2..4].copy_from_slice(&w.to_le_bytes());
            p[4..].copy_from_slice(&h.to_le_bytes());
            (p, d)
        }).collect();
        let file = write_with(&text, &mds.0, &mds.1, &th, &mds.2, &mds.3, &cfg);
        let (sk, t) = split(&file).unwrap();
        prop_assert_eq!(rebuild(&sk, &t).unwrap(), file.clone());
        let r = sk.report();
        prop_assert_eq!(r.other_kept, 0, "{:?}", r);
        if !wild {
            prop_assert_eq!(r.gcode_kept, 0, "{:?}", r);
        }
        prop_assert_eq!(Skeleton::from_bytes(&sk.to_bytes()).unwrap(), sk);
        // the libbgcode-style conversion takes any of them
        prop_assert!(gcz_bgcode::ascii::to_ascii(&Skeleton::from_bytes(&split(&file).unwrap().0.to_bytes()).unwrap(), &t).is_ok());
    }

    /// Blocks another writer made (here: G-code packed from text the
    /// decoder does not give back as it was, with `*` checksums) are kept as
    /// their bytes, and the file still comes back exactly.
    #[test]
    fn blocks_that_do_not_rebuild_are_kept(n in 1u32..50) {
        let mut text = Vec::new();
        for i in 0..n {
            text.extend_from_slice(format!("G1 X{i}*12\nG1 Y1\n").as_bytes());
        }
        let file = write_with(&text, b"", b"", &[], b"", b"", &Config::default());
        let (sk, t) = split(&file).unwrap();
        prop_assert_eq!(rebuild(&sk, &t).unwrap(), file);
        prop_assert_eq!(sk.report().gcode_kept, 1);
    }
}
