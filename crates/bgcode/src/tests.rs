use super::*;

#[test]
fn damaged_input_is_an_error_naming_the_block() {
    let mut b = write_gcode(b"G1 X1\nG1 X2\n", &[("Producer", "t")], &Config::default());
    assert!(parse(&b).is_ok());
    let n = b.len();
    b[n - 6] ^= 1;
    let e = parse(&b).unwrap_err();
    assert!(matches!(e, Error::Crc { block: 4, .. }), "{e}");
    let e = parse(&b[..n - 2]).unwrap_err();
    assert!(matches!(e, Error::Truncated { block: 4, .. }), "{e}");
    assert_eq!(parse(b"GCD").unwrap_err(), Error::NotBgcode);
    assert_eq!(parse(b"GCDE\x01\0").unwrap_err(), Error::TruncatedHeader);
}
