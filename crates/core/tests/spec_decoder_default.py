#!/usr/bin/env python3
"""A second decoder of .gcz files as `gcz encode` writes them by default
(models 0, 1 and 2, stream codings 0-4), following FORMAT.md (sections
2-5, 4.1-4.4 and 7.0-7.2) step by step and using nothing the text does not
state (where it needed something the text did not say, the text was
completed); it shares no code with the Rust crates. Model 3 blocks (the
embedded profile) are decoded by spec_decoder.py beside this file, which
also holds the primitives both decoders share (range decoder, integer
contexts, varint, number helpers, the command line); this file holds the
container reader both use (decode_file).

usage: spec_decoder_default.py FILE.gcz ORIGINAL   (exit 0 if the decoded
bytes equal ORIGINAL; exit 3 if the `zstandard` package is missing)

Needs the `zstandard` package for coding 1 (zstd frames). It checks the
header, block and index CRC32s, the block fields, that every stream and
range coder ends exactly, and the sizes; xxh3 is not checked (not in the
standard library): the test compares the output with the original.
"""
import base64
import lzma
import math
import os
import re
import struct
import sys
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from spec_decoder import (  # noqa: E402  (the shared primitives and model 3)
    I64_MAX,
    I64_MIN,
    M32,
    M64,
    Bad,
    IntCtx,
    RangeDecoder,
    b,
    best,
    decay,
    decode_model3,
    new_model,
    push_move,
    run,
    s64,
    slope,
    varint,
    write_num,
    x_moves,
)

try:
    import zstandard
except ImportError:  # reported by main()
    zstandard = None


# ---- 4.2 integer model (its contexts: IntCtx of spec_decoder.py) ------------
class IntModel:
    def __init__(self, n):
        self.ctx = [None] * n

    def decode(self, dec, c):
        c = min(c, len(self.ctx) - 1)
        x = self.ctx[c]
        if x is None:
            x = self.ctx[c] = IntCtx()
        return x.decode(dec)


# ---- 4.3 predictors ----------------------------------------------------------
K_MIX = 0x9E3779B97F4A7C15


def mix(h, v):
    x = (((h ^ (v & M64)) * K_MIX) & M64)
    return ((x << 29) | (x >> 35)) & M64


class RepeatPredictor:
    def __init__(self, log2, order):
        self.size = 1 << log2
        self.table = [(0, 0)] * self.size
        self.order = order
        self.hist = [0, 0, 0, 0]
        self.rehash()

    def rehash(self):
        h = self.order
        for v in self.hist[: self.order]:
            h = mix(h, v)
        self.slot = h & (self.size - 1)
        self.tag = ((h >> 40) | 1) & M32

    def guess(self):
        v, tag = self.table[self.slot]
        return tag == self.tag, v

    def update(self, v):
        self.table[self.slot] = (v, self.tag)
        self.hist = [v] + self.hist[:3]
        self.rehash()


class MatchModel:
    LONG = 8

    def __init__(self, log2, min_len):
        self.mask = (1 << log2) - 1
        self.min_len = min_len
        self.hist = []
        self.short = [None] * (1 << log2)  # entries (position, context)
        self.long = [None] * (1 << log2)
        self.ptr = 0
        self.len = 0
        self.long_prefix = self.LONG
        self.short_prefix = min_len

    def guess(self):
        if 0 < self.ptr < len(self.hist):
            return True, self.hist[self.ptr], self.len
        return False, 0, 0

    def verify(self, cand, need):
        h = self.hist
        pos = len(h)
        lim = min(32, cand)
        if lim < need:
            return 0
        for i in range(1, need + 1):
            if h[cand - i] != h[pos - i]:
                return 0
        n = need
        while n < lim and h[cand - n - 1] == h[pos - n - 1]:
            n += 1
        return n

    def update(self, v):
        h = self.hist
        hit = self.ptr > 0 and h[self.ptr] == v
        self.len = self.len + 1 if hit else 0
        if self.ptr > 0:
            self.ptr += 1
        h.append(v)
        pos = len(h)
        hl = mix(self.long_prefix, v)
        hs = mix(self.short_prefix, v)
        il = (hl >> 20) & self.mask
        is_ = (hs >> 20) & self.mask
        if pos >= self.LONG - 1:
            x = self.LONG
            for w in h[pos - (self.LONG - 1):]:
                x = mix(x, w)
            self.long_prefix = x
        if pos >= self.min_len - 1:
            x = self.min_len
            for w in h[pos - (self.min_len - 1):]:
                x = mix(x, w)
            self.short_prefix = x
        el = es = None
        if pos >= self.LONG:
            el = self.long[il]
            self.long[il] = (pos, hl & M32)
        if pos >= self.min_len:
            es = self.short[is_]
            self.short[is_] = (pos, hs & M32)
        for e, hh, need, cap in ((el, hl, self.LONG, 2 * self.LONG), (es, hs, self.min_len, self.min_len)):
            if e is None or self.len >= cap:
                continue
            cand, tag = e
            # the tag (low half of the context hash) only saves a verify
            if tag != (hh & M32) or cand >= pos or cand == self.ptr:
                continue
            n = self.verify(cand, need)
            if n >= need and n > self.len:
                self.ptr = cand
                self.len = n
        if self.ptr >= pos:
            self.ptr = 0
            self.len = 0


LEN_BUCKET = [min(n, 7) if n < 8 else 8 if n < 12 else 9 if n < 16 else 10 if n < 24 else 11 if n < 32 else 12 for n in range(33)]


class IntStreamModel:
    def __init__(self, ext, prev_buckets, match_log2, match_min, rep_log2, rep_order):
        self.ext = ext
        self.pb = prev_buckets
        self.ints = IntModel(ext * 2 * prev_buckets)
        self.mm = MatchModel(match_log2, match_min)
        self.rep = RepeatPredictor(rep_log2, rep_order)
        self.hit1 = [new_model() for _ in range(64 * ext)]
        self.hit2 = [new_model() for _ in range(4 * ext)]
        self.hits = 0
        self.prev = 0

    def decode(self, dec, e=0):
        e = min(e, self.ext - 1)
        has1, p1, ln = self.mm.guess()
        has2, p2 = self.rep.guess()
        has2 = has2 and not (has1 and p1 == p2)
        v = None
        if has1:
            hit = dec.bit(self.hit1[e * 64 + ((LEN_BUCKET[min(ln, 32)] << 2) | (self.hits & 3))])
            self.hits = ((self.hits << 1) | hit) & 0xFF
            if hit:
                v = p1
        if v is None and has2:
            if dec.bit(self.hit2[e * 4 + ((has1 << 1) | (self.hits & 1))]):
                v = p2
        if v is None:
            p = self.prev
            c = e * 2 * self.pb + ((min(b(p), self.pb - 1) << 1) | (p < 0))
            v = self.ints.decode(dec, c)
        self.mm.update(v)
        self.rep.update(v)
        self.prev = v
        return v


def decode_adaptive(buf, n):
    dec = RangeDecoder(buf)
    m = IntStreamModel(1, 20, 14, 2, 12, 1)
    out = [m.decode(dec) for _ in range(n)]
    dec.finish()
    return out


# ---- 4.4 static rANS ---------------------------------------------------------
class BitReader:
    def __init__(self, buf, pos):
        self.buf = buf
        self.bit = pos * 8

    def read(self, n):
        v = 0
        for i in range(n):
            byte = self.bit >> 3
            if byte >= len(self.buf):
                raise Bad("bit stream truncated")
            v |= ((self.buf[byte] >> (self.bit & 7)) & 1) << i
            self.bit += 1
        return v

    def end_byte(self):
        return (self.bit + 7) >> 3


def read_table(buf, pos):
    r = BitReader(buf, pos)
    max_tok = r.read(8)
    f = [0] * 256
    s = 0
    total = 0
    while s < max_tok:
        ln = r.read(4)
        if ln == 0:
            s += 1 + r.read(4)
            if s > max_tok:
                raise Bad("frequency table zero run past last token")
        else:
            if ln > 12:
                raise Bad("frequency too large")
            x = (1 << (ln - 1)) | r.read(ln - 1) if ln >= 2 else 1
            f[s] = x
            total += x
            if total >= 4096:
                raise Bad("frequencies sum past 4096")
            s += 1
    f[max_tok] = 4096 - total
    if f[max_tok] == 4096:
        raise Bad("frequency table has a single token")
    return f, r.end_byte()


def slot_table(f):
    t = []
    cum = 0
    for s in range(256):
        for j in range(f[s]):
            t.append((s, f[s], j))
        cum += f[s]
    return t


RANS_MODES = set()  # the modes seen, for the summary line
FEATURES = set()  # the model 2 features seen, for the summary line


def decode_static(buf, n):
    if n == 0:
        if buf:
            raise Bad("static stream of 0 values has bytes")
        return []
    mode = buf[0]
    RANS_MODES.add(mode)
    if mode == 0:
        toks = [buf[1]] * n
        bits_at = 2
    elif mode in (1, 2):
        pos = 1
        if mode == 1:
            f, pos = read_table(buf, pos)
            tabs = [slot_table(f)]
            cls = [0] * 256
        else:
            th = list(buf[1:4])
            if len(th) < 3:
                raise Bad("truncated")
            pos = 4
            tabs = []
            for _ in range(4):
                f, pos = read_table(buf, pos)
                tabs.append(slot_table(f))
            cls = [sum(1 for x in th if t >= x) for t in range(256)]
        nwords, pos = varint(buf, pos)
        if nwords < 8 or pos + 2 * nwords > len(buf):
            raise Bad("rANS word count")
        words = [buf[pos + 2 * i] | buf[pos + 2 * i + 1] << 8 for i in range(nwords)]
        bits_at = pos + 2 * nwords
        st = []
        for j in range(4):
            x = words[2 * j] | words[2 * j + 1] << 16
            if x < 1 << 16:
                raise Bad("rANS initial state out of range")
            st.append(x)
        w = 8
        toks = []
        prev = 0
        for i in range(n):
            j = i & 3
            x = st[j]
            s, fs, off = tabs[cls[prev]][x & 4095]
            x = fs * (x >> 12) + off
            if x < 1 << 16:
                if w >= nwords:
                    raise Bad("rANS words truncated")
                x = (x << 16) | words[w]
                w += 1
            st[j] = x
            toks.append(s)
            prev = s
        if any(x != 1 << 16 for x in st) or w != nwords:
            raise Bad("rANS final state")
    else:
        raise Bad("unknown static stream mode")
    r = BitReader(buf, bits_at)
    out = []
    for t in toks:
        if t < 16:
            u = t
        else:
            k = (t - 16) // 4 + 4
            u = ((4 | ((t - 16) & 3)) << (k - 2)) | r.read(k - 2)
        out.append(s64((u >> 1) ^ -(u & 1)))
    if r.end_byte() != len(buf):
        raise Bad("static stream: extra bits do not end the stream")
    return out


# ---- 4 stream codings --------------------------------------------------------
def put_svarint(out, v):
    u = ((v << 1) ^ (v >> 63)) & M64
    while u >= 0x80:
        out.append((u & 0x7F) | 0x80)
        u >>= 7
    out.append(u)


def decode_stream(coding, coded, raw_len, max_values):
    if coding == 0:
        if len(coded) != raw_len:
            raise Bad("stored stream length")
        return coded
    if coding == 1:
        if zstandard is None:
            raise Bad("zstd stream but no zstandard package")
        out = zstandard.ZstdDecompressor().decompress(coded)
        if len(out) != raw_len:
            raise Bad("zstd stream length")
        return out
    if coding == 4:
        d = lzma.LZMADecompressor(
            format=lzma.FORMAT_RAW,
            filters=[{"id": lzma.FILTER_LZMA2, "dict_size": max(raw_len, 4096)}],
        )
        try:
            out = d.decompress(coded, raw_len + 1)
        except lzma.LZMAError as e:
            raise Bad("lzma2 stream: %s" % e)
        if not d.eof or d.unused_data or len(out) != raw_len:
            raise Bad("lzma2 stream length")
        return out
    if coding in (2, 3):
        count, p = varint(coded, 0)
        if count > min(raw_len, max_values):
            raise Bad("value count larger than the stream")
        body = coded[p:]
        vals = decode_adaptive(body, count) if coding == 2 else decode_static(body, count)
        out = bytearray()
        for v in vals:
            put_svarint(out, v)
        if len(out) != raw_len:
            raise Bad("decoded integer stream length")
        return bytes(out)
    raise Bad("unknown coding %d" % coding)


# ---- 7.1 / 7.2 columnar models ---------------------------------------------
LX, LY, LZ, LE, LF = 23, 24, 25, 4, 5
AREA_K = 0.21460183660255172
KEY_KIND = [1, 2, 1, 2, 0, 0]  # WIDTH HEIGHT LINE_WIDTH LAYER_HEIGHT Z Z_HEIGHT
FLOAT_RE = re.compile(rb"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
K_B1 = 0x9E3779B97F4A7C15
K_B2 = 0xC2B2AE3D27D4EB4F


def parse_f64(t):
    if not FLOAT_RE.match(t):
        return 0.0  # also the words inf/nan, which are not finite
    x = float(t)
    return x if math.isfinite(x) else 0.0


def as_i64(x):
    if x != x:
        return 0
    if x >= 9.223372036854775807e18:
        return I64_MAX
    if x <= -9.223372036854775808e18:
        return I64_MIN
    return int(x)


def round_i64(x):
    t = as_i64(x)
    if abs(x) < 4503599627370496.0:
        f = x - float(t)
        if f >= 0.5:
            return t + 1
        if f <= -0.5:
            return t - 1
    return t


def grid_bucket(cx, cy):
    h = ((cx & M64) * K_B1 + (cy & M64) * K_B2) & M64
    return (h >> 52) & 4095


class Grid:
    def __init__(self):
        self.head = None

    def rebuild(self, buckets, sx, sy, pts):
        self.head = [-1] * buckets
        self.next = []
        for i, (x, y) in enumerate(pts):
            c = grid_bucket(x >> sx, y >> sy) & (buckets - 1)
            self.next.append(self.head[c])
            self.head[c] = i

    def nearest(self, p, sx, sy, at):
        if self.head is None:
            return None
        mask = len(self.head) - 1
        x, y = p
        cx, cy = x >> sx, y >> sy
        bi = None
        bd = None
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                i = self.head[grid_bucket(s64(cx + dx), s64(cy + dy)) & mask]
                while i != -1:
                    q = at(i)
                    d = min(abs(s64(q[0] - x)) + abs(s64(q[1] - y)), M64)
                    if bd is None or d < bd or (d == bd and i < bi):
                        bd, bi = d, i
                    i = self.next[i]
        return bi


class Predictor:
    def __init__(self, fmts, v2, xv, yv, key_step, travel):
        D = [f[0] for f in fmts]
        self.v2 = v2
        self.prev = [0] * 32
        self.rel_xyz = self.rel_e = False
        self.pos = [0, 0]
        self.start = [0, 0]
        self.ux = 1.0 / float(10 ** D[LX])
        self.uy = 1.0 / float(10 ** D[LY])
        self.ue = float(10 ** D[LE])
        self.key_unit = [float(10 ** D[26 + k]) for k in range(6)]
        self.rate = [0.0] * 16
        self.esum = [[0.0, 0.0] for _ in range(16)]
        self.feature = 0
        self.typed = False
        self.width = self.height = 0.0
        self.area = 1.0
        self.hist = [[0, 0], [0, 0]]
        self.x_seen = self.y_seen = self.x_hit = False
        self.xs1, self.ys1 = [0] * 4, [0] * 3
        self.xs2, self.ys2, self.xs3, self.ys3 = [0] * 5, [0] * 4, [0] * 6, [0] * 8
        self.alt = ([0] * 5, [0] * 4, [0] * 6, [0] * 8)
        self.xv, self.yv = xv, yv
        self.follow = xv >= 2 or yv >= 2
        self.travel = travel and self.follow
        self.on_travel = False
        self.turn = (0.0, 0.0)
        self.fol = (0, 0)
        self.zpos = 0
        self.cur, self.ref = [], []
        self.cur_z = None
        self.ptr = None
        self.grid = Grid()
        self.ctrv, self.rtrv = [], []
        self.tgrid = Grid()
        self.sx = (10 ** D[LX]).bit_length() - 1
        self.sy = (10 ** D[LY]).bit_length() - 1
        self.key_step = key_step
        self.key_prev2 = [0] * 6
        self.key_score = [[0, 0] for _ in range(6)]

    # -- per line
    def line_start(self, has_e):
        self.start = list(self.pos)
        self.x_seen = self.y_seen = self.x_hit = False
        if not self.follow:
            return
        if has_e and self.cur_z != self.zpos:
            if self.cur:
                self.ref, self.cur = self.cur, []
                self.ptr = None
                self.grid.rebuild(4096, self.sx, self.sy, self.ref)
                if self.travel:
                    self.rtrv, self.ctrv = self.ctrv, []
                    self.tgrid.rebuild(1024, self.sx, self.sy, [(t[0], t[1]) for t in self.rtrv])
            self.cur_z = self.zpos
        if self.travel and self.on_travel == has_e:
            self.on_travel = not has_e
            a = self.alt
            self.alt = (self.xs2, self.ys2, self.xs3, self.ys3)
            self.xs2, self.ys2, self.xs3, self.ys3 = a
        if self.travel and not has_e:
            self.fol = self.travel_move()
        else:
            self.fol = self.follow_move()

    def travel_move(self):
        if not self.rtrv:
            return (0, 0)
        k = self.tgrid.nearest(self.start, self.sx, self.sy, lambda i: self.rtrv[i])
        if k is None:
            return (0, 0)
        t = self.rtrv[k]
        return (s64(t[2] - t[0]), s64(t[3] - t[1]))

    def follow_move(self):
        n = len(self.ref)
        if n == 0:
            return (0, 0)
        x, y = self.start
        nx, ny = max(self.sx - 4, 0), max(self.sy - 4, 0)
        k = None
        if self.ptr is not None and self.ptr < n:
            p = self.ref[self.ptr]
            if abs(s64(p[0] - x)) >> nx == 0 and abs(s64(p[1] - y)) >> ny == 0:
                k = self.ptr
        if k is None:
            k = self.grid.nearest(self.start, self.sx, self.sy, lambda i: self.ref[i])
        if k is not None and k + 1 < n:
            self.ptr = k + 1
            a, c = self.ref[k], self.ref[k + 1]
            return (s64(c[0] - a[0]), s64(c[1] - a[1]))
        self.ptr = None
        return (0, 0)

    def line_end(self, has_e):
        if not push_move(self.hist, self.pos, self.start):
            return
        if self.follow:
            self.turn = turn(self.hist[0], self.hist[1])
        if self.travel and not has_e and len(self.ctrv) < 65536:
            self.ctrv.append((self.start[0], self.start[1], self.pos[0], self.pos[1]))
        if self.follow and has_e and len(self.cur) + 2 <= 262144:
            st = tuple(self.start)
            if not self.cur or self.cur[-1] != st:
                self.cur.append(st)
            self.cur.append(tuple(self.pos))

    # -- candidates
    def x_list(self):
        """The X candidates of the block's variant (first X of a line)."""
        c = x_moves(*self.hist)
        if self.xv == 1:
            return c
        return c + [self.fol[0], round_i64(self.turn[0])]  # variant 2 uses c[:5]

    def y_list(self):
        """The Y candidates (first Y of a line), None where they do not apply."""
        dx = s64(self.pos[0] - self.start[0])
        if self.yv == 1 and dx == 0:
            return None
        a, c = slope(dx, self.hist[0]), slope(dx, self.hist[1])
        if self.yv == 1:
            return [0, a, c]
        px, py = self.turn
        if dx != 0 and abs(px) > 0.5:
            ty = round_i64(float(dx) * py / px)
        else:
            ty = round_i64(py)
        h0, h1 = self.hist
        return [0, a, c, self.fol[1], ty, h0[1], s64(-h1[1]), h1[1]]  # variant 2: [:4]

    def cands(self, li):
        """(candidates, score array) of slot li now, or None."""
        if li == LX:
            if self.x_seen or not self.xv:
                return None
            c, v = self.x_list(), self.xv
            s = [None, self.xs1, self.xs2, self.xs3][v]
        else:
            if self.y_seen or not self.yv:
                return None
            c, v = self.y_list(), self.yv
            if c is None:
                return None
            s = [None, self.ys1, self.ys2, self.ys3][v]
        if v == 2:
            c = c[: len(s)]
        return c, s

    def rate_slot(self):
        if self.typed or not self.v2:
            return self.feature
        h = ((self.prev[LF] & M64) * K_MIX) & M64
        h = ((h << 17) | (h >> 47)) & M64
        return h % 16

    def seg_len(self):
        dx = float(s64(self.pos[0] - self.start[0])) * self.ux
        dy = float(s64(self.pos[1] - self.start[1])) * self.uy
        return math.sqrt(dx * dx + dy * dy)

    def predict(self, li):
        """(prediction, external context) before by-shape memory."""
        if li == LE:
            base = 0 if self.rel_e else self.prev[LE]
            ln = self.seg_len()
            if ln > 0.0:
                d = round_i64(ln * self.rate[self.rate_slot()] * self.area * self.ue)
                bb = b(d)
                return s64(base + d), (1 if bb < 8 else 2 if bb < 11 else 3)
            return base, 0
        if li == LX or li == LY:
            base = 0 if self.rel_xyz else self.prev[li]
            p, e = base, 0
            cs = self.cands(li)
            if cs is not None:
                j = best(cs[1])
                p, e = s64(base + cs[0][j]), j + (li == LY)
            if li == LY and self.x_hit:
                e += 9
            return p, e
        if li == LZ and self.rel_xyz:
            return 0, 0
        if li >= 26 and self.key_step[li - 26]:
            k = li - 26
            p = self.prev[li]
            sc = self.key_score[k]
            if sc[1] < sc[0]:
                return s64(p + s64(p - self.key_prev2[k])), 1
            return p, 0
        return self.prev[li], 0

    def update(self, li, v):
        p = self.prev[li]
        self.prev[li] = v
        if li == LX or li == LY:
            d = v if self.rel_xyz else s64(v - p)
            cs = self.cands(li)
            if cs is not None:
                v_ = self.xv if li == LX else self.yv
                if v_ == 1:
                    decay(cs[1], cs[0], d)
                else:
                    full = self.x_list() if li == LX else self.y_list()
                    s2, s3 = (self.xs2, self.xs3) if li == LX else (self.ys2, self.ys3)
                    decay(s2, full[: len(s2)], d)
                    decay(s3, full, d)
            if li == LX:
                self.x_seen = True
            else:
                self.y_seen = True
            k = li - LX
            self.pos[k] = s64(self.pos[k] + v) if self.rel_xyz else v
        elif li == LZ:
            self.zpos = s64(self.zpos + v) if self.rel_xyz else v
        elif li == LE:
            de = v if self.rel_e else s64(v - p)
            ln = self.seg_len()
            if ln > 1e-3 and de > 0:
                r = float(de) / self.ue / ln / self.area
                if math.isfinite(r):
                    f = self.rate_slot()
                    if not self.v2:
                        self.rate[f] = r
                    else:
                        old = self.rate[f]
                        if not (old > 0.0 and abs((r - old) / old) <= 0.02):
                            self.esum[f] = [0.0, 0.0]
                        self.esum[f][0] += r * ln
                        self.esum[f][1] += ln
                        self.rate[f] = self.esum[f][0] / self.esum[f][1]
        elif li >= 26:
            k = li - 26
            if self.key_step[k]:
                step = s64(p - self.key_prev2[k])
                dd = s64(v - p)
                decay(self.key_score[k], [0, step], dd)
                self.key_prev2[k] = p
            x = float(v) / self.key_unit[k]
            kind = KEY_KIND[k]
            if kind:
                if not math.isfinite(x):
                    x = 0.0
                if kind == 1:
                    self.width = x
                else:
                    self.height = x
                self.set_area()

    def comment(self, c):
        body = c[1:] if c[:1] == b";" else c
        body = body[1:] if body[:1] == b" " else body
        if body.startswith(b"TYPE:") or body.startswith(b"FEATURE:"):
            h = 0
            for ch in body:
                h = (h * 31 + ch) & M32
            self.feature = h % 16
            self.typed = True
        elif body.startswith(b"WIDTH:"):
            self.width = parse_f64(body[6:])
            self.set_area()
        elif body.startswith(b"HEIGHT:"):
            self.height = parse_f64(body[7:])
            self.set_area()
        elif self.v2 and body.startswith(b"LINE_WIDTH:"):
            t = body[11:]
            self.width = parse_f64(t[1:] if t[:1] == b" " else t)
            self.set_area()
        elif self.v2 and body.startswith(b"LAYER_HEIGHT:"):
            t = body[13:]
            self.height = parse_f64(t[1:] if t[:1] == b" " else t)
            self.set_area()

    def set_area(self):
        a = self.width - self.height * AREA_K
        self.area = a if (math.isfinite(a) and a > 1e-6) else 1.0

    def mode(self, m):
        if m == 0:
            self.rel_xyz = self.rel_e = False
        elif m == 1:
            self.rel_xyz = self.rel_e = True
        elif m == 2:
            self.rel_e = False
        else:
            self.rel_e = True


def turn(h0, h1):
    a, bb = float(h0[0]), float(h0[1])
    c, d = float(h1[0]), float(h1[1])
    n = math.sqrt(a * a + bb * bb) * math.sqrt(c * c + d * d)
    if not (n > 0.0 and math.isfinite(n)):
        return (0.0, 0.0)
    re_ = (a * c + bb * d) / n
    im = (bb * c - a * d) / n
    return (a * re_ - bb * im, a * im + bb * re_)


def take_text(s, pos, what):
    i = s.find(b"\n", pos)
    if i < 0:
        raise Bad("%s stream ends early" % what)
    return s[pos:i], i + 1


class Numbers:
    """Model 2 stream 5: one range coder, one IntStreamModel per key."""

    def __init__(self, buf):
        self.dec = RangeDecoder(buf)
        self.keys = [None] * 64

    def decode(self, key, e):
        m = self.keys[key]
        if m is None:
            m = self.keys[key] = IntStreamModel(18, 16, 14, 2, 12, 2)
        return m.decode(self.dec, e)


def decode_columnar(streams, v2, size):
    ids = [s[0] for s in streams]
    get = dict(streams)
    for i in ids:
        ok = i <= 6 or 16 <= i <= 67
        if not ok or ids.count(i) > 1:
            raise Bad("unexpected or repeated stream %d" % i)
    if v2 and any(16 <= i <= 67 for i in ids):
        raise Bad("per-letter number streams in a model 2 block")
    if not v2 and 5 in get:
        raise Bad("numbers stream in a model 1 block")
    # number formats (stream 4)
    fb = get.get(4, b"")
    if len(fb) % 3:
        raise Bad("number format table size")
    fmts = [None] * 32
    var = [0, 0]
    by_shape = [False] * 26
    key_step = [False] * 6
    travel = False
    for i in range(0, len(fb), 3):
        c, d, fl = fb[i], fb[i + 1], fb[i + 2]
        if 65 <= c <= 90:
            li = c - 65
        elif v2 and 97 <= c <= 102:
            li = 26 + c - 97
        else:
            raise Bad("bad letter in number formats")
        if v2:
            mx = 31 if c == ord("X") else 15 if c == ord("Y") else 3 if c == ord("E") else 7
        else:
            mx = 7 if c in (ord("X"), ord("Y")) else 3
        if d > 12 or fl > mx:
            raise Bad("bad number format")
        if li in (LX, LY):
            var[li - LX] = (fl >> 2) & 3
        if li == LX:
            travel = bool(fl & 16)
        if li < 26 and li not in (LX, LY):
            by_shape[li] = bool(fl & 4)
        if li >= 26:
            key_step[li - 26] = bool(fl & 4)
        fmts[li] = (d, bool(fl & 1), bool(fl & 2))
    FEATURES.update("X%d" % var[0] for _ in [0] if var[0])
    FEATURES.update("Y%d" % var[1] for _ in [0] if var[1])
    if v2:
        FEATURES.update(["travel"] if travel and max(var) >= 2 else [])
        FEATURES.update(["by-shape"] if any(by_shape) else [])
        FEATURES.update(["key-step"] if any(key_step) else [])
        FEATURES.update(["thumbnails"] if get.get(6) else [])
    # shapes (stream 0)
    tb = get.get(0, b"")
    shapes = []
    p = 0
    nshapes = 0
    if tb:
        nshapes, p = varint(tb, 0)
        if nshapes > 1 << 16:
            raise Bad("too many shapes")
    for _ in range(nshapes):
        ln, p = varint(tb, p)
        end = p + ln
        if end > len(tb):
            raise Bad("shape runs past the table")
        ops = []
        ended = False
        while p < end:
            if ended:
                raise Bad("shape continues after its end")
            op = tb[p]
            p += 1
            if op <= 2:
                ended = True
                ops.append((op,))
            elif op == 3:
                n, p = varint(tb, p)
                if p + n > end:
                    raise Bad("literal runs past its shape")
                ops.append((3, tb[p : p + n]))
                p += n
            elif op == 4:
                li = tb[p]
                p += 1
                if li >= 32 or fmts[li] is None:
                    raise Bad("number slot without a format")
                ops.append((4, li))
            elif op in (5, 6, 7):
                ops.append((op,))
            elif op == 8:
                m = tb[p]
                p += 1
                if m > 3:
                    raise Bad("bad mode in shape")
                ops.append((8, m))
            elif op == 9 and v2 and not ops:
                plen = tb[p]
                p += 1
                if plen > 16:
                    raise Bad("thumbnail line prefix too long")
                prefix = tb[p : p + plen]
                p += plen
                width, p = varint(tb, p)
                if width > 1 << 16 or width == 0:
                    raise Bad("thumbnail line width")
                if p + 1 != end or tb[p] not in (1, 2):
                    raise Bad("thumbnail shape without its line end")
                ops.append((9, prefix, width, b"\r\n" if tb[p] == 2 else b"\n"))
            else:
                raise Bad("bad shape opcode %d" % op)
        if not ended or p != end:
            raise Bad("shape without an end")
        has_e = any(o[0] == 4 and o[1] == LE for o in ops)
        shapes.append((ops, has_e))
    if p != len(tb):
        raise Bad("shape table has trailing bytes")
    # replay
    fmts = [f if f is not None else (0, False, False) for f in fmts]
    pred = Predictor(fmts, v2, var[0], var[1], key_step, travel)
    nums = Numbers(get[5]) if 5 in get else None
    letters = {}
    for sid, data in streams:
        if 16 <= sid <= 67:
            letters[sid] = [data, 0]
    last = {}  # (shape id, letter) -> last value (by shape)
    lines = get.get(1, b"")
    comments = get.get(2, b"")
    text = get.get(3, b"")
    thumbs = get.get(6, b"")
    lp = cp = tp = hp = 0
    out = bytearray()
    while lp < len(lines):
        sid, lp = varint(lines, lp)
        if sid >= len(shapes):
            raise Bad("shape id out of range")
        ops, has_e = shapes[sid]
        line_start = len(out)
        pred.line_start(has_e)
        line_last = {}
        for o in ops:
            op = o[0]
            if op == 3:
                out += o[1]
            elif op == 4:
                li = o[1]
                if nums is not None:
                    pv, e = pred.predict(li)
                    if li < 26 and by_shape[li] and (sid, li) in last:
                        pv = last[(sid, li)]
                    r = nums.decode(li + (0 if has_e else 32), e)
                    if li == LX and not pred.x_seen:
                        pred.x_hit = r == 0
                else:
                    st = letters.get((16 if has_e else 42) + li) if li < 26 else None
                    if st is None or st[1] >= len(st[0]):
                        raise Bad("number stream ends early")
                    u, st[1] = varint(st[0], st[1])
                    r = s64((u >> 1) ^ -(u & 1))
                    pv = pred.predict(li)[0]
                v = s64(pv + r)
                pred.update(li, v)
                if li < 26 and by_shape[li]:
                    line_last[li] = v
                write_num(out, v, fmts[li])
            elif op == 5:
                c, cp = take_text(comments, cp, "comment")
                pred.comment(c)
                out += c
            elif op == 6:
                t, tp = take_text(text, tp, "text")
                out += t
            elif op == 7:
                x = 0
                for ch in out[line_start:]:
                    x ^= ch
                out += b"*%d" % x
            elif op == 8:
                pred.mode(o[1])
            elif op == 9:
                n, hp = varint(thumbs, hp)
                if n == 0 or hp + n > len(thumbs):
                    raise Bad("thumbnail size")
                t = base64.b64encode(thumbs[hp : hp + n])
                hp += n
                _, prefix, width, nl = o
                pieces = [prefix + t[i : i + width] for i in range(0, len(t), width)]
                txt = nl.join(pieces)
                if len(out) + len(txt) > size:
                    raise Bad("decoded lines exceed the block size")
                out += txt
            elif op == 1:
                out += b"\n"
            elif op == 2:
                out += b"\r\n"
            if len(out) > size:
                raise Bad("decoded lines exceed the block size")
        pred.line_end(has_e)
        for li, v in line_last.items():
            last[(sid, li)] = v
    if nums is not None:
        nums.dec.finish()
    if cp != len(comments) or tp != len(text) or hp != len(thumbs) or any(st[1] != len(st[0]) for st in letters.values()):
        raise Bad("streams hold more values than the lines use")
    return bytes(out)


# ---- container (FORMAT.md 2, 3, 5) ------------------------------------------
def decode_file(g, embedded=False):
    """The container of both decoders: header, blocks, index, footer, with
    their CRC32s and fields. embedded=True (spec_decoder.py) also rejects a
    block the embedded profile does not write (7.3: model 3, or model 0
    with one stored stream 0)."""
    if g[:8] != b"\x89GCZ\r\n\x1a\n":
        raise Bad("not a .gcz")
    version = struct.unpack_from("<H", g, 8)[0]
    if version not in (1, 2):
        raise Bad("unsupported .gcz format version %d" % version)
    if zlib.crc32(g[:28]) != struct.unpack_from("<I", g, 28)[0]:
        raise Bad("header CRC")
    p = 32
    out = bytearray()
    entries = []
    models = set()
    codings = set()
    lines_before = 0
    while g[p : p + 4] == b"GCZB":
        hlen = struct.unpack_from("<I", g, p + 4)[0]
        h = g[p + 8 : p + 8 + hlen]
        q = 0
        fields = []
        for _ in range(6):
            v, q = varint(h, q)
            fields.append(v)
        n, doff, dsize, first_line, nlines, first_layer = fields
        first_z = h[q : q + 8]
        q += 8
        flags, q = varint(h, q)
        model = h[q]
        q += 1
        ns, q = varint(h, q)
        streams = []
        for _ in range(ns):
            sid, coding = h[q], h[q + 1]
            q += 2
            raw, q = varint(h, q)
            coded, q = varint(h, q)
            streams.append((sid, coding, raw, coded))
        q += 8  # xxh3
        if q != hlen:
            raise Bad("block header length")
        plen = sum(s[3] for s in streams)
        start = p + 8 + hlen
        end = start + plen
        if zlib.crc32(g[p:end]) != struct.unpack_from("<I", g, end)[0]:
            raise Bad("block %d CRC" % n)
        if n != len(entries) or doff != len(out) or first_line != lines_before:
            raise Bad("block order")
        if embedded and (model not in (0, 3) or len(streams) != 1 or streams[0][:2] != (0, 0)):
            raise Bad("block %d: not an embedded-profile block" % n)
        if model == 3:
            if len(streams) != 1 or streams[0][:2] != (0, 0):
                raise Bad("model 3 block must have one stored stream 0")
            data = decode_model3(bytes(g[start:end]), dsize)
        else:
            dec = []
            at = start
            for sid, coding, raw, coded in streams:
                codings.add(coding)
                dec.append((sid, decode_stream(coding, bytes(g[at : at + coded]), raw, dsize + 1)))
                at += coded
            if model == 0:
                if len(dec) != 1 or dec[0][0] != 0 or len(dec[0][1]) != dsize:
                    raise Bad("verbatim block must hold one stream of the block's size")
                data = dec[0][1]
            elif model in (1, 2):
                data = decode_columnar(dec, model == 2, dsize)
            else:
                raise Bad("unknown model %d" % model)
        if len(data) != dsize:
            raise Bad("block %d size" % n)
        models.add(model)
        entries.append((p, doff, first_line, dsize, nlines, first_layer, flags, first_z))
        out += data
        lines_before += nlines
        p = end + 4
    # index and footer
    if g[p : p + 4] != b"GCZI":
        raise Bad("index missing")
    count = struct.unpack_from("<I", g, p + 4)[0]
    if count != len(entries):
        raise Bad("index count")
    iend = p + 8 + 48 * count
    if zlib.crc32(g[p:iend]) != struct.unpack_from("<I", g, iend)[0]:
        raise Bad("index CRC")
    for i, e in enumerate(entries):
        f = struct.unpack_from("<QQQIIII", g, p + 8 + 48 * i)
        z = g[p + 8 + 48 * i + 40 : p + 8 + 48 * i + 48]
        if f != (e[0], e[1], e[2], e[3], e[4], e[5], e[6]) or z != e[7]:
            raise Bad("index entry %d differs from its block" % i)
    foot = g[iend + 4 :]
    if len(foot) != 40 or foot[32:] != b"\x89GCZEND\n":
        raise Bad("footer")
    if zlib.crc32(foot[:28]) != struct.unpack_from("<I", foot, 28)[0]:
        raise Bad("footer CRC")
    ioff, osize = struct.unpack_from("<QQ", foot, 0)
    if ioff != p or osize != len(out) or struct.unpack_from("<I", foot, 24)[0] != len(entries):
        raise Bad("footer fields")
    return bytes(out), len(entries), models, codings


def main():
    if zstandard is None:
        print("the Python package `zstandard` is missing")
        sys.exit(3)

    def decode(g):
        got, nb, models, codings = decode_file(g)
        return got, "%d blocks, models %s, codings %s, rans modes %s, %s" % (
            nb,
            sorted(models),
            sorted(codings),
            sorted(RANS_MODES),
            " ".join(sorted(FEATURES)),
        )

    run(decode)


if __name__ == "__main__":
    main()
