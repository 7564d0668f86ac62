#![no_main]
//! Any bytes from a printer must classify without panicking; the MeatPack
//! decoder must take any byte stream; packing a cleaned line must unpack to it.
use gcz_send::meatpack::{command, pack_line, Unpacker, CMD_ENABLE};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for line in data.split(|&b| b == b'\n') {
        let _ = gcz_send::parse_reply(line);
    }
    let mut u = Unpacker::default();
    let mut out = Vec::new();
    for &b in data {
        u.push(b, &mut out);
    }
    if let Some(clean) = gcz_send::clean_line(data) {
        if let Ok(packed) = pack_line(&clean, false) {
            let mut u = Unpacker::default();
            let mut out = Vec::new();
            for b in command(CMD_ENABLE).into_iter().chain(packed) {
                u.push(b, &mut out);
            }
            let mut want = clean.clone();
            want.push(b'\n');
            assert_eq!(out, want);
        }
    }
});
