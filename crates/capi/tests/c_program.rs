//! Builds the static library, compiles tests/c/decode.c against it with the
//! system C compiler, and runs it on `.gcz` files made from testdata/:
//! the output must equal the original byte for byte (whole file, without a
//! seek callback, from a layer, from a line, and resumed from a position
//! saved in C). Skipped (with a message) when no C compiler is installed.

use std::path::{Path, PathBuf};
use std::process::Command;

use gcz_codec::{encode, EncodeOptions};
use gcz_stream::Decoder;

fn cc() -> Option<String> {
    let cands = [
        std::env::var("CC").ok(),
        Some("cc".into()),
        Some("gcc".into()),
    ];
    cands.into_iter().flatten().find(|c| {
        Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// `<target>/<profile>` of this test binary (`<target>/<profile>/deps/c_program-*`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

fn build_program(cc: &str, out: &Path) -> PathBuf {
    let profile = profile_dir();
    let target = profile.parent().unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "-p", "gcz-capi", "--lib"])
        .env("CARGO_TARGET_DIR", target);
    if profile.file_name().is_some_and(|n| n == "release") {
        cmd.arg("--release");
    }
    let st = cmd.status().unwrap();
    assert!(st.success(), "building libgcz.a failed");
    let lib = profile.join("libgcz.a");
    assert!(lib.is_file(), "{} missing", lib.display());
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let exe = out.join("decode");
    let o = Command::new(cc)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-I"])
        .arg(root.join("include"))
        .arg(root.join("../../tests/c/decode.c"))
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "C compile failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    exe
}

fn run(exe: &Path, args: &[&str]) -> (i32, Vec<u8>, String) {
    let o = Command::new(exe).args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        o.stdout,
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn c_program_decodes_testdata() {
    let Some(cc) = cc() else {
        eprintln!("no C compiler (cc/gcc); skipped");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let exe = build_program(&cc, dir.path());
    let td = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&td)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "gcode"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for src in files {
        let orig = std::fs::read(&src).unwrap();
        let gcz = encode(
            &orig,
            &EncodeOptions {
                block_size: 8 << 10,
                zstd_level: 3,
                ..Default::default()
            },
        )
        .unwrap();
        let z = dir.path().join("x.gcz");
        std::fs::write(&z, &gcz).unwrap();
        let zs = z.to_str().unwrap();
        let name = src.display();
        for args in [vec![zs], vec![zs, "--no-seek"], vec![zs, "--resume", "777"]] {
            let (code, out, err) = run(&exe, &args);
            assert_eq!(code, 0, "{name} {args:?}: {err}");
            assert!(out == orig, "{name} {args:?}: output differs");
        }
        // From a layer and a line: the same bytes as the Rust decoder gives.
        let mut d = Decoder::open_seekable(std::io::Cursor::new(&gcz)).unwrap();
        let layers = d.layer_count().unwrap();
        for layer in [1, layers / 2, layers - 1] {
            d.seek_to_layer(layer).unwrap();
            let at = d.position().unwrap().offset as usize;
            let (code, out, err) = run(&exe, &[zs, "--from-layer", &layer.to_string()]);
            assert_eq!(code, 0, "{err}");
            assert!(out == orig[at..], "{name}: from layer {layer}");
        }
        let (code, out, _) = run(&exe, &[zs, "--from-line", "100"]);
        let at = orig
            .iter()
            .enumerate()
            .filter(|(_, c)| **c == b'\n')
            .nth(99)
            .unwrap()
            .0
            + 1;
        assert_eq!(code, 0);
        assert!(out == orig[at..]);
        // Errors come back as messages naming the place, exit 2.
        let (code, _, err) = run(&exe, &[zs, "--from-layer", "99999"]);
        assert_eq!(code, 2);
        assert!(err.contains("cannot seek to layer 99999"), "{err}");
        let mut bad = gcz.clone();
        let mid = bad.len() / 2;
        bad[mid] ^= 0x10;
        std::fs::write(&z, &bad).unwrap();
        let (code, out, err) = run(&exe, &[zs]);
        assert_eq!(code, 2);
        assert!(err.contains("block ") && err.contains("(at byte "), "{err}");
        assert!(orig.starts_with(&out) && out.len() < orig.len());
        std::fs::write(&z, b"not a gcz file at all, just text\n").unwrap();
        let (code, _, err) = run(&exe, &[zs]);
        assert_eq!(code, 2);
        assert!(err.contains("not a .gcz file"), "{err}");
    }
}
