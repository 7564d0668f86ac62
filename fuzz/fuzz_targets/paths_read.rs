//! Fuzz target for the paths.txt/corners.txt reader: the input is split at
//! its first NUL byte into (paths.txt, corners.txt). Reading must never
//! panic, and whatever it accepts must be written and read back unchanged.
#![no_main]

use gcz_paths::PathFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (paths, corners) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    if let Ok(pf) = PathFile::read(paths, corners) {
        let (p, c) = pf.write().expect("a model the reader built is writable");
        let back = PathFile::read(&p, &c).expect("written files read back");
        assert_eq!(back, pf);
    }
});
