//! Tests of the columnar model.

use super::*;
use proptest::prelude::*;

/// Round trip through both models.
fn rt(data: &[u8]) {
    for v2 in [false, true] {
        let s = encode_with(data, v2).expect("encodes");
        let streams: Vec<(u8, Vec<u8>)> = s.into_iter().map(|s| (s.id, s.data)).collect();
        let mut out = Vec::new();
        decode(
            &streams,
            v2,
            data.len(),
            Place::Block { n: 0, offset: 0 },
            &Limits::DEFAULT,
            &mut out,
        )
        .unwrap();
        assert_eq!(String::from_utf8_lossy(&out), String::from_utf8_lossy(data));
        assert!(out == data);
        // A block of one model is refused as the other when it uses a
        // model-2-only stream.
        if v2 && streams.iter().any(|s| s.0 == S_NUMBERS) {
            let mut o = Vec::new();
            let p = Place::Block { n: 0, offset: 0 };
            assert!(decode(&streams, false, data.len(), p, &Limits::DEFAULT, &mut o).is_err());
        }
    }
}

/// Size of stream `id` of `data` encoded as model 1 (0 if absent).
fn stream_len(data: &[u8], id: u8) -> usize {
    encode_with(data, false)
        .unwrap()
        .iter()
        .find(|s| s.id == id)
        .map_or(0, |s| s.data.len())
}

/// The number writer before it was made one copy per number.
fn write_num_ref(out: &mut Vec<u8>, v: i64, f: NumFmt) {
    if v < 0 {
        out.push(b'-');
    }
    let a = v.unsigned_abs();
    let p = POW10[f.decimals as usize];
    let ip = a / p;
    let mut fp = a % p;
    let mut nd = f.decimals as usize;
    if !f.fixed {
        while nd > 0 && fp.is_multiple_of(10) {
            fp /= 10;
            nd -= 1;
        }
    }
    if ip != 0 || nd == 0 || !f.omit_zero {
        write_u64(out, ip);
    }
    if nd > 0 {
        out.push(b'.');
        let mut buf = [b'0'; 20];
        let mut x = fp;
        for k in (0..nd).rev() {
            buf[k] = b'0' + (x % 10) as u8;
            x /= 10;
        }
        out.extend_from_slice(&buf[..nd]);
    }
}

#[test]
fn residuals_keep_every_i64() {
    let vals = [
        0,
        -1,
        i64::from(i32::MAX),
        i64::from(i32::MIN),
        i64::from(i32::MIN) + 1,
        i64::from(i32::MAX) + 1,
        i64::MIN,
        i64::MAX,
        7,
        i64::from(i32::MIN),
    ];
    let mut r = Residuals::default();
    for &v in &vals {
        r.push(v);
    }
    assert_eq!(r.len(), vals.len());
    assert_eq!(r.big.len(), 5);
    for (i, &v) in vals.iter().enumerate() {
        assert_eq!(r.get(i), v, "index {i}");
    }
    assert_eq!(r.run(3, 4), vals[3..7].to_vec());
}

#[test]
fn write_num_edges() {
    for v in [
        0,
        1,
        -1,
        9,
        10,
        99,
        100,
        i64::MAX,
        i64::MIN,
        i64::MIN + 1,
        10i64.pow(18),
        -(10i64.pow(18)),
    ] {
        for decimals in 0..=MAX_DECIMALS {
            for (fixed, omit_zero) in [(false, false), (true, false), (false, true), (true, true)] {
                let f = NumFmt {
                    decimals,
                    fixed,
                    omit_zero,
                };
                let (mut a, mut b) = (b"x".to_vec(), b"x".to_vec());
                write_num(&mut a, v, f);
                write_num_ref(&mut b, v, f);
                assert_eq!(a, b, "{v} {f:?}");
            }
        }
    }
}

#[test]
fn round_i64_edges() {
    for x in [
        0.0,
        -0.0,
        0.5,
        -0.5,
        1.5,
        -1.5,
        2.5,
        0.49999999999999994,
        -0.49999999999999994,
        4_503_599_627_370_495.5,
        4_503_599_627_370_496.0,
        9.3e18,
        -9.3e18,
        1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        f64::MIN_POSITIVE,
        123456.5,
        -123456.5,
    ] {
        assert_eq!(round_i64(x), x.round() as i64, "{x}");
    }
}

#[test]
fn formats() {
    let f = |d, fixed, omit_zero, v| {
        let mut o = Vec::new();
        write_num(
            &mut o,
            v,
            NumFmt {
                decimals: d,
                fixed,
                omit_zero,
            },
        );
        String::from_utf8(o).unwrap()
    };
    assert_eq!(f(3, false, false, 10500), "10.5");
    assert_eq!(f(3, true, false, 10500), "10.500");
    assert_eq!(f(5, false, true, 3124), ".03124");
    assert_eq!(f(5, false, true, -3124), "-.03124");
    assert_eq!(f(3, false, true, 0), "0");
    assert_eq!(f(0, false, false, -7), "-7");
    assert_eq!(f(2, true, true, 5), ".05");
    assert_eq!(f(3, false, false, 2000), "2");
}

#[test]
fn lines_roundtrip() {
    rt(b"");
    rt(b"G1 X10.5 Y20 E.0312\nG1 X10 Y20.25 E.0624 ; c\r\nG92 E0\nG1 E-.8 F2100\n");
    rt(b"N1 G1 X1*33\nN2 G1 X2*99\nM117 Hello world\n;LAYER:3\n(paren) G0 X+1 X01 X-0\n");
    rt(b"G91\nG1 X1 Y-1\nG90\nM83\nG1 E1\nM82\nG1 X0.500 Y.5 E1.20000\nT1\nSET_VELOCITY_LIMIT VELOCITY=20\n");
    rt(b"G92 E0\n;TYPE:Perimeter\nG1 X1 Y1 E.5\nG1 X2 Y2 E.6\n; FEATURE: Infill\nG1 X3 E1\nG1 Y3 E1.5\n;TYPE:Perimeter\nG1 X1 Y1 E2\n");
    rt(b"\0\xff\r\rX\n\n  \t\nG1 X99999999999999999999999.5\ng1 x1 y2\nG1 X1 ");
}

#[test]
fn y_slope_prediction() {
    // 45-degree zigzag infill: Y follows from X and the move before last.
    let mut s = String::from("G90\nG1 X0 Y0\n");
    let (mut x, mut y) = (0i64, 0i64);
    for i in 0..400 {
        let l = 20_000 + (i * 7919) % 13_000;
        if i % 2 == 0 {
            x += l;
            y += l;
        } else {
            x -= 500 + (i % 3) * 7;
            y -= 500 + (i % 3) * 7 - 1000;
        }
        s.push_str(&format!(
            "G1 X{}.{:03} Y{}.{:03} E.5\n",
            x / 1000,
            x % 1000,
            y / 1000,
            y % 1000
        ));
    }
    let st = encode_with(s.as_bytes(), false).unwrap();
    let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
    let yf = f.chunks_exact(3).find(|c| c[0] == b'Y').unwrap();
    assert_eq!(yf[2] >> VARIANT_SHIFT, 1, "slope predictors chosen");
    rt(s.as_bytes());
    // The flag is refused on other letters.
    let mut streams: Vec<(u8, Vec<u8>)> = st.into_iter().map(|s| (s.id, s.data)).collect();
    let fs = streams.iter_mut().find(|s| s.0 == S_FORMATS).unwrap();
    let xi = fs.1.chunks_exact(3).position(|c| c[0] == b'E').unwrap();
    fs.1[xi * 3 + 2] |= 1 << VARIANT_SHIFT;
    let mut out = Vec::new();
    let p = Place::Block { n: 0, offset: 0 };
    assert!(decode(&streams, false, s.len(), p, &Limits::DEFAULT, &mut out).is_err());
}

#[test]
fn x_move_prediction() {
    // Back-and-forth infill lines of growing length: each X move is
    // minus the one before last, plus 0 or 13.
    let mut s = String::from("G90\nG1 X0 Y0\n");
    let (mut x, mut y, mut len) = (0i64, 0i64, 20_000i64);
    for i in 0..400i64 {
        if i % 2 == 0 {
            len = -len + if len > 0 { -13 } else { 13 };
            x += len;
        } else {
            x += 500;
            y += 400 + (i * 7919) % 101;
        }
        s.push_str(&format!("G1 X{x} Y{y} E1\n"));
    }
    let st = encode_with(s.as_bytes(), false).unwrap();
    let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
    let xf = f.chunks_exact(3).find(|c| c[0] == b'X').unwrap();
    assert_eq!(xf[2] >> VARIANT_SHIFT, 1, "X move predictors chosen");
    let x = &st
        .iter()
        .find(|s| s.id == S_LETTER0 + LX as u8)
        .unwrap()
        .data;
    // Unpredicted: ~2.5 bytes per value (1000 bytes).
    assert!(x.len() < 700, "X residuals: {x:?}");
    rt(s.as_bytes());
}

#[test]
fn e_follows_width_comments() {
    // E per mm proportional to width - height * (1 - pi/4): after the
    // first line, every E residual is (about) zero.
    let mut s = String::from("G90\nM83\n;TYPE:Perimeter\n;HEIGHT:0.2\nG1 X0 Y0\n");
    let mut x = 0;
    for i in 0..200 {
        let w = 0.4 + f64::from(i % 7) * 0.03;
        x += 10;
        let e = 10.0 * (w - 0.2 * AREA_K) * 0.1;
        s.push_str(&format!(";WIDTH:{w}\nG1 X{x} E{e:.5}\n"));
    }
    rt(s.as_bytes());
    let st = encode_with(s.as_bytes(), false).unwrap();
    let e = &st
        .iter()
        .find(|s| s.id == S_LETTER0 + LE as u8)
        .unwrap()
        .data;
    // The first value (3 varint bytes) is not predicted.
    assert_eq!(e.len(), 200 + 2);
    assert!(
        e[3..].iter().all(|&b| b <= 2),
        "E residuals not predicted: {e:?}"
    );
}

#[test]
fn damaged_streams_are_errors() {
    let data = b"G1 X10.5 Y20 E.0312\nG1 X10 Y20.25 E.0624 ; c\n";
    let mut s = encode(data).unwrap();
    s.extend(encode_with(data, false).unwrap());
    let p = Place::Block { n: 0, offset: 0 };
    for i in 0..s.len() {
        for cut in [0usize, 1] {
            let mut streams: Vec<(u8, Vec<u8>)> =
                s.iter().map(|s| (s.id, s.data.clone())).collect();
            let l = streams[i].1.len();
            streams[i].1.truncate(l.saturating_sub(1 + cut));
            let mut out = Vec::new();
            let _ = decode(&streams, true, data.len(), p, &Limits::DEFAULT, &mut out);
            let _ = decode(&streams, false, data.len(), p, &Limits::DEFAULT, &mut out);
        }
    }
}

/// A thumbnail block as slicers write it: `; thumbnail begin`, the
/// base64 of `img` in lines of `width` characters after `prefix`, the
/// end marker, each line ended by `nl`.
fn thumb_text(img: &[u8], width: usize, prefix: &str, nl: &str) -> String {
    use base64::Engine as _;
    let b64 = base64::engine::general_purpose::STANDARD.encode(img);
    let mut s = format!("G1 X1 Y2 E3{nl}; thumbnail begin 16x16 {}{nl}", b64.len());
    for c in b64.as_bytes().chunks(width) {
        s.push_str(prefix);
        s.push_str(std::str::from_utf8(c).unwrap());
        s.push_str(nl);
    }
    s.push_str(&format!("; thumbnail end{nl}G1 X2 Y3 E4{nl}"));
    s
}

/// The thumbnails stream of model 2 for `data` (empty if absent).
fn thumbs_of(data: &[u8]) -> Vec<u8> {
    encode(data)
        .unwrap()
        .into_iter()
        .find(|s| s.id == S_THUMBS)
        .map_or(Vec::new(), |s| s.data)
}

#[test]
fn thumbnails_are_stored_as_bytes() {
    // PNG-like bytes (incompressible), 1000 of them: 1336 base64
    // characters in lines of 78, the last shorter, padded with `=`.
    let img: Vec<u8> = (0..1000u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    for (w, prefix, nl) in [
        (78, "; ", "\n"),
        (76, ";", "\r\n"),
        (4, ";  ", "\n"),
        (1336, "; ", "\n"),
    ] {
        let t = thumb_text(&img, w, prefix, nl);
        rt(t.as_bytes());
        let th = thumbs_of(t.as_bytes());
        // count 1000 as a varint (2 bytes), then the image itself.
        assert_eq!(th.len(), 2 + img.len(), "width {w} prefix {prefix:?}");
        assert_eq!(&th[2..], &img[..]);
    }
    // Sizes 1, 2 and 3 (two, one and no `=`), and a last line of full width.
    for n in [1usize, 2, 3, 57, 58, 59] {
        let t = thumb_text(&img[..n], 76, "; ", "\n");
        rt(t.as_bytes());
        assert_eq!(thumbs_of(t.as_bytes()).len(), 1 + n, "size {n}");
    }
    // Two thumbnails in one block.
    let t = thumb_text(&img[..300], 78, "; ", "\n") + &thumb_text(&img, 78, "; ", "\n");
    rt(t.as_bytes());
    assert_eq!(thumbs_of(t.as_bytes()).len(), 2 + 300 + 2 + 1000);
    // Without the step (the measured baseline) nothing changes but the
    // streams.
    let tw = Tweaks {
        thumbs: false,
        ..Tweaks::ALL
    };
    let off = encode_tweaked(t.as_bytes(), true, tw).unwrap();
    assert!(off.iter().all(|s| s.id != S_THUMBS));
}

#[test]
fn odd_thumbnail_text_stays_text() {
    let img: Vec<u8> = (0..200u8).collect();
    let good = thumb_text(&img, 78, "; ", "\n");
    // The character before `=` with its unused bits set.
    let at = good.find("=\n").unwrap() - 1;
    let mut bad = good.clone().into_bytes();
    bad[at] += 1;
    let cases = [
        // Not canonical: the last character carries non-zero padding bits.
        String::from_utf8(bad).unwrap(),
        // Unpadded base64.
        good.replace("=\n", "\n"),
        // A short line in the middle.
        good.replacen("AAECAwQFBgcI", "AAECAwQFBgc\n; I", 1),
        // Mixed line endings.
        good.replacen("\n;", "\r\n;", 3),
        // A prefix that changes.
        good.replacen("\n; ", "\n;", 3),
        // The block ends inside the run, without a line end.
        good[..good.find("; thumbnail end").unwrap() - 1].to_string(),
    ];
    for (i, t) in cases.iter().enumerate() {
        assert_ne!(t, &good, "case {i} changes the text");
        rt(t.as_bytes());
    }
    // The non-canonical case is coded as comments, not as bytes.
    assert!(thumbs_of(cases[0].as_bytes()).is_empty());
    assert!(thumbs_of(cases[1].as_bytes()).is_empty());
    // Base64-looking comments without a marker are left alone.
    let t = good.replace("; thumbnail begin", "; thumbnail start");
    rt(t.as_bytes());
    assert!(thumbs_of(t.as_bytes()).is_empty());
}

#[test]
fn damaged_thumbnails_are_errors() {
    let img: Vec<u8> = (0..200u8).collect();
    let t = thumb_text(&img, 78, "; ", "\n");
    let s = encode(t.as_bytes()).unwrap();
    let streams: Vec<(u8, Vec<u8>)> = s.into_iter().map(|s| (s.id, s.data)).collect();
    let p = Place::Block { n: 0, offset: 0 };
    let run = |streams: &[(u8, Vec<u8>)], size: usize| {
        let mut out = Vec::new();
        decode(streams, true, size, p, &Limits::DEFAULT, &mut out).map(|_| out)
    };
    assert_eq!(run(&streams, t.len()).unwrap(), t.as_bytes());
    // The block size bounds the text before it is written.
    let e = run(&streams, t.len() - 1).unwrap_err().to_string();
    assert!(e.contains("exceed the block size"), "{e}");
    // A thumbnail count past its stream, or a stream left over.
    let i = streams.iter().position(|s| s.0 == S_THUMBS).unwrap();
    for (data, what) in [
        (vec![0x80, 0x80, 0x01], "thumbnail size"),
        (vec![0], "empty thumbnail"),
        ([&streams[i].1[..], &[1, 7]].concat(), "more values"),
    ] {
        let mut d = streams.clone();
        d[i].1 = data;
        let e = run(&d, t.len() + 10).unwrap_err().to_string();
        assert!(e.contains(what), "{what}: {e}");
    }
    // Model 1 has no thumbnail opcode.
    let mut out = Vec::new();
    assert!(decode(&streams, false, t.len(), p, &Limits::DEFAULT, &mut out).is_err());
}

/// `n` layers of a closed 64-gon (an ellipse) whose radii grow by
/// `grow` units per layer (a cone: every move differs a little from the
/// one below it, so exact repeats do not help), with extrusion.
#[test]
fn travels_follow_the_previous_layer() {
    // 40 islands at pseudo-random places, printed in the same order on
    // every layer, each a small square whose seam wanders a little:
    // the travel from one island to the next repeats the previous
    // layer's travel from the island nearest to it.
    let mut r = 99u64;
    let mut next = |m: u64| {
        r = r
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((r >> 33) % m) as i64
    };
    let isl: Vec<(i64, i64)> = (0..40).map(|_| (next(150_000), next(150_000))).collect();
    let mut s = String::from("G90\nM83\n;TYPE:Perimeter\n");
    let mm = |v: i64| format!("{}.{:03}", v / 1000, v % 1000);
    for layer in 0..30 {
        s.push_str(&format!("G1 Z{:.2}\n", 0.2 * f64::from(layer + 1)));
        for &(x0, y0) in &isl {
            let (x, y) = (x0 + next(40), y0 + next(40));
            s.push_str(&format!("G0 X{} Y{} F9000\n", mm(x), mm(y)));
            for (dx, dy) in [(3000, 0), (3000, 3000), (0, 3000), (0, 0)] {
                s.push_str(&format!("G1 X{} Y{} E.1\n", mm(x + dx), mm(y + dy)));
            }
        }
    }
    rt(s.as_bytes());
    let (on, off) = numbers_with_and_without(s.as_bytes(), |t| t.travel = false);
    assert!(on * 10 < off * 9, "travel follow {on} bytes, without {off}");
}

fn cone_walls(n: i64, grow: i64) -> String {
    let mut s = String::from("G90\nM83\n;TYPE:External perimeter\n");
    for layer in 0..n {
        s.push_str(&format!("G1 Z{:.2}\n", 0.2 * (layer + 1) as f64));
        let r = (20_000 + layer * grow) as f64;
        let pts: Vec<(i64, i64)> = (0..65)
            .map(|i| {
                let a = f64::from(i % 64) * std::f64::consts::TAU / 64.0;
                (
                    (r * a.cos()) as i64 + 50_000,
                    (0.75 * r * a.sin()) as i64 + 50_000,
                )
            })
            .collect();
        for &(x, y) in &pts {
            s.push_str(&format!(
                "G1 X{}.{:03} Y{}.{:03} E.03\n",
                x / 1000,
                x % 1000,
                y / 1000,
                y % 1000
            ));
        }
    }
    s
}

#[test]
fn follow_predictor_follows_the_previous_layer() {
    let s = cone_walls(30, 37);
    rt(s.as_bytes());
    let st = encode(s.as_bytes()).unwrap();
    let f = &st.iter().find(|s| s.id == S_FORMATS).unwrap().data;
    for l in [b'X', b'Y'] {
        let c = f.chunks_exact(3).find(|c| c[0] == l).unwrap();
        assert!(c[2] >> VARIANT_SHIFT >= 2, "{} follow chosen", l as char);
    }
    // Model 1 has to code every move of the shifted layers; model 2
    // follows the previous layer (only the first layer and the layer
    // changes cost much).
    let n2 = st.iter().find(|s| s.id == S_NUMBERS).unwrap().data.len();
    let n1 = stream_len(s.as_bytes(), S_LETTER0 + LX as u8)
        + stream_len(s.as_bytes(), S_LETTER0 + LY as u8);
    assert!(n2 * 2 < n1, "model 2 numbers {n2} bytes, model 1 X+Y {n1}");
}

#[test]
fn follow_state_is_bounded() {
    // One huge layer: the path stops growing at MAX_PATH_POINTS.
    let mut p = Predictor::new(&[NumFmt::default(); NL], true);
    p.set_variants(2, 2);
    for i in 0..(MAX_PATH_POINTS as i64 + 10) {
        p.line_start(true);
        p.update(LX, i);
        p.update(LY, i * 3);
        p.line_end(true);
    }
    assert!(p.cur_pts.len() <= MAX_PATH_POINTS);
}

/// Sizes of the numbers stream with every step and without one.
fn numbers_with_and_without(data: &[u8], off: impl Fn(&mut Tweaks)) -> (usize, usize) {
    let mut t = Tweaks::ALL;
    off(&mut t);
    (numbers_len(data, Tweaks::ALL), numbers_len(data, t))
}

/// Size of the model 2 numbers stream with the given steps.
fn numbers_len(data: &[u8], tw: Tweaks) -> usize {
    encode_tweaked(data, true, tw)
        .unwrap()
        .iter()
        .find(|s| s.id == S_NUMBERS)
        .map_or(0, |s| s.data.len())
}

#[test]
fn by_shape() {
    // Travels at one feedrate, each feature started by `G1 F` at a
    // slow-down speed that changes every few features: by shape, the
    // travel F costs nothing and the feature F only its changes (the
    // same for the S of M106 and M104).
    let mut s = String::from("G90\nM82\nG1 X0 Y0 F6600\n");
    let mut e = 0.0f64;
    for i in 0..2000u32 {
        let slow = 900.0 + f64::from((i / 5 * 7919) % 613) * 1.7;
        let (x, y) = (f64::from(i % 50) * 1.3, f64::from(i % 37) * 0.7);
        s.push_str(&format!("G1 X{x:.3} Y{y:.3} F6600.000\nG1 F{slow:.3}\n"));
        if i % 10 == 0 {
            // Fan and hotend: one S each, set independently.
            let fan = (i / 10 * 37) % 256;
            let temp = 200 + (i / 30) % 5;
            s.push_str(&format!("M106 S{fan}\nM104 S{temp}\n"));
        }
        e += 0.1;
        s.push_str(&format!("G1 X{:.3} Y{y:.3} E{e:.5}\n", x + 2.0));
    }
    rt(s.as_bytes());
    let streams = encode(s.as_bytes()).unwrap();
    let f = streams.iter().find(|s| s.id == S_FORMATS).unwrap();
    let ff = f.data.chunks_exact(3).find(|c| c[0] == b'F').unwrap();
    assert_ne!(ff[2] & BY_SHAPE, 0, "BY_SHAPE set");
    let (on, off) = numbers_with_and_without(s.as_bytes(), |t| t.by_shape = false);
    assert!(on * 20 < off * 19, "by shape {on} bytes, without {off}");
}

#[test]
fn comment_key_ramps() {
    // PrusaSlicer's variable-width perimeters: `;WIDTH:` ramps with a
    // constant step between the moves.
    let mut s = String::from("G90\nM83\n;TYPE:Perimeter\nG1 X0 Y0\n");
    // Ramps of 3-10 values from a pseudo-random start with a
    // pseudo-random step, as the widths between two perimeter corners
    // (demo_gcodes_benchy.gcode: 0.650444 0.61209 0.573736 0.535382).
    let mut r = 12345u64;
    let mut next = |m: u64| {
        r = r
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (r >> 33) % m
    };
    let mut i = 0u32;
    while i < 3000 {
        // The step is not a whole number of units: its rounding moves
        // by one now and then, which breaks exact repeats.
        let (len, w0, step) = (
            3 + next(8),
            400_000 + next(250_000),
            next(60_000_000) as f64 / 1000.0,
        );
        for k in 0..len {
            let w = (w0 as f64 + k as f64 * step) / 1e6;
            s.push_str(&format!(
                ";WIDTH:{w:.6}\nG1 X{:.3} Y1 E.0{}\n",
                f64::from(i) * 0.2,
                1000 + k
            ));
            i += 1;
        }
    }
    rt(s.as_bytes());
    let (on, off) = numbers_with_and_without(s.as_bytes(), |t| t.key_step = false);
    assert!(on * 10 < off * 9, "linear {on} bytes, without {off}");
}

#[test]
fn averaged_e_rate() {
    // A constant extrusion rate, E rounded to 5 decimals on moves of
    // varying length: model 2's averaged rate predicts the rounding
    // better than the rate of the last move alone.
    let mut s = String::from("G90\nM83\n;TYPE:Perimeter\nG1 X0 Y0\n");
    let mut x = 0.0f64;
    for i in 0..3000 {
        let l = 0.1 + f64::from((i * 7919) % 97) / 20.0;
        x += l;
        s.push_str(&format!("G1 X{x:.3} E{:.5}\n", l * 0.033_263_1));
    }
    rt(s.as_bytes());
    let n2 = encode(s.as_bytes())
        .unwrap()
        .iter()
        .find(|s| s.id == S_NUMBERS)
        .unwrap()
        .data
        .len();
    let n1 = stream_len(s.as_bytes(), S_LETTER0 + LX as u8)
        + stream_len(s.as_bytes(), S_LETTER0 + LE as u8);
    assert!(
        n2 * 10 < n1 * 9,
        "model 2 numbers {n2} bytes, model 1 X+E {n1}"
    );
}

proptest! {
    #[test]
    fn write_num_matches(v in any::<i64>(), decimals in 0..=MAX_DECIMALS, fixed: bool, omit_zero: bool) {
        let f = NumFmt { decimals, fixed, omit_zero };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        write_num(&mut a, v, f);
        write_num_ref(&mut b, v, f);
        prop_assert_eq!(a, b);
    }

    #[test]
    fn round_i64_matches(x in any::<f64>(), y in -1e7f64..1e7) {
        prop_assert_eq!(round_i64(x), x.round() as i64);
        prop_assert_eq!(round_i64(y), y.round() as i64);
    }

    #[test]
    fn any_bytes(data in prop::collection::vec(any::<u8>(), 0..2000)) {
        rt(&data);
    }

    /// Layered moves with extrusion, mode switches, comment numbers and
    /// extreme values: exercises model 2's follow, turn and averaged
    /// rates (overflow would panic in a debug build).
    #[test]
    fn layered_moves(
        moves in prop::collection::vec(
            (0u8..10, any::<i64>(), any::<i64>(), 0u32..2_000_000, 0u8..6, any::<bool>()),
            0..300,
        ),
        big in any::<bool>(),
    ) {
        let mut s = String::from(";TYPE:Perimeter\n");
        let mut z = 0i64;
        for (kind, x, y, e, d, neg) in moves {
            let (x, y) = if big { (x, y) } else { (x % 200_000, y % 200_000) };
            let num = |v: i64| {
                let n = Number { mantissa: v.unsigned_abs(), decimals: d, negative: v < 0, ..Number::default() };
                let mut b = Vec::new();
                n.write(&mut b);
                String::from_utf8(b).unwrap()
            };
            match kind {
                0 => {
                    z += 200;
                    s.push_str(&format!("G1 Z{}\n", num(z)));
                }
                1 => s.push_str(["G91\n", "G90\n", "M83\n", "M82\n"][(x & 3) as usize]),
                2 => s.push_str(&format!(";WIDTH:{}\n", num(i64::from(e))) ),
                3 => s.push_str(&format!("G0 X{} Y{}\n", num(x), num(y))),
                4 if neg => s.push_str(&format!("G1 Y{} E{}\n", num(y), num(i64::from(e)))),
                _ => s.push_str(&format!("G1 X{} Y{} E{}\n", num(x), num(y), num(i64::from(e)))),
            }
        }
        rt(s.as_bytes());
    }

    /// Thumbnails of any bytes, line width and prefix round-trip, and
    /// are stored as their bytes.
    #[test]
    fn thumbnails(img in prop::collection::vec(any::<u8>(), 1..600), w in 1usize..100, p in 0usize..3, crlf: bool) {
        let prefix = ["; ", ";", ";  "][p];
        let t = thumb_text(&img, w, prefix, if crlf { "\r\n" } else { "\n" });
        rt(t.as_bytes());
        let th = thumbs_of(t.as_bytes());
        prop_assert!(th.ends_with(&img));
    }

    #[test]
    fn numbers(vals in prop::collection::vec((any::<bool>(), 0u64..10_000_000, 0u8..7, "[ XYZEFxyz]"), 0..200)) {
        let mut s = String::new();
        for (neg, m, d, l) in vals {
            let n = Number { mantissa: m, decimals: d, negative: neg, ..Number::default() };
            let mut b = Vec::new();
            n.write(&mut b);
            s.push_str(&format!("G1 {l}{}\n", String::from_utf8(b).unwrap()));
        }
        rt(s.as_bytes());
    }

    /// Lines with every kind of element the walk takes (numbers of by-shape
    /// letters, comment keys, modes, checksums, comments, text, line ends)
    /// come back through the encoder's side of the walk and the decoder's,
    /// in both models and with every model-2 step on and off.
    #[test]
    fn mixed_lines(items in prop::collection::vec((0u8..12, -5000i64..5000, 0u8..4), 1..120), crlf: bool) {
        let mut s = String::new();
        let nl = if crlf { "\r\n" } else { "\n" };
        for (k, v, d) in items {
            let x = format!("{}.{:0w$}", v / 100, (v % 100).unsigned_abs(), w = 2);
            let line = match k {
                0 => format!("G1 X{x} Y{} E{x}", v / 7),
                1 => format!("G0 F{} X{x}", 1200 + v.rem_euclid(5) * 600),
                2 => format!("M104 S{}", 200 + v.rem_euclid(3) * 5),
                3 => format!(";WIDTH:{}.{}", v.rem_euclid(3), d),
                4 => format!("; LAYER_HEIGHT: 0.{}", 1 + d),
                5 => ["G91", "G90", "M83", "M82"][d as usize].to_string(),
                6 => format!(";TYPE:kind{d}"),
                7 => {
                    let body = format!("N{} G1 X{x}", v.rem_euclid(100));
                    let c = gcz_gcode::checksum(body.as_bytes());
                    format!("{body}*{c}")
                }
                8 => format!("M117 hello {v}"),
                9 => format!("G1 Z{}.{d} ; z", v.rem_euclid(9)),
                10 => format!("G2 X{x} Y1 I{} J-{d}.5 E0.1", v / 3),
                _ => format!("G1 X+{d} Y0{d}"),
            };
            s.push_str(&line);
            s.push_str(nl);
        }
        rt(s.as_bytes());
        for off in [
            (|t: &mut Tweaks| t.by_shape = false) as fn(&mut Tweaks),
            |t| t.key_step = false,
            |t| t.travel = false,
        ] {
            let mut tw = Tweaks::ALL;
            off(&mut tw);
            let streams: Vec<(u8, Vec<u8>)> = encode_tweaked(s.as_bytes(), true, tw)
                .unwrap()
                .into_iter()
                .map(|s| (s.id, s.data))
                .collect();
            let mut out = Vec::new();
            decode(&streams, true, s.len(), Place::Block { n: 0, offset: 0 }, &Limits::DEFAULT, &mut out).unwrap();
            prop_assert_eq!(out, s.as_bytes());
        }
    }
}
