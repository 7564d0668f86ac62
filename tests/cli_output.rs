//! How the binary writes its outputs: atomically for regular files (with
//! ordinary permissions), in place for devices and FIFOs (renaming over them
//! would replace the device node: `-o /dev/null` must keep /dev/null).

use std::path::Path;
use std::process::Command;

mod common;
use common::{assert_ok, GCZ};

fn sample() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/prusa_hexnut_relE.gcode")
}

/// `gcz encode SAMPLE -o TO`.
fn encode_sample(to: &Path) -> Command {
    let mut c = Command::new(GCZ);
    c.arg("encode").arg(sample()).arg("-o").arg(to);
    c
}

#[cfg(unix)]
#[test]
fn output_to_a_fifo_writes_into_it_and_keeps_it() {
    use std::io::Read;
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let ok = Command::new("mkfifo").arg(&fifo).status();
    if !matches!(ok, Ok(s) if s.success()) {
        eprintln!("skipping: mkfifo is not available");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut v = Vec::new();
            std::fs::File::open(&fifo)
                .unwrap()
                .read_to_end(&mut v)
                .unwrap();
            v
        })
    };
    let out = encode_sample(&fifo).output().unwrap();
    assert_ok(&out);
    let got = reader.join().unwrap();
    assert!(got.starts_with(b"\x89GCZ"), "the .gcz went into the FIFO");
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
}

#[cfg(unix)]
#[test]
fn new_output_files_get_ordinary_permissions() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("out.gcz");
    let out = encode_sample(&dest).output().unwrap();
    assert_ok(&out);
    let mode = std::fs::metadata(&dest).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o644);
    // Like gzip, encode gives its output the mode of its input.
    let input = dir.path().join("private.gcode");
    std::fs::copy(sample(), &input).unwrap();
    std::fs::set_permissions(&input, std::fs::Permissions::from_mode(0o640)).unwrap();
    let out = Command::new(GCZ)
        .arg("encode")
        .arg(&input)
        .output()
        .unwrap();
    assert_ok(&out);
    let made = dir.path().join("private.gcode.gcz");
    let mode = std::fs::metadata(&made).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
}

#[test]
fn a_directory_is_not_an_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = encode_sample(dir.path()).arg("-f").output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("directory"));
}
