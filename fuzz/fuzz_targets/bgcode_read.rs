#![no_main]
//! The .bgcode reader on arbitrary bytes (behind a bgcode file header
//! unless they bring their own): parse, split, rebuild and the conversion
//! to plain G-code return Ok or an error, never panic; a split always
//! rebuilds the exact input; and a skeleton read from arbitrary bytes
//! rebuilds or refuses.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut input = Vec::new();
    if !data.starts_with(b"GCDE") {
        input.extend_from_slice(b"GCDE\x01\0\0\0\x01\0");
    }
    input.extend_from_slice(data);
    let _ = gcz_bgcode::parse(&input);
    if let Ok((sk, text)) = gcz_bgcode::split(&input) {
        assert_eq!(gcz_bgcode::rebuild(&sk, &text).unwrap(), input);
        let _ = gcz_bgcode::ascii::to_ascii(&sk, &text);
        assert_eq!(
            gcz_bgcode::Skeleton::from_bytes(&sk.to_bytes()).unwrap(),
            sk
        );
    }
    if let Ok(sk) = gcz_bgcode::Skeleton::from_bytes(data) {
        let _ = gcz_bgcode::rebuild(&sk, b"G1 X1\n");
        let _ = gcz_bgcode::ascii::to_ascii(&sk, b"G1 X1\n");
    }
});
