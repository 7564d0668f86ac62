//! The whole print as one self-contained HTML page: the page of
//! [`crate::svg`] (frame, axes, scale bar, legend, the same for every
//! layer) with a layer slider; the layers' nodes (in page pixels) and
//! paths are embedded as JSON, and a small script draws the chosen layer
//! the way [`crate::svg::render_layer_with`] does. Nothing is loaded from
//! the network. `#layer=N` in the address opens layer N. The page is
//! well-formed XML as well as HTML (void elements closed, the script in a
//! CDATA section), so XML tools can check it.
//!
//! Size: the embedded layers are bounded by [`HTML_LAYER_BUDGET`]; a
//! larger print shows every k-th layer (always the first and the last),
//! and the page and [`HtmlPage::note`] say so. Layers that repeat the one
//! before (2.5D runs) are stored once.

use crate::svg::{counts, esc, page_start, title_lines, Layout, RenderOptions, PASS_OFFSET};
use crate::PlanError;
use gcz_paths::{PathFile, Step};
use std::fmt::Write;

/// Most bytes of layer data a page embeds (16 MiB): a browser opens such a
/// page in about a second.
pub const HTML_LAYER_BUDGET: usize = 16 << 20;

/// A rendered page.
#[derive(Clone, Debug)]
pub struct HtmlPage {
    pub html: String,
    /// Layers the page shows, of the print's.
    pub shown: usize,
    pub total: usize,
    /// Every `step`-th layer is shown (1: all).
    pub step: usize,
    /// What the page says about the layers left out (None when all shown).
    pub note: Option<String>,
}

/// One layer's JSON entry (without its index and title), or a reference
/// to an earlier entry with the same geometry.
fn layer_data(l: &Layout, g: &gcz_paths::Geometry) -> String {
    let mut s = String::from("\"n\":[");
    for (i, p) in g.nodes.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        match p {
            Some(p) => {
                let q = l.px([p.x.value(), p.y.value()]);
                let _ = write!(s, "{:.1},{:.1}", q[0], q[1]);
            }
            None => s.push_str("null,null"),
        }
    }
    s.push_str("],\"p\":[");
    for (i, st) in g.path.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        match st {
            Step::Node(n) => {
                let _ = write!(s, "{n}");
            }
            Step::Travel => s.push_str("-1"),
        }
    }
    s.push(']');
    s
}

/// A JSON string, safe inside a `<script>` element of HTML and as XML
/// text (the page is well-formed XML too).
fn json_str(s: &str) -> String {
    serde_json::to_string(s)
        .unwrap_or_else(|_| "\"\"".into())
        .replace('<', "\\u003c")
        .replace('&', "\\u0026")
        .replace('>', "\\u003e")
}

/// Renders every layer of `pf` (or every k-th, see the module doc) as one
/// HTML page.
pub fn render_html(pf: &PathFile, opts: &RenderOptions) -> Result<HtmlPage, PlanError> {
    render_html_within(pf, opts, HTML_LAYER_BUDGET)
}

/// [`render_html`] with another budget for the layer data, bytes.
pub fn render_html_within(
    pf: &PathFile,
    opts: &RenderOptions,
    budget: usize,
) -> Result<HtmlPage, PlanError> {
    let budget = budget.max(1);
    if pf.layers.is_empty() {
        return Err(PlanError::Input("the print has no layers".into()));
    }
    let l = Layout::of(pf, opts);
    let total = pf.layers.len();
    // the data of each distinct geometry, to size the page
    let mut sizes = 0usize;
    let mut last: Option<*const gcz_paths::Geometry> = None;
    let mut data: Vec<Option<String>> = Vec::with_capacity(total);
    for layer in &pf.layers {
        let ptr = std::sync::Arc::as_ptr(&layer.geometry);
        if last == Some(ptr) {
            data.push(None);
        } else {
            let d = layer_data(&l, &layer.geometry);
            sizes += d.len();
            data.push(Some(d));
        }
        last = Some(ptr);
    }
    let step = sizes.div_ceil(budget).max(1);
    let keep: Vec<usize> = (0..total)
        .filter(|&i| i % step == 0 || i == total - 1)
        .collect();
    let mut json = String::from("{\"total\":");
    let _ = write!(json, "{total},\"offset\":{PASS_OFFSET},\"layers\":[");
    let mut prev_kept: Option<(usize, *const gcz_paths::Geometry)> = None;
    for (k, &i) in keep.iter().enumerate() {
        let layer = &pf.layers[i];
        let c = counts(&layer.geometry);
        let (t1, t2) = title_lines(opts, i, total, layer.z.text(), &c);
        if k > 0 {
            json.push(',');
        }
        let _ = write!(
            json,
            "{{\"i\":{i},\"z\":{},\"t\":[{},{}],",
            json_str(layer.z.text()),
            json_str(&t1),
            json_str(&t2)
        );
        let ptr = std::sync::Arc::as_ptr(&layer.geometry);
        match prev_kept {
            Some((pk, pp)) if pp == ptr => {
                let _ = write!(json, "\"same\":{pk}}}");
            }
            _ => {
                let d = match &data[i] {
                    Some(d) => d.clone(),
                    None => layer_data(&l, &layer.geometry),
                };
                json.push_str(&d);
                json.push('}');
                prev_kept = Some((k, ptr));
            }
        }
    }
    json.push_str("]}");
    let note = (step > 1).then(|| {
        format!(
            "showing every {} layer and the last ({} of {total}) to keep this page's layer data under {}; gcz render --layer N draws any layer as SVG",
            ordinal(step),
            keep.len(),
            if budget >= 1 << 20 {
                format!("{} MiB", budget >> 20)
            } else {
                format!("{budget} bytes")
            }
        )
    });
    let file = if opts.file.is_empty() {
        "plan"
    } else {
        &opts.file
    };
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n<title>gcz render: {}</title>",
        esc(file)
    );
    h.push_str(
        "<style>\nbody{margin:0;background:#fff;color:#222;font:14px 'DejaVu Sans',Arial,sans-serif}\n\
         #controls{padding:8px 12px;border-bottom:1px solid #ccc;display:flex;gap:10px;align-items:center;flex-wrap:wrap}\n\
         #slider{width:420px}\n#note{color:#a40}\nsvg{display:block;max-width:100%;height:auto}\n</style>\n</head>\n<body>\n",
    );
    let _ = writeln!(
        h,
        "<div id=\"controls\"><button id=\"prev\" title=\"previous layer (left arrow)\">&#9664;</button>\
         <input id=\"slider\" type=\"range\" min=\"0\" max=\"{}\" value=\"0\" aria-label=\"layer\"/>\
         <button id=\"next\" title=\"next layer (right arrow)\">&#9654;</button>\
         <span id=\"which\"></span><span id=\"cursor\"></span><span id=\"note\">{}</span></div>",
        keep.len() - 1,
        esc(note.as_deref().unwrap_or(""))
    );
    let mut svg = String::new();
    page_start(&l, opts, &mut svg);
    let _ = writeln!(
        svg,
        "<g id=\"title\"><text id=\"t1\" x=\"{:.1}\" y=\"24\" font-size=\"16\" font-weight=\"bold\"></text>\
         <text id=\"t2\" x=\"{:.1}\" y=\"44\" font-size=\"13\"></text></g>\n<g id=\"layer\"></g>\n</svg>",
        l.left, l.left
    );
    h.push_str(&svg);
    let _ = writeln!(
        h,
        "<script type=\"application/json\" id=\"plan\">{}</script>",
        json
    );
    let _ = writeln!(
        h,
        "<script>//<![CDATA[\nconst FRAME={{lo:[{},{}],hi:[{},{}],scale:{},left:{},top:{},w:{},h:{}}};\n{}//]]></script>\n</body>\n</html>",
        l.lo[0], l.lo[1], l.hi[0], l.hi[1], l.scale, l.left, l.top, l.plot_w, l.plot_h, SCRIPT
    );
    Ok(HtmlPage {
        html: h,
        shown: keep.len(),
        total,
        step,
        note,
    })
}

fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// The page's script: draws layer `k` of the embedded plan as
/// `svg::layer_parts` does (walls, passes right of travel coloured by
/// order, dashed travels, U-turn circles, start disc, end square).
const SCRIPT: &str = r##"const D = JSON.parse(document.getElementById('plan').textContent);
const slider = document.getElementById('slider');
const layerG = document.getElementById('layer');
const t1 = document.getElementById('t1'), t2 = document.getElementById('t2');
const which = document.getElementById('which'), cursor = document.getElementById('cursor');
const O = D.offset;
function f1(v) { return Math.round(v * 10) / 10; }
function line(p, q, extra) {
  return '<line x1="' + f1(p[0]) + '" y1="' + f1(p[1]) + '" x2="' + f1(q[0]) + '" y2="' + f1(q[1]) + '"' + (extra || '') + '/>';
}
function draw(k) {
  k = Math.max(0, Math.min(D.layers.length - 1, k));
  const entry = D.layers[k];
  let L = entry;
  while (L.same !== undefined) L = D.layers[L.same];
  const n = L.n, path = L.p;
  const pos = i => (2 * i + 1 < n.length && n[2 * i] !== null) ? [n[2 * i], n[2 * i + 1]] : null;
  const mv = [];
  let prev = -1, tr = false;
  for (const s of path) {
    if (s < 0) { tr = true; continue; }
    if (prev >= 0) mv.push([prev, s, tr]);
    tr = false; prev = s;
  }
  const key = (a, b) => Math.min(a, b) + ',' + Math.max(a, b);
  let walls = '', passes = '', travels = '', uturns = '';
  const seen = new Set(), first = new Map();
  const ext = mv.filter(m => !m[2]).length || 1;
  let k2 = 0;
  for (const [a, b, t] of mv) {
    const p = pos(a), q = pos(b);
    if (t) { if (p && q) travels += line(p, q); continue; }
    const kk = key(a, b);
    let side = 1;
    if (first.has(kk)) { side = first.get(kk) === a ? -1 : 1; } else { first.set(kk, a); }
    const hue = Math.round(240 * (1 - k2 / ext));
    k2++;
    if (!p || !q) continue;
    if (!seen.has(kk)) { seen.add(kk); walls += line(p, q); }
    const dx = q[0] - p[0], dy = q[1] - p[1];
    const len = Math.max(Math.hypot(dx, dy), 1e-9);
    const o = [-dy / len * O * side, dx / len * O * side];
    passes += line([p[0] + o[0], p[1] + o[1]], [q[0] + o[0], q[1] + o[1]], ' stroke="hsl(' + hue + ',90%,45%)"');
  }
  for (let i = 0; i + 1 < mv.length; i++) {
    const [a, b, s1] = mv[i], [b2, c, s2] = mv[i + 1];
    if (!s1 && !s2 && b === b2 && a === c) {
      const p = pos(b);
      if (p) uturns += '<circle cx="' + f1(p[0]) + '" cy="' + f1(p[1]) + '" r="6"/>';
    }
  }
  const nodes = path.filter(s => s >= 0).map(pos).filter(p => p);
  let marks = '';
  if (nodes.length) {
    const e = nodes[nodes.length - 1], s = nodes[0];
    marks += '<rect id="end" x="' + f1(e[0] - 8) + '" y="' + f1(e[1] - 8) + '" width="16" height="16" fill="#000" stroke="#fff" stroke-width="1"><title>end</title></rect>';
    marks += '<circle id="start" cx="' + f1(s[0]) + '" cy="' + f1(s[1]) + '" r="5" fill="#0b0" stroke="#000" stroke-width="1"><title>start</title></circle>';
  }
  layerG.innerHTML =
    '<g id="walls" stroke="#333" stroke-width="0.9" stroke-linecap="round">' + walls + '</g>' +
    '<g id="passes" stroke-width="1.6" stroke-linecap="butt">' + passes + '</g>' +
    '<g id="travels" stroke="#111" stroke-width="1.5" stroke-dasharray="5 3">' + travels + '</g>' +
    '<g id="u-turns" fill="none" stroke="#d0f" stroke-width="2">' + uturns + '</g>' + marks;
  layerG.setAttribute('data-layer', entry.i + 1);
  t1.textContent = entry.t[0];
  t2.textContent = entry.t[1];
  document.title = 'gcz render: ' + entry.t[0];
  which.textContent = 'layer ' + (entry.i + 1) + ' of ' + D.total + ', Z = ' + entry.z + ' mm';
  slider.value = k;
  if (history.replaceState) history.replaceState(null, '', '#layer=' + (entry.i + 1));
}
function fromHash() {
  const m = /layer=(\d+)/.exec(location.hash);
  if (!m) return 0;
  const want = parseInt(m[1], 10) - 1;
  let best = 0;
  D.layers.forEach((L, k) => { if (Math.abs(L.i - want) < Math.abs(D.layers[best].i - want)) best = k; });
  return best;
}
slider.addEventListener('input', () => draw(parseInt(slider.value, 10)));
document.getElementById('prev').addEventListener('click', () => draw(parseInt(slider.value, 10) - 1));
document.getElementById('next').addEventListener('click', () => draw(parseInt(slider.value, 10) + 1));
document.addEventListener('keydown', ev => {
  const k = parseInt(slider.value, 10);
  if (ev.key === 'ArrowLeft' || ev.key === 'ArrowDown') { draw(k - 1); ev.preventDefault(); }
  if (ev.key === 'ArrowRight' || ev.key === 'ArrowUp') { draw(k + 1); ev.preventDefault(); }
});
const svgEl = layerG.ownerSVGElement;
svgEl.addEventListener('mousemove', ev => {
  const r = svgEl.getBoundingClientRect();
  const vb = svgEl.viewBox.baseVal;
  const px = (ev.clientX - r.left) * vb.width / r.width, py = (ev.clientY - r.top) * vb.height / r.height;
  if (px < FRAME.left || py < FRAME.top || px > FRAME.left + FRAME.w || py > FRAME.top + FRAME.h) { cursor.textContent = ''; return; }
  const x = FRAME.lo[0] + (px - FRAME.left) / FRAME.scale, y = FRAME.hi[1] - (py - FRAME.top) / FRAME.scale;
  cursor.textContent = 'X ' + x.toFixed(2) + ' mm, Y ' + y.toFixed(2) + ' mm';
});
window.addEventListener('hashchange', () => draw(fromHash()));
draw(fromHash());
"##;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_page_embeds_every_layer_once_per_geometry() {
        // two layers, the second a 2.5D repeat of the first
        let pf = PathFile::read(b"0 1 2 0\n\n", b"0,0 10,0 5,5 1\n2\n").unwrap();
        let p = render_html(&pf, &RenderOptions::default()).unwrap();
        assert_eq!((p.shown, p.total, p.step), (2, 2, 1));
        assert!(p.note.is_none());
        assert!(p.html.contains("\"same\":0"), "{}", p.html);
        assert!(p.html.contains("layer 2 of 2, Z = 2 mm"));
        // nothing from the network: no external script, style or image
        assert!(!p.html.contains("src=") && !p.html.contains("<link"));
        // a smaller budget shows every k-th layer and the last, and says so
        let corners: String = (1..=10).map(|z| format!("0,0 {z},0 0,{z} {z}\n")).collect();
        let paths = "0 1 2 0\n".repeat(10);
        let pf = PathFile::read(paths.as_bytes(), corners.as_bytes()).unwrap();
        let all = render_html(&pf, &RenderOptions::default()).unwrap();
        assert_eq!((all.shown, all.step), (10, 1));
        let one = layer_data(
            &Layout::of(&pf, &RenderOptions::default()),
            &pf.layers[0].geometry,
        );
        let p = render_html_within(&pf, &RenderOptions::default(), 3 * one.len()).unwrap();
        assert_eq!(p.step, 4);
        assert_eq!(p.shown, 4); // layers 1, 5, 9 and the last, 10
        for i in [0, 4, 8, 9] {
            assert!(p.html.contains(&format!("{{\"i\":{i},")), "{i}");
        }
        assert!(!p.html.contains("{\"i\":1,"));
        let note = p.note.unwrap();
        assert!(
            note.starts_with("showing every 4th layer and the last (4 of 10)"),
            "{note}"
        );
        assert!(p.html.contains(&crate::svg::esc(&note)));
        assert_eq!(ordinal(3), "3rd");
        assert_eq!(ordinal(12), "12th");
        assert_eq!(ordinal(22), "22nd");
    }
}
