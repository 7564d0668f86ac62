//! Large inputs, to catch superlinear behaviour: `cargo run --release -p gcz-traverse --example stress`.
use gcz_traverse::{by_name, generate, metrics, validate, ALGORITHMS};
use std::time::Instant;

fn main() {
    let cases = [
        ("tree 20000", generate::random_connected(20000, 0, 1)),
        (
            "sparse 20000 (+2000 edges)",
            generate::random_connected(20000, 2000, 2),
        ),
        (
            "dense-ish 3000 (+30000 edges)",
            generate::random_connected(3000, 30000, 3),
        ),
        ("grid 100", generate::grid(100)),
    ];
    for (name, g) in &cases {
        for alg in ALGORITHMS {
            let t = Instant::now();
            let p = by_name(alg).unwrap().plan_report(g, None).unwrap();
            let dt = t.elapsed();
            validate(g, &p.walk).unwrap();
            let m = metrics(g, &p.walk);
            println!(
                "{name:30} {alg:20} {:9.2} ms  u-turns {:6} forced {:6} travels {}",
                dt.as_secs_f64() * 1e3,
                m.u_turns,
                p.forced_u_turns,
                m.fast_travels
            );
        }
    }
}
