//! Token statistics of G-code files: `cargo run --release -p gcz-gcode --example token_stats -- FILE...`
//!
//! Prints counts per token kind, a few sample lines holding `Other` tokens
//! (the tokenizer's "unknown" bucket), motions and layers.

use gcz_gcode::{lines, HeightTracker, MachineState, Parser, TokenKind};
use std::collections::BTreeMap;

fn main() {
    for path in std::env::args().skip(1) {
        let data = match std::fs::read(&path) {
            Ok(d) => d,
            Err(e) => {
                eprintln!("{path}: {e}");
                continue;
            }
        };
        let mut p = Parser::new();
        let mut st = MachineState::new();
        let mut lt = HeightTracker::new();
        let mut counts: BTreeMap<String, u64> = BTreeMap::new();
        let mut samples: Vec<String> = Vec::new();
        let (mut nlines, mut motions, mut layers) = (0u64, 0u64, 0u64);
        for l in lines(&data) {
            nlines += 1;
            let t = p.parse(l.text);
            for tok in t {
                *counts.entry(format!("{:?}", tok.kind)).or_default() += 1;
                if matches!(
                    tok.kind,
                    TokenKind::Other | TokenKind::Extended | TokenKind::StringArg
                ) && samples.len() < 8
                {
                    let s = String::from_utf8_lossy(l.text).into_owned();
                    if !samples.contains(&s) {
                        samples.push(s);
                    }
                }
            }
            if let Some(m) = st.apply(l.text, t) {
                motions += 1;
                layers += u64::from(lt.feed(&m).is_some());
            }
        }
        println!(
            "{path}: {nlines} lines, {motions} motions, {layers} layers, final {:?}",
            st.position()
        );
        println!("  {counts:?}");
        for s in samples {
            println!("  sample: {s}");
        }
    }
}
