//! Bit-exactness guard for every public coder of gcz-entropy.
//!
//! `.gcz` files are defined by this crate's behaviour (FORMAT.md), and files
//! already exist, so optimising the coders must not change a single output
//! byte, a single decoded value, or the predictions of the public
//! predictors. This test codes deterministic value streams (seeded PRNG:
//! small residuals, large values, `i64::MIN`/`MAX`, long repeats, zig-zags,
//! plus real integer streams of gcz-codec's columnar model in
//! `tests/data/codec_streams.bin`) through every public encoder, model and
//! predictor, decodes them again, also decodes corrupted and truncated
//! streams, and compares FNV-1a hashes of everything with constants.
//!
//! The constants were produced by the code of commit ae6da4c (before the
//! speed work on the range coder and the stream models) and must never be
//! changed to make this test pass: a mismatch means the format changed.
//!
//! `tests/data/codec_streams.bin`: for the first ~120 kB of three corpus
//! files (PrusaSlicer stanford_bunny_0.2_honeycomb, CuraEngine
//! dragon_0.2_trihexagon20, the Bambu Lab example of
//! makreeltje__3d-printer), each integer stream that
//! `gcz_codec::model::columnar::encode` produced at commit ae6da4c, as
//! `varint(stream id) varint(byte length) zigzag-varint values...`.

use gcz_entropy::{
    bucket, decode_bytes_static, decode_ints_adaptive, decode_ints_order0, decode_ints_static,
    decode_uints_static, encode_bytes_static, encode_ints_adaptive, encode_ints_adaptive_with,
    encode_ints_order0, encode_ints_static, encode_uints_static, BitModel, BitTree, Error,
    IntModel, IntStreamModel, MatchModel, RangeDecoder, RangeEncoder, RepeatPredictor,
    StreamConfig,
};

/// FNV-1a, 64 bit.
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn i64s(&mut self, vs: &[i64]) {
        for &v in vs {
            self.u64(v as u64);
        }
    }
    fn result<T>(&mut self, r: &Result<T, Error>) {
        match r {
            Ok(_) => self.u64(0),
            Err(Error::Truncated { offset }) => {
                self.u64(1);
                self.u64(*offset as u64);
            }
            Err(Error::Corrupt { offset, what }) => {
                self.u64(2);
                self.u64(*offset as u64);
                self.bytes(what.as_bytes());
            }
            Err(Error::TrailingBytes { offset, len }) => {
                self.u64(3);
                self.u64(*offset as u64);
                self.u64(*len as u64);
            }
        }
    }
}

fn fnv(b: &[u8]) -> u64 {
    let mut h = Fnv::new();
    h.bytes(b);
    h.0
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn range(&mut self, lo: i64, hi: i64) -> i64 {
        lo + self.below((hi - lo + 1) as u64) as i64
    }
}

/// Named deterministic value streams.
fn synthetic() -> Vec<(&'static str, Vec<i64>)> {
    let mut r = Rng(0x9E37_79B9_7F4A_7C15);
    let mut out = Vec::new();

    // Small residuals, mostly zero.
    let small: Vec<i64> = (0..20_000)
        .map(|_| match r.below(10) {
            0..=5 => 0,
            6..=8 => r.range(-3, 3),
            _ => r.range(-40, 40),
        })
        .collect();
    out.push(("small", small));

    // Large values and the extremes.
    let large: Vec<i64> = (0..5_000)
        .map(|i| match i % 13 {
            0 => i64::MIN,
            1 => i64::MAX,
            2 => i64::MIN + 1,
            3 => -1,
            4 => 1 << 62,
            5 => (r.next() >> 1) as i64,
            6 => r.next() as i64,
            7 => (r.next() as i64) >> r.below(64),
            8 => 1 << r.below(63),
            9 => -(1 << r.below(63)),
            _ => r.range(-1 << 40, 1 << 40),
        })
        .collect();
    out.push(("large", large));

    // G-code-like deltas: a random walk with perimeters that repeat
    // layer after layer (with occasional changes) and infill zig-zags.
    let mut gcode = Vec::new();
    let mut perimeter: Vec<i64> = (0..400).map(|_| r.range(-5000, 5000)).collect();
    for _layer in 0..40 {
        for v in perimeter.iter_mut() {
            if r.below(30) == 0 {
                *v += r.range(-20, 20);
            }
        }
        gcode.extend_from_slice(&perimeter);
        let a = r.range(1000, 90_000);
        let n = r.range(10, 120);
        for i in 0..n {
            gcode.push(if i % 2 == 0 { a } else { -a });
            gcode.push(r.range(400, 440));
        }
        for _ in 0..r.range(0, 50) {
            gcode.push(r.range(-200_000, 200_000));
        }
    }
    out.push(("gcode_like", gcode));

    // Long exact repeats of one random block.
    let block: Vec<i64> = (0..1000).map(|_| r.range(-100_000, 100_000)).collect();
    let repeats: Vec<i64> = block.iter().cycle().take(30_000).copied().collect();
    out.push(("repeats", repeats));

    // Pure zig-zag with slowly changing amplitude, and runs of one value.
    let zig: Vec<i64> = (0..20_000i64)
        .map(|i| {
            let a = 100 + (i / 500) * 37;
            if i % 2 == 0 {
                a
            } else {
                -a
            }
        })
        .collect();
    out.push(("zigzag", zig));
    let runs: Vec<i64> = (0..20_000i64)
        .map(|i| [1800, 1800, 1800, 7200, 600][(i / 97 % 5) as usize])
        .collect();
    out.push(("runs", runs));

    // Uniform random i64: nothing to predict.
    let random: Vec<i64> = (0..3000).map(|_| r.next() as i64).collect();
    out.push(("random", random));
    out
}

fn read_varint(b: &[u8], pos: &mut usize) -> u64 {
    let mut v = 0u64;
    let mut shift = 0;
    loop {
        let x = b[*pos];
        *pos += 1;
        v |= ((x & 0x7F) as u64) << shift;
        if x & 0x80 == 0 {
            return v;
        }
        shift += 7;
    }
}

/// The real streams of `tests/data/codec_streams.bin`.
fn real() -> Vec<(String, Vec<i64>)> {
    let data = include_bytes!("data/codec_streams.bin");
    let mut pos = 0;
    let mut out = Vec::new();
    let mut file = 0;
    let mut last_id = 0;
    while pos < data.len() {
        let id = read_varint(data, &mut pos);
        if id <= last_id {
            file += 1;
        }
        last_id = id;
        let len = read_varint(data, &mut pos) as usize;
        let body = &data[pos..pos + len];
        pos += len;
        let mut p = 0;
        let mut vals = Vec::new();
        while p < body.len() {
            let u = read_varint(body, &mut p);
            vals.push(((u >> 1) as i64) ^ -((u & 1) as i64));
        }
        out.push((format!("file{file}_stream{id}"), vals));
    }
    out
}

fn all_streams() -> Vec<(String, Vec<i64>)> {
    let mut v: Vec<(String, Vec<i64>)> = synthetic()
        .into_iter()
        .map(|(n, s)| (n.to_string(), s))
        .collect();
    v.extend(real());
    v
}

const CONFIGS: [StreamConfig; 6] = [
    StreamConfig {
        match_min_len: 2,
        match_log2: 14,
        rep_order: 1,
        rep_log2: 12,
    },
    StreamConfig {
        match_min_len: 0,
        match_log2: 14,
        rep_order: 0,
        rep_log2: 12,
    },
    StreamConfig {
        match_min_len: 0,
        match_log2: 10,
        rep_order: 3,
        rep_log2: 6,
    },
    StreamConfig {
        match_min_len: 1,
        match_log2: 4,
        rep_order: 0,
        rep_log2: 4,
    },
    StreamConfig {
        match_min_len: 3,
        match_log2: 18,
        rep_order: 2,
        rep_log2: 16,
    },
    StreamConfig {
        match_min_len: 8,
        match_log2: 6,
        rep_order: 4,
        rep_log2: 5,
    },
];

/// Flips, truncations and appended bytes of a valid stream.
fn damaged(buf: &[u8], seed: u64) -> Vec<Vec<u8>> {
    let mut r = Rng(seed | 1);
    let mut out = Vec::new();
    for _ in 0..6 {
        let mut b = buf.to_vec();
        if !b.is_empty() {
            let i = r.below(b.len() as u64) as usize;
            b[i] ^= 1 << r.below(8);
        }
        out.push(b);
    }
    for cut in [1usize, 2, 5] {
        out.push(buf[..buf.len().saturating_sub(cut)].to_vec());
    }
    let mut long = buf.to_vec();
    long.push(0);
    out.push(long);
    out.push((0..64).map(|_| r.next() as u8).collect());
    out
}

/// A whole-stream decoder.
type Decoder = fn(&[u8], usize, &mut Vec<i64>) -> Result<(), Error>;

/// Decodes `n` values with the given decoder from a damaged stream and
/// hashes the outcome (error or values).
fn hash_damaged(h: &mut Fnv, buf: &[u8], n: usize, seed: u64, dec: Decoder) {
    for b in damaged(buf, seed) {
        let mut out = vec![7];
        let r = dec(&b, n, &mut out);
        h.result(&r);
        h.i64s(&out);
    }
}

fn check(name: &str, got: u64, table: &[(&str, u64)], bad: &mut Vec<String>) {
    match table.iter().find(|(n, _)| *n == name) {
        Some(&(_, want)) if want == got => {}
        Some(&(_, want)) => bad.push(format!("{name}: got {got:#018x}, want {want:#018x}")),
        None => bad.push(format!("(\"{name}\", {got:#018x}), // missing")),
    }
}

/// Hashes of everything produced by the current code, by name.
fn compute() -> Vec<(String, u64)> {
    let mut res = Vec::new();
    let streams = all_streams();

    for (name, vals) in &streams {
        // Whole-stream adaptive coder, default and other configurations.
        let a = encode_ints_adaptive(vals);
        let mut out = Vec::new();
        decode_ints_adaptive(&a, vals.len(), &mut out).unwrap();
        assert_eq!(&out, vals, "{name}");
        res.push((format!("adaptive/{name}"), fnv(&a)));
        let mut h = Fnv::new();
        hash_damaged(&mut h, &a, vals.len(), fnv(&a), decode_ints_adaptive);
        res.push((format!("adaptive_damaged/{name}"), h.0));

        let mut h = Fnv::new();
        for c in CONFIGS {
            let b = encode_ints_adaptive_with(vals, c);
            h.bytes(&b);
            // Decode with a model of the same configuration.
            let mut dec = RangeDecoder::new(&b).unwrap();
            let mut m = IntStreamModel::with_config(c);
            for &v in vals {
                assert_eq!(m.decode(&mut dec), v, "{name} {c:?}");
            }
            dec.finish().unwrap();
        }
        res.push((format!("adaptive_configs/{name}"), h.0));

        // Order-0 coder.
        let o = encode_ints_order0(vals);
        out.clear();
        decode_ints_order0(&o, vals.len(), &mut out).unwrap();
        assert_eq!(&out, vals, "{name}");
        res.push((format!("order0/{name}"), fnv(&o)));
        let mut h = Fnv::new();
        hash_damaged(&mut h, &o, vals.len(), fnv(&o), decode_ints_order0);
        res.push((format!("order0_damaged/{name}"), h.0));

        // Static rANS.
        let s = encode_ints_static(vals);
        out.clear();
        decode_ints_static(&s, vals.len(), &mut out).unwrap();
        assert_eq!(&out, vals, "{name}");
        res.push((format!("static/{name}"), fnv(&s)));
        let mut h = Fnv::new();
        hash_damaged(&mut h, &s, vals.len(), fnv(&s), decode_ints_static);
        res.push((format!("static_damaged/{name}"), h.0));
        let u: Vec<u64> = vals.iter().map(|&v| v as u64).collect();
        let su = encode_uints_static(&u);
        let mut uo = Vec::new();
        decode_uints_static(&su, u.len(), &mut uo).unwrap();
        assert_eq!(uo, u);
        res.push((format!("static_u/{name}"), fnv(&su)));
        let bytes: Vec<u8> = vals.iter().map(|&v| v as u8).collect();
        let sb = encode_bytes_static(&bytes);
        let mut bo = Vec::new();
        decode_bytes_static(&sb, bytes.len(), &mut bo).unwrap();
        assert_eq!(bo, bytes);
        res.push((format!("static_bytes/{name}"), fnv(&sb)));

        // IntModel with caller contexts (some out of range: clamped),
        // signed and unsigned, interleaved on one coder.
        for contexts in [1usize, 7, 40] {
            let mut enc = RangeEncoder::new();
            let mut m = IntModel::with_contexts(contexts);
            let mut prev = 0i64;
            for (i, &v) in vals.iter().enumerate() {
                let ctx = (bucket(prev) << 1 | (prev < 0) as usize) + i % 3;
                if i % 5 == 4 {
                    m.encode_unsigned(&mut enc, ctx, v as u64);
                } else {
                    m.encode(&mut enc, ctx, v);
                }
                prev = v;
            }
            let b = enc.finish();
            let mut dec = RangeDecoder::new(&b).unwrap();
            let mut m = IntModel::with_contexts(contexts);
            let mut prev = 0i64;
            for (i, &v) in vals.iter().enumerate() {
                let ctx = (bucket(prev) << 1 | (prev < 0) as usize) + i % 3;
                let got = if i % 5 == 4 {
                    m.decode_unsigned(&mut dec, ctx) as i64
                } else {
                    m.decode(&mut dec, ctx)
                };
                assert_eq!(got, v, "{name} contexts {contexts}");
                prev = v;
            }
            dec.finish().unwrap();
            res.push((format!("intmodel{contexts}/{name}"), fnv(&b)));
            // The values an IntModel decoder returns from damaged bytes.
            let mut h = Fnv::new();
            for d in damaged(&b, fnv(&b)) {
                match RangeDecoder::new(&d) {
                    Ok(mut dec) => {
                        let mut m = IntModel::with_contexts(contexts);
                        let mut prev = 0i64;
                        for i in 0..vals.len() {
                            let ctx = (bucket(prev) << 1 | (prev < 0) as usize) + i % 3;
                            let got = if i % 5 == 4 {
                                m.decode_unsigned(&mut dec, ctx) as i64
                            } else {
                                m.decode(&mut dec, ctx)
                            };
                            h.u64(got as u64);
                            prev = got;
                        }
                        h.u64(dec.position() as u64);
                        h.result(&dec.check());
                        h.result(&dec.finish());
                    }
                    Err(e) => h.result::<()>(&Err(e)),
                }
            }
            res.push((format!("intmodel{contexts}_damaged/{name}"), h.0));
        }

        // Two IntStreamModels interleaved on one coder, with a reset
        // halfway, plus the stand-alone predictors' predictions.
        let mut enc = RangeEncoder::new();
        let (mut ma, mut mb) = (
            IntStreamModel::new(),
            IntStreamModel::with_config(CONFIGS[4]),
        );
        for (i, &v) in vals.iter().enumerate() {
            if i == vals.len() / 2 {
                ma.reset();
            }
            ma.encode(&mut enc, v);
            mb.encode(&mut enc, v.wrapping_sub(i as i64));
        }
        let b = enc.finish();
        let mut dec = RangeDecoder::new(&b).unwrap();
        let (mut ma, mut mb) = (
            IntStreamModel::new(),
            IntStreamModel::with_config(CONFIGS[4]),
        );
        for (i, &v) in vals.iter().enumerate() {
            if i == vals.len() / 2 {
                ma.reset();
            }
            assert_eq!(ma.decode(&mut dec), v);
            assert_eq!(mb.decode(&mut dec), v.wrapping_sub(i as i64));
        }
        dec.finish().unwrap();
        res.push((format!("interleaved/{name}"), fnv(&b)));
        let mut h = Fnv::new();
        for d in damaged(&b, fnv(&b)) {
            if let Ok(mut dec) = RangeDecoder::new(&d) {
                let (mut ma, mut mb) = (
                    IntStreamModel::new(),
                    IntStreamModel::with_config(CONFIGS[4]),
                );
                for _ in 0..vals.len() {
                    h.u64(ma.decode(&mut dec) as u64);
                    h.u64(mb.decode(&mut dec) as u64);
                }
                h.u64(dec.position() as u64);
                h.result(&dec.finish());
            }
        }
        res.push((format!("interleaved_damaged/{name}"), h.0));

        let mut h = Fnv::new();
        for (log2, len) in [(14u32, 2usize), (4, 1), (10, 8), (16, 3)] {
            let mut mm = MatchModel::new(log2, len);
            for &v in vals {
                match mm.predict() {
                    Some((p, l)) => {
                        h.u64(1);
                        h.u64(p as u64);
                        h.u64(l as u64);
                    }
                    None => h.u64(0),
                }
                mm.update(v);
            }
        }
        for (log2, order) in [(12u32, 1usize), (4, 2), (8, 3), (10, 4)] {
            let mut rp = RepeatPredictor::new(log2, order);
            for &v in vals {
                match rp.predict() {
                    Some(p) => {
                        h.u64(1);
                        h.u64(p as u64);
                    }
                    None => h.u64(0),
                }
                rp.update(v);
            }
        }
        res.push((format!("predictors/{name}"), h.0));
    }

    // Raw bits, bit models and bit trees.
    let mut r = Rng(42);
    let mut enc = RangeEncoder::new();
    let mut models = [BitModel::new(); 4];
    let mut t1 = BitTree::<1>::new();
    let mut t5 = BitTree::<5>::new();
    let mut t8 = BitTree::<8>::new();
    let mut t16 = BitTree::<16>::new();
    let mut script = Vec::new();
    for i in 0..40_000u64 {
        let op = r.below(7);
        let x = r.next();
        script.push((op, x));
        match op {
            0 => enc.encode_bit(&mut models[(i % 4) as usize], x % 11 < (i % 4) * 3),
            1 => enc.encode_direct(x, (x >> 58) as u32 + (x & 1) as u32),
            2 => t1.encode(&mut enc, x as u32),
            3 => t5.encode(&mut enc, (x % 7) as u32 * 3),
            4 => t8.encode(
                &mut enc,
                (x >> 3) as u32 & if i % 2 == 0 { 15 } else { 255 },
            ),
            5 => t16.encode(&mut enc, (x as u32) & 0x1FFF),
            _ => enc.encode_bit(&mut models[0], true),
        }
    }
    let bits = enc.finish();
    res.push(("bits".to_string(), fnv(&bits)));
    let decode_script = |buf: &[u8], h: &mut Fnv, strict: bool| {
        let mut dec = match RangeDecoder::new(buf) {
            Ok(d) => d,
            Err(e) => {
                h.result::<()>(&Err(e));
                return;
            }
        };
        let mut models = [BitModel::new(); 4];
        let mut t1 = BitTree::<1>::new();
        let mut t5 = BitTree::<5>::new();
        let mut t8 = BitTree::<8>::new();
        let mut t16 = BitTree::<16>::new();
        for (i, &(op, x)) in script.iter().enumerate() {
            let i = i as u64;
            let got: u64 = match op {
                0 => dec.decode_bit(&mut models[(i % 4) as usize]) as u64,
                1 => dec.decode_direct((x >> 58) as u32 + (x & 1) as u32),
                2 => t1.decode(&mut dec) as u64,
                3 => t5.decode(&mut dec) as u64,
                4 => t8.decode(&mut dec) as u64,
                5 => t16.decode(&mut dec) as u64,
                _ => dec.decode_bit(&mut models[0]) as u64,
            };
            if strict {
                let n = (x >> 58) as u32 + (x & 1) as u32;
                let want = match op {
                    0 => (x % 11 < (i % 4) * 3) as u64,
                    1 if n == 64 => x,
                    1 => x & ((1u64 << n) - 1),
                    2 => x & 1,
                    3 => (x % 7) * 3,
                    4 => (x >> 3) & if i.is_multiple_of(2) { 15 } else { 255 },
                    5 => x & 0x1FFF,
                    _ => 1,
                };
                assert_eq!(got, want, "bit script step {i}");
            }
            h.u64(got);
        }
        h.u64(dec.position() as u64);
        h.result(&dec.check());
        h.result(&dec.finish());
    };
    let mut h = Fnv::new();
    decode_script(&bits, &mut h, true);
    for d in damaged(&bits, 99) {
        decode_script(&d, &mut h, false);
    }
    res.push(("bits_decoded".to_string(), h.0));
    res
}

/// Hashes computed by the code of commit ae6da4c (see the module comment).
const GOLDEN: &[(&str, u64)] = &[
    ("adaptive", 0x88c6c3e0cea864aa),
    ("adaptive_damaged", 0x4bbec241a29b1f8e),
    ("adaptive_configs", 0x965b48e87d8f2660),
    ("order0", 0xca621cc8852a445a),
    ("order0_damaged", 0x396c4086b05a796b),
    ("static", 0xfa36593347dae7a1),
    ("static_damaged", 0xe06c75d5eaf5642a),
    ("static_u", 0x434f7183a21e102f),
    ("static_bytes", 0x6486c0f1fd933877),
    ("intmodel1", 0x7761f050a8f95e63),
    ("intmodel1_damaged", 0x93c9b64fd1435509),
    ("intmodel7", 0xc979c11fb56a82fb),
    ("intmodel7_damaged", 0xb61bdf519a3194a1),
    ("intmodel40", 0x8373f556b26bf64f),
    ("intmodel40_damaged", 0xf4d7b19a7f2eadac),
    ("interleaved", 0xe9cdc63a4a18ced5),
    ("interleaved_damaged", 0x0ad09203bb3dd4ed),
    ("predictors", 0x379191d4eb6c407a),
    ("bits", 0xc42aeaac911f43cd),
    ("bits_decoded", 0x2a383897c1e34586),
];

/// One hash per kind of output (the part of the name before `/`), over
/// all streams in order.
fn by_kind(res: Vec<(String, u64)>) -> Vec<(String, u64)> {
    let mut out: Vec<(String, Fnv)> = Vec::new();
    for (name, h) in res {
        let kind = name.split('/').next().unwrap_or("").to_string();
        let i = match out.iter().position(|(k, _)| *k == kind) {
            Some(i) => i,
            None => {
                out.push((kind, Fnv::new()));
                out.len() - 1
            }
        };
        out[i].1.bytes(name.as_bytes());
        out[i].1.u64(h);
    }
    out.into_iter().map(|(k, h)| (k, h.0)).collect()
}

#[test]
fn outputs_are_bit_exact() {
    let got = by_kind(compute());
    if std::env::var_os("GCZ_GOLDEN_PRINT").is_some() {
        for (n, h) in &got {
            println!("    (\"{n}\", {h:#018x}),");
        }
    }
    let mut bad = Vec::new();
    for (n, h) in &got {
        check(n, *h, GOLDEN, &mut bad);
    }
    assert_eq!(got.len(), GOLDEN.len(), "number of hashes");
    assert!(bad.is_empty(), "outputs changed:\n{}", bad.join("\n"));
}
