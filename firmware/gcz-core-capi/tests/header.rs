//! include/gcz_core.h is what cbindgen makes of src/lib.rs (with
//! cbindgen.toml). Host only:
//! `GCZ_BLESS=1 cargo test --target x86_64-unknown-linux-gnu -p gcz-core-capi --test header`
//! rewrites it.

use std::path::PathBuf;

#[test]
fn header_is_up_to_date() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen failed")
        .write(&mut out);
    let path = dir.join("include/gcz_core.h");
    if std::env::var_os("GCZ_BLESS").is_some() {
        std::fs::write(&path, &out).unwrap();
    }
    let have = std::fs::read(&path).unwrap_or_default();
    assert!(
        have == out,
        "include/gcz_core.h is stale; run GCZ_BLESS=1 cargo test --target x86_64-unknown-linux-gnu -p gcz-core-capi --test header"
    );
}
