//! Proptest round trips through the embedded profile's encoder
//! (`gcz_codec::EncodeOptions::embedded()`, model 3 or stored model 0 per
//! block) at small block sizes, decoded both by gcz-codec (the host path)
//! and by gcz-core alone (the board path, odd output buffer sizes); and
//! damaged files never panic and fail with the block named.

use gcz_codec::{decode, encode, EncodeOptions};
use gcz_stream::gcz_core::{GczFile, Limits};
use proptest::prelude::*;

mod common;
use common::core_decode;

fn opts(block: usize) -> EncodeOptions {
    EncodeOptions {
        block_size: block,
        ..EncodeOptions::embedded()
    }
}

fn gcode_line() -> impl Strategy<Value = String> {
    prop_oneof![
        (-500i32..500, -500i32..500, 0u32..100000).prop_map(|(x, y, e)| format!(
            "G1 X{}.{} Y{} E{:.5}",
            x,
            (x.unsigned_abs() % 10),
            y,
            e as f64 / 1e4
        )),
        (0u32..400).prop_map(|z| format!("G1 Z{:.2} F7800", z as f64 / 100.0)),
        Just(";TYPE:Perimeter".to_string()),
        Just(";WIDTH:0.45".to_string()),
        Just("G91".to_string()),
        Just("G90".to_string()),
        Just("M83".to_string()),
        Just("M82".to_string()),
        Just("G92 E0".to_string()),
        "[ -~]{0,30}",
        "[XYZEF][-+.0-9]{0,8}( [a-z;]{0,3})?",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn gcode_like_roundtrip(lines in prop::collection::vec(gcode_line(), 0..400),
                            crlf in any::<bool>(), last_nl in any::<bool>(),
                            block in 1usize..3000, buf in 1usize..300) {
        let nl = if crlf { "\r\n" } else { "\n" };
        let mut s = lines.join(nl);
        if last_nl { s.push_str(nl); }
        let data = s.into_bytes();
        let gcz = encode(&data, &opts(block)).unwrap();
        prop_assert_eq!(&decode(&gcz).unwrap(), &data);
        prop_assert_eq!(&core_decode(&gcz, buf).unwrap(), &data);
    }

    #[test]
    fn arbitrary_bytes_roundtrip(data in prop::collection::vec(any::<u8>(), 0..5000),
                                 block in 1usize..2000, buf in 1usize..100) {
        let gcz = encode(&data, &opts(block)).unwrap();
        prop_assert_eq!(&decode(&gcz).unwrap(), &data);
        prop_assert_eq!(&core_decode(&gcz, buf).unwrap(), &data);
    }

    #[test]
    fn damage_is_an_error_naming_the_block(lines in prop::collection::vec(gcode_line(), 50..300),
                                          at in any::<prop::sample::Index>(), bit in 0u8..8,
                                          cut in any::<bool>()) {
        let data = lines.join("\n").into_bytes();
        let gcz = encode(&data, &opts(512)).unwrap();
        let f = GczFile::open(&gcz, Limits::EMBEDDED).unwrap();
        // Damage inside a block (not the header, index or footer).
        let first = f.entry(0).unwrap().block_offset as usize;
        let end = f.footer.index_offset as usize;
        prop_assume!(end > first);
        let pos = first + at.index(end - first);
        let bad = if cut {
            gcz[..pos].to_vec()
        } else {
            let mut b = gcz.clone();
            b[pos] ^= 1 << bit;
            b
        };
        match core_decode(&bad, 64) {
            Ok(out) => prop_assert!(false, "damage at {} not detected ({} bytes out)", pos, out.len()),
            Err(e) => {
                if !cut {
                    prop_assert!(e.block().is_some(), "{}", e);
                }
            }
        }
        prop_assert!(decode(&bad).is_err());
    }
}
