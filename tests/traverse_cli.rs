//! End-to-end tests of `gcz plan-graph`.

use std::io::Write;
use std::process::{Command, Stdio};

fn gcz(args: &[&str], stdin: &[u8]) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gcz"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    c.stdin.take().unwrap().write_all(stdin).unwrap();
    let o = c.wait_with_output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A 2 x 1 grid of unit squares (6 nodes, 7 edges), written by hand.
const TWO_SQUARES: &str = r#"{"nodes":[
 {"id":0,"x":0,"y":0},{"id":1,"x":1,"y":0},{"id":2,"x":2,"y":0},
 {"id":3,"x":0,"y":1},{"id":4,"x":1,"y":1},{"id":5,"x":2,"y":1}],
 "edges":[[0,1],[1,2],[3,4],[4,5],[0,3],[1,4],[2,5]]}"#;

#[test]
fn prints_a_closed_walk_and_metrics() {
    let (code, out, err) = gcz(
        &["plan-graph", "-", "--algorithm", "modified-hierholzer"],
        TWO_SQUARES.as_bytes(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        out.starts_with("modified-hierholzer: 6 nodes, 7 edges, 1 component\n"),
        "{out}"
    );
    let walk = out.lines().find(|l| l.starts_with("walk 1: ")).unwrap();
    let ids: Vec<u32> = walk["walk 1: ".len()..]
        .split('-')
        .map(|s| s.parse().unwrap())
        .collect();
    assert_eq!(ids.len(), 15); // 14 traversals
    assert_eq!(ids.first(), ids.last());
    assert!(out.contains("fast travels 0, u-turns 0"), "{out}");
}

#[test]
fn json_output_and_start_point() {
    let (code, out, err) = gcz(
        &["plan-graph", "-", "--json", "--start", "2.1,0.9"],
        TWO_SQUARES.as_bytes(),
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["algorithm"], "proposed");
    assert_eq!(v["walks"][0][0], 5); // nearest to (2.1, 0.9)
    assert_eq!(v["metrics"]["u_turns"], 0);
    assert_eq!(v["metrics"]["edges_doubled"], 7);
}

#[test]
fn every_algorithm_with_all() {
    let (code, out, err) = gcz(
        &["plan-graph", "-", "--all", "--json"],
        TWO_SQUARES.as_bytes(),
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 7);
}

#[test]
fn bad_input_is_exit_2_with_the_place() {
    let (code, _, err) = gcz(&["plan-graph", "-"], b"{\"nodes\":[],\n\"edges\":[[0,1]]}");
    assert_eq!(code, 2);
    assert!(err.contains("edge 0: node id 0 is not defined"), "{err}");
    let (code, _, err) = gcz(&["plan-graph", "-"], b"{\"nodes\":[\n{\"id\":1}]}");
    assert_eq!(code, 2);
    assert!(err.contains("line 2"), "{err}");
    let (code, _, err) = gcz(
        &["plan-graph", "-", "--algorithm", "nope"],
        TWO_SQUARES.as_bytes(),
    );
    assert_eq!(code, 2);
    assert!(err.contains("unknown algorithm"), "{err}");
}
