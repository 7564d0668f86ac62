//! End-to-end tests of `gcz render`: the SVG of a layer and the HTML page
//! of every layer parse as XML and carry the title, axes, scale bar,
//! legend and start/end markers; two layers of one plan share one frame.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

fn gcz() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gcz"))
}

/// Two 10 mm cubes 10 mm apart (x 0..10 and 20..30) as a binary STL: two
/// islands on every layer, so each layer has a fast travel.
fn two_cubes(dir: &Path) -> PathBuf {
    let mut tris: Vec<[[f32; 3]; 3]> = Vec::new();
    for ox in [0.0f32, 20.0] {
        let c = |x: f32, y: f32, z: f32| [ox + x * 10.0, y * 10.0, z * 10.0];
        for (a, b, cc, d) in [
            (c(0., 0., 0.), c(0., 1., 0.), c(1., 1., 0.), c(1., 0., 0.)),
            (c(0., 0., 1.), c(1., 0., 1.), c(1., 1., 1.), c(0., 1., 1.)),
            (c(0., 0., 0.), c(1., 0., 0.), c(1., 0., 1.), c(0., 0., 1.)),
            (c(1., 0., 0.), c(1., 1., 0.), c(1., 1., 1.), c(1., 0., 1.)),
            (c(1., 1., 0.), c(0., 1., 0.), c(0., 1., 1.), c(1., 1., 1.)),
            (c(0., 1., 0.), c(0., 0., 0.), c(0., 0., 1.), c(0., 1., 1.)),
        ] {
            tris.push([a, b, cc]);
            tris.push([a, cc, d]);
        }
    }
    let b = common::binary_stl(&tris);
    let p = dir.join("two_cubes.stl");
    std::fs::write(&p, b).unwrap();
    p
}

/// Plans the two cubes (random cells, 1 mm layers: 10 layers) into DIR/plan.
/// Plans the two cubes (a closed part by default; `extra` adds options).
fn plan_with(dir: &Path, extra: &[&str]) -> PathBuf {
    let out = dir.join("plan");
    let st = gcz()
        .args(["plan", "--cells", "random:40", "--layer-height", "1"])
        .args(extra)
        .arg("-o")
        .arg(&out)
        .arg("--stl")
        .arg(two_cubes(dir))
        .output()
        .unwrap();
    common::assert_ok(&st);
    out
}

fn plan(dir: &Path) -> PathBuf {
    plan_with(dir, &[])
}

fn render(args: &[&str], dir: &Path) -> (Option<i32>, String, String) {
    let st = gcz().arg("render").arg(dir).args(args).output().unwrap();
    (
        st.status.code(),
        String::from_utf8_lossy(&st.stdout).into_owned(),
        String::from_utf8_lossy(&st.stderr).into_owned(),
    )
}

fn by_id<'a, 'i>(doc: &'a roxmltree::Document<'i>, id: &str) -> roxmltree::Node<'a, 'i> {
    doc.descendants()
        .find(|n| n.attribute("id") == Some(id))
        .unwrap_or_else(|| panic!("no element with id {id}"))
}

fn text_of(n: roxmltree::Node) -> String {
    n.descendants()
        .filter(|d| d.is_text())
        .filter_map(|d| d.text())
        .filter(|t| !t.trim().is_empty())
        .collect::<Vec<_>>()
        .join("|")
}

/// The metrics.json numbers of layer `k` (0-based).
fn layer_metrics(plan: &Path, k: usize) -> serde_json::Value {
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(plan.join("metrics.json")).unwrap()).unwrap();
    m["layers"][k]["metrics"].clone()
}

#[test]
fn a_layer_svg_has_title_axes_scale_bar_legend_and_markers() {
    let dir = tempfile::tempdir().unwrap();
    // the bare lattice: the thesis's one travel between the two islands
    // (a closed part's skin layers add the skin's own travels)
    let out = plan_with(dir.path(), &["--lattice"]);
    let (code, svg3, err) = render(&["--layer", "3"], &out);
    assert_eq!(code, Some(0), "{err}");
    let (code, svg9, _) = render(&["--layer", "9"], &out);
    assert_eq!(code, Some(0));
    let a = roxmltree::Document::parse(&svg3).expect("layer 3 is XML");
    let b = roxmltree::Document::parse(&svg9).expect("layer 9 is XML");
    let (ra, rb) = (a.root_element(), b.root_element());
    assert_eq!(ra.tag_name().name(), "svg");
    // one frame for the whole print
    assert_eq!(ra.attribute("viewBox"), rb.attribute("viewBox"));
    assert_eq!(ra.attribute("width"), rb.attribute("width"));
    // an opaque background over the whole page
    let bg = by_id(&a, "background");
    assert_eq!(bg.attribute("fill"), Some("#ffffff"));
    let vb: Vec<&str> = ra.attribute("viewBox").unwrap().split(' ').collect();
    assert_eq!(bg.attribute("width"), Some(vb[2]));
    assert_eq!(bg.attribute("height"), Some(vb[3]));
    // the visible title: file, layer, Z, algorithm, the counts, which are
    // metrics.json's for that layer
    let title = text_of(by_id(&a, "title"));
    assert!(title.contains("plan: layer 3 of 10, Z = 3"), "{title}");
    assert!(title.contains("algorithm: proposed"), "{title}");
    let m = layer_metrics(&out, 2);
    for (label, key) in [
        ("nodes", "nodes"),
        ("edges", "edges"),
        ("travels", "fast_travels"),
        ("U-turns", "u_turns"),
    ] {
        let want = format!("{label}: {}", m[key]);
        assert!(title.contains(&want), "{want} not in {title}");
    }
    assert!(title.contains("travels: 1"), "two islands: {title}");
    // axes in mm, a scale bar, the legend with the colour ramp
    let axes = text_of(by_id(&a, "axes"));
    assert!(axes.contains("X (mm)") && axes.contains("Y (mm)"), "{axes}");
    for tick in ["0", "10", "20", "30"] {
        assert!(axes.split('|').any(|t| t == tick), "tick {tick}: {axes}");
    }
    let bar = text_of(by_id(&a, "scale-bar"));
    assert!(bar.ends_with(" mm"), "{bar}");
    let legend = by_id(&a, "legend");
    let lt = text_of(legend);
    for w in [
        "path order",
        "first",
        "last",
        "cell wall",
        "fast travel",
        "U-turn",
        "start",
        "end",
    ] {
        assert!(lt.contains(w), "{w} not in the legend: {lt}");
    }
    assert_eq!(
        by_id(&a, "legend-ramp").attribute("fill"),
        Some("url(#ramp)")
    );
    // start and end marked; walls, passes and the dashed travel drawn
    by_id(&a, "start");
    by_id(&a, "end");
    let walls = by_id(&a, "walls")
        .children()
        .filter(|n| n.is_element())
        .count();
    assert_eq!(walls as u64, m["edges"].as_u64().unwrap());
    let passes = by_id(&a, "passes")
        .children()
        .filter(|n| n.is_element())
        .count();
    assert_eq!(passes, 2 * walls, "each wall printed twice");
    let travels = by_id(&a, "travels");
    assert!(travels.attribute("stroke-dasharray").is_some());
    assert_eq!(travels.children().filter(|n| n.is_element()).count(), 1);
    // the pictures of two layers differ (random cells change with z)
    assert_ne!(text_of(by_id(&a, "title")), text_of(by_id(&b, "title")));
}

#[test]
fn the_bed_frames_the_picture_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = plan(dir.path());
    let (_, part, _) = render(&[], &out);
    let (code, bed, err) = render(&["--bed"], &out);
    assert_eq!(code, Some(0), "{err}");
    let a = roxmltree::Document::parse(&part).unwrap();
    let b = roxmltree::Document::parse(&bed).unwrap();
    assert!(a.descendants().all(|n| n.attribute("id") != Some("bed")));
    assert!(text_of(by_id(&b, "bed")).contains("bed 220 x 220 mm"));
    // with the bed, the axes read the printer's coordinates: 0 to 200 in
    // steps of 50 on the 220 mm bed
    let axes = text_of(by_id(&b, "axes"));
    let ticks: Vec<&str> = axes.split('|').collect();
    assert_eq!(&ticks[..5], ["0", "50", "100", "150", "200"], "{axes}");
    // a plan without metrics.json has no bed to draw
    let bare = dir.path().join("bare");
    std::fs::create_dir(&bare).unwrap();
    for f in ["paths.txt", "corners.txt"] {
        std::fs::copy(out.join(f), bare.join(f)).unwrap();
    }
    let (code, _, err) = render(&["--bed"], &bare);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("metrics.json"), "{err}");
    // and its title says the algorithm is unknown
    let (code, svg, _) = render(&[], &bare);
    assert_eq!(code, Some(0));
    assert!(svg.contains("algorithm: unknown"));
}

#[test]
fn the_html_page_has_every_layer_in_one_frame_and_no_network() {
    let dir = tempfile::tempdir().unwrap();
    let out = plan(dir.path());
    let html_path = dir.path().join("plan.html");
    let st = gcz()
        .arg("render")
        .arg(&out)
        .args(["--all", "-o"])
        .arg(&html_path)
        .output()
        .unwrap();
    common::assert_ok(&st);
    let html = std::fs::read_to_string(&html_path).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    let doc = roxmltree::Document::parse_with_options(
        &html,
        roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        },
    )
    .expect("the page is well-formed XML");
    // the page's frame is the single layers' frame
    let (_, svg, _) = render(&["--layer", "5"], &out);
    let one = roxmltree::Document::parse(&svg).unwrap();
    let page_svg = doc
        .descendants()
        .find(|n| n.tag_name().name() == "svg")
        .unwrap();
    assert_eq!(
        page_svg.attribute("viewBox"),
        one.root_element().attribute("viewBox")
    );
    for id in [
        "background",
        "axes",
        "scale-bar",
        "legend",
        "legend-ramp",
        "t1",
        "t2",
        "layer",
    ] {
        by_id(&doc, id);
    }
    let slider = by_id(&doc, "slider");
    assert_eq!(slider.attribute("type"), Some("range"));
    assert_eq!(slider.attribute("max"), Some("9"));
    // the embedded plan: every layer, with its title as the SVG has it
    let data: serde_json::Value =
        serde_json::from_str(by_id(&doc, "plan").text().unwrap()).unwrap();
    let layers = data["layers"].as_array().unwrap();
    assert_eq!(layers.len(), 10);
    assert_eq!(data["total"], 10);
    let t = text_of(by_id(&one, "title"));
    assert_eq!(
        format!(
            "{}|{}",
            layers[4]["t"][0].as_str().unwrap(),
            layers[4]["t"][1].as_str().unwrap()
        ),
        t
    );
    // the script is there, and nothing is fetched
    let script = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "script")
        .find(|n| n.attribute("type").is_none())
        .expect("the drawing script");
    assert!(text_of(script).contains("function draw"));
    for bad in [
        "src=",
        "<link",
        "http://",
        "https://",
        "fetch(",
        "XMLHttpRequest",
    ] {
        let n = html.matches(bad).count();
        // the one http:// is the SVG namespace name
        let allowed = usize::from(bad == "http://");
        assert_eq!(n, allowed, "{bad} appears {n} times");
    }
}

#[test]
fn bad_render_input_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = plan(dir.path());
    for args in [
        vec!["--layer", "0"],
        vec!["--layer", "11"],
        vec!["--all", "--layer", "2"],
    ] {
        let (code, _, err) = render(&args, &out);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(!err.is_empty());
    }
    let (code, _, err) = render(&["--layer", "11"], &out);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("layer 11 does not exist (the print has 10 layers)"),
        "{err}"
    );
}

#[test]
fn a_solid_layer_says_its_skin_lines_are_not_drawn() {
    // the default plan is a closed part: layers 1-3 and 8-10 of the two
    // 10-layer cubes are solid (metrics.json's "skin": "full")
    let dir = tempfile::tempdir().unwrap();
    let out = plan(dir.path());
    let title = |layer: &str| {
        let (code, svg, err) = render(&["--layer", layer], &out);
        assert_eq!(code, Some(0), "{err}");
        let doc = roxmltree::Document::parse(&svg).expect("XML");
        text_of(by_id(&doc, "title"))
    };
    let note = "solid layer: its skin lines are in plan.gcode, not drawn";
    for l in ["1", "3", "8", "10"] {
        assert!(title(l).contains(note), "layer {l}: {}", title(l));
    }
    for l in ["4", "7"] {
        assert!(!title(l).contains("skin"), "layer {l}: {}", title(l));
    }
    // the bare lattice has no skin and no note
    let lat = tempfile::tempdir().unwrap();
    let out = plan_with(lat.path(), &["--lattice"]);
    let (_, svg, _) = render(&["--layer", "1"], &out);
    assert!(!svg.contains(note));
}
