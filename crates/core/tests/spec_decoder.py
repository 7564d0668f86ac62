#!/usr/bin/env python3
"""A second decoder of .gcz files written with `gcz encode --profile
embedded`, written from FORMAT.md (sections 2-5, 4.1 the range coder,
7.0, 7.3), not from the Rust code. spec_decoder_default.py beside it
decodes the default profile (models 0-2) and uses this file for model 3.

This file also holds what both decoders share, once: the notation of
section 4 (s64, b, clamp64, round_div), the varint, the range decoder of
4.1, the integer contexts of 4.2 and 7.3, and the pieces of the number
predictions and number writing that 7.1 and 7.3 state alike.

usage: spec_decoder.py FILE.gcz ORIGINAL   (exit 0 if the decoded bytes equal ORIGINAL)

The container (sections 2, 3, 5) is read by spec_decoder_default.py's
decode_file, the one container reader of both, told to accept only the
blocks the embedded profile writes. It checks what a decoder must: the
header, block and index CRC32s, the block and index fields, that the
range coder ends exactly, and the sizes; xxh3 is not checked (no xxh3 in
the standard library): the test compares the output with the original.
Model 0 blocks and the container need no `zstandard`.
"""
import math
import sys


class Bad(Exception):
    pass


# ---- notation (FORMAT.md 4, before 4.1) -------------------------------------
M64 = (1 << 64) - 1
M32 = 0xFFFFFFFF
I64_MIN = -(1 << 63)
I64_MAX = (1 << 63) - 1


def s64(v):
    """Wrapping i64: v mod 2^64 read as two's complement."""
    v &= M64
    return v - (1 << 64) if v >> 63 else v


def b(x):
    """FORMAT.md's b(x): 0 for 0, else 64 - leading_zeros(|x|)."""
    return abs(x).bit_length()


def clamp64(v):
    return I64_MIN if v < I64_MIN else I64_MAX if v > I64_MAX else v


def round_div(num, den):
    """round(num / den) exactly, half away from zero (7.1's and 7.3's s(h))."""
    q, r = divmod(abs(num), abs(den))
    if 2 * r >= abs(den):
        q += 1
    return q if (num >= 0) == (den > 0) else -q


def varint(buf, p):
    """The conventions' varint: LEB128, at most 10 bytes, value < 2^64."""
    v = 0
    shift = 0
    while True:
        if p >= len(buf):
            raise Bad("varint runs past the end")
        c = buf[p]
        p += 1
        v |= (c & 0x7F) << shift
        if not c & 0x80:
            if v > M64:
                raise Bad("varint overflows 64 bits")
            return v, p
        shift += 7
        if shift > 63:
            raise Bad("varint longer than 10 bytes")


# ---- 4.1 binary range decoder ----------------------------------------------
TOP = 1 << 24


def new_model():
    """A bit model (fast, slow): both P(0) = 1/2 in units of 2^-15."""
    return [16384, 16384]


class RangeDecoder:
    __slots__ = ("buf", "pos", "range", "code", "overrun", "n")

    def __init__(self, buf):
        if len(buf) < 4:
            raise Bad("range stream shorter than 4 bytes")
        self.buf = buf
        self.n = len(buf)
        self.code = int.from_bytes(buf[:4], "big")
        if self.code == M32:
            raise Bad("range coder start value out of range")
        self.pos = 4
        self.range = M32
        self.overrun = 0

    def _normalize(self):
        while self.range < TOP:
            self.range = (self.range << 8) & M32
            if self.pos < self.n:
                self.code = ((self.code << 8) | self.buf[self.pos]) & M32
                self.pos += 1
            else:
                self.code = (self.code << 8) & M32
                self.overrun += 1

    def bit(self, m):
        f, s = m
        bound = (self.range >> 15) * ((f + s) >> 1)
        if self.code >= bound:
            self.code -= bound
            self.range -= bound
            m[0] = f - (f >> 3)
            m[1] = s - (s >> 6)
            bit = 1
        else:
            self.range = bound
            m[0] = f + ((32768 - f) >> 3)
            m[1] = s + ((32768 - s) >> 6)
            bit = 0
        if self.range < TOP:
            self._normalize()
        return bit

    def tree(self, models, k):
        """A k-bit symbol through models[1 .. 2^k - 1], MSB first."""
        m = 1
        for _ in range(k):
            m = 2 * m + self.bit(models[m])
        return m - (1 << k)

    def direct(self, nbits):
        v = 0
        left = nbits
        while left > 0:
            n = min(left, 16)
            left -= n
            self.range >>= n
            c = min(self.code // self.range, (1 << n) - 1)
            self.code -= c * self.range
            v = (v << n) | c
            self._normalize()
        return v

    def finish(self):
        if self.overrun:
            raise Bad("range stream truncated")
        if self.code >= self.range:
            raise Bad("range coder state inconsistent")
        if self.pos != self.n:
            raise Bad("range stream has trailing bytes")


# ---- 4.2 integer model, and 7.3's int ---------------------------------------
class IntCtx:
    """One context of an integer model. 4.2 and 7.3 code an int the same
    way but give a context different m1/m2 sizes: 4.2 has m1[64],
    m2[128] indexed by k (top=63, the default); 7.3 has m1[24], m2[48]
    indexed by min(e, 23) (top=23)."""

    __slots__ = ("nz", "sign", "bucket", "m1", "m2", "top")

    def __init__(self, top=63):
        self.top = top
        self.nz = new_model()
        self.sign = new_model()
        self.bucket = [new_model() for _ in range(32)]
        self.m1 = [new_model() for _ in range(top + 1)]
        self.m2 = [new_model() for _ in range(2 * (top + 1))]

    def decode(self, dec):
        if not dec.bit(self.nz):
            return 0
        neg = dec.bit(self.sign)
        k = dec.tree(self.bucket, 5)  # floor(log2 |v|), escaped at 31
        if k == 31:
            k = min(31 + dec.direct(6), 63)
        mag = 1
        if k >= 1:
            c = min(k, self.top)
            b1 = dec.bit(self.m1[c])
            mag = 2 | b1
            if k >= 2:
                mag = (mag << 1) | dec.bit(self.m2[2 * c + b1])
                if k > 2:
                    mag = (mag << (k - 2)) | dec.direct(k - 2)
        return s64(-mag) if neg else s64(mag)


# ---- predictions and numbers shared by 7.1-7.3 ------------------------------
def best(scores):
    """The index of the lowest score (ties: the lowest index)."""
    j = 0
    for i in range(1, len(scores)):
        if scores[i] < scores[j]:
            j = i
    return j


def decay(scores, cands, d):
    """After a value that moved by d: s[i] - (s[i] >> 3) + 16 * b(d - c[i])."""
    for i, c in enumerate(cands):
        s = scores[i]
        scores[i] = s - (s >> 3) + 16 * b(s64(d - c))


def x_moves(h0, h1):
    """The X move candidates (7.1 variant 1, 7.3): [0, h0.x, -h1.x, h1.x]."""
    return [0, h0[0], s64(-h1[0]), h1[0]]


def push_move(hist, pos, start):
    """At a line end (7.1, 7.3): if d = pos - start (wrapping, per axis) is
    not (0, 0), it becomes hist[0] and hist[0] hist[1]. Returns whether it
    moved."""
    d = [s64(pos[0] - start[0]), s64(pos[1] - start[1])]
    if d == [0, 0]:
        return False
    hist[1] = hist[0]
    hist[0] = d
    return True


def slope(dx, h):
    """s(h) of 7.1 and 7.3: round(dx * h.y / h.x), clamped; 0 if h.x = 0."""
    if h[0] == 0 or dx == 0:
        return 0
    return clamp64(round_div(dx * h[1], h[0]))


def write_num(out, v, fmt):
    """Append v in format (D, fixed, omit_zero) as 7.1 writes a number."""
    d, fixed, omit = fmt
    if v < 0:
        out += b"-"
    a = abs(v)
    ip, fp = divmod(a, 10**d)
    nd = d
    if not fixed:
        while nd > 0 and fp % 10 == 0:
            fp //= 10
            nd -= 1
    if ip != 0 or nd == 0 or not omit:
        out += str(ip).encode()
    if nd > 0:
        out += b"." + str(fp).rjust(nd, "0").encode()


# ---- model 3 (FORMAT.md 7.3) ----------------------------------------------
X, Y, Z, E, F, G, Mc = 23, 24, 25, 4, 5, 6, 12


def decode_model3(stream, size):
    dec = RangeDecoder(stream)
    out = bytearray()
    if size == 0:
        dec.finish()
        return bytes(out)
    # symbols
    follow = [0] * 64
    prev_sym = 63
    cur = [0] * 32
    i = 0
    last = [0] * 32
    last_len = 0
    h1 = [new_model() for _ in range(64)]
    h2 = [new_model() for _ in range(64)]
    t = [new_model() for _ in range(64)]
    # strings
    ring = [0] * 2048
    n = 0
    table = [0] * 512
    mlen = 0
    mptr = 0
    mhit = [new_model() for _ in range(16)]
    order1 = [[new_model() for _ in range(256)] for _ in range(3)]
    tprev = 0x0A
    # numbers
    fmt = [(0, False, False)] * 26
    prev = [0] * 26
    alt = [0] * 26
    fbit = [new_model() for _ in range(26)]
    abit = [new_model() for _ in range(26)]
    ints = [IntCtx(23) for _ in range(17)]
    rel_xyz = rel_e = False
    pos = [0, 0]
    start = [0, 0]
    hist = [[0, 0], [0, 0]]
    xs = [0] * 4
    ys = [0] * 3
    x_seen = y_seen = False
    rate = [(0, 0)] * 16

    def cls(b):
        if 48 <= b <= 57 or b in (46, 45):
            return 1
        if 65 <= b <= 90 or 97 <= b <= 122:
            return 2
        return 0

    def text_byte():
        nonlocal n, mlen, mptr, tprev
        hit = False
        c = 0
        if mlen > 0:
            p = ring[mptr % 2048]
            if dec.bit(mhit[min(mlen, 15)]):
                c = p
                hit = True
        if not hit:
            c = dec.tree(order1[cls(tprev)], 8)
            mlen = 0
        ring[n % 2048] = c
        n = (n + 1) & 0xFFFFFFFF
        tprev = c
        if hit:
            mlen += 1
            mptr = (mptr + 1) & 0xFFFFFFFF
        if n >= 3:
            b1, b2, b3 = ring[(n - 1) % 2048], ring[(n - 2) % 2048], ring[(n - 3) % 2048]
            key = (((b3 << 16 | b2 << 8 | b1) * 0x9E3779B1) & 0xFFFFFFFF) >> 23
            if mlen == 0:
                d = ((n & 0xFFFF) - table[key]) & 0xFFFF
                if 1 <= d <= 2044:
                    q = (n - d) & 0xFFFFFFFF
                    if q >= 3 and all(ring[(q - k) % 2048] == bk for k, bk in ((1, b1), (2, b2), (3, b3))):
                        mptr = q
                        mlen = 1
            table[key] = n & 0xFFFF
        return c

    def string():
        s = bytearray()
        while True:
            c = text_byte()
            if c == 0x0A:
                return bytes(s)
            s.append(c)
            if len(out) + len(s) > size:
                raise Bad("string past the block size")

    def number(l):
        """Decode a number of letter l and append it to out."""
        nonlocal rel_xyz, rel_e, x_seen, y_seen
        d = fmt[l][0]
        if dec.bit(fbit[l]):
            nd = dec.direct(4)
            nfixed = dec.direct(1) == 1
            nomit = dec.direct(1) == 1
            for arr in (prev, alt):
                if nd > d:
                    arr[l] = s64(arr[l] * 10 ** (nd - d))
                elif nd < d:
                    v = arr[l]
                    q = abs(v) // 10 ** (d - nd)
                    arr[l] = q if v >= 0 else -q
            fmt[l] = (nd, nfixed, nomit)
            d = nd
        r = rel_xyz if l in (X, Y, Z) else (rel_e if l == E else False)
        old = prev[l]
        base = 0 if r else old
        pred = base
        cand = None
        length = 0
        slot = 0
        if l == X and not x_seen:
            cand = x_moves(hist[0], hist[1])
            j = best(xs)
            pred = s64(base + cand[j])
            k = j
        elif l == X:
            k = 0
        elif l == Y and not y_seen and s64(pos[0] - start[0]) != 0:
            dx = s64(pos[0] - start[0])
            cand = [0, slope(dx, hist[0]), slope(dx, hist[1])]
            j = best(ys)
            pred = s64(base + cand[j])
            k = 5 + j
        elif l == Y:
            k = 4
        elif l == E:
            dx = s64(pos[0] - start[0])
            dy = s64(pos[1] - start[1])
            length = math.isqrt(dx * dx + dy * dy)
            slot = ((prev[F] & M64) * 0x9E3779B97F4A7C15 & M64) >> 60
            rde, rlen = rate[slot]
            dp = 0
            if length > 0 and rlen > 0:
                dp = min((length * rde + rlen // 2) // rlen, (1 << 63) - 1)
            pred = s64(base + dp)
            k = 8 + (0 if length == 0 else (1 if b(dp) <= 7 else (2 if b(dp) <= 10 else 3)))
        else:
            k = {Z: 12, F: 13, G: 14, Mc: 15}.get(l, 16)
        v = None
        if l not in (X, Y, E) and not r and alt[l] != prev[l]:
            if dec.bit(abit[l]):
                v = alt[l]
        if v is None:
            v = s64(pred + ints[k].decode(dec))
        if cand is not None:
            dd = v if r else s64(v - old)
            decay(xs if l == X else ys, cand, dd)
        if v != prev[l]:
            alt[l] = prev[l]
        prev[l] = v
        unit = 10**d
        if l == X:
            pos[0] = s64(pos[0] + v) if r else v
            x_seen = True
        elif l == Y:
            pos[1] = s64(pos[1] + v) if r else v
            y_seen = True
        elif l == E:
            de = v if r else s64(v - old)
            if length > 0 and de > 0:
                rde, rlen = rate[slot]
                near = rlen > 0 and abs(de * rlen - rde * length) <= (rde * length) // 32
                small = all(x < (1 << 40) for x in (rde, de, rlen, length))
                rate[slot] = (rde + de, rlen + length) if near and small else (de, length)
        elif l == G:
            if v == s64(90 * unit):
                rel_xyz = rel_e = False
            elif v == s64(91 * unit):
                rel_xyz = rel_e = True
        elif l == Mc:
            if v == s64(82 * unit):
                rel_e = False
            elif v == s64(83 * unit):
                rel_e = True
        write_num(out, v, fmt[l])

    while True:
        p1 = follow[prev_sym]
        if dec.bit(h1[prev_sym]):
            s = p1
        else:
            p2 = last[i] if i < last_len else p1
            if p2 != p1 and dec.bit(h2[prev_sym]):
                s = p2
            else:
                s = dec.tree(t, 6)
        follow[prev_sym] = s
        if i < 32:
            cur[i] = s
        i += 1
        prev_sym = s
        if s <= 2:
            last = cur[:]
            last_len = min(i, 32)
            i = 0
            prev_sym = 63
            push_move(hist, pos, start)
            start = pos[:]
            x_seen = y_seen = False
        if s == 0:
            out += b"\n"
        elif s == 1:
            out += b"\r\n"
        elif s == 2:
            if len(out) != size:
                raise Bad("symbol 2 before the block is complete")
            break
        elif s == 3:
            out += b";" + string()
        elif s == 4:
            out += b" ;" + string()
        elif s == 5:
            st = string()
            if not st:
                raise Bad("empty text item")
            out += st
        elif 6 <= s <= 31:
            out += b" " + bytes([65 + s - 6])
            number(s - 6)
        elif 32 <= s <= 57:
            out += bytes([65 + s - 32])
            number(s - 32)
        else:
            raise Bad("unknown symbol %d" % s)
        if len(out) > size:
            raise Bad("decodes past the block size")
        if s in (0, 1) and len(out) == size:
            break
    dec.finish()
    return bytes(out)


# ---- command line -----------------------------------------------------------
def run(decode):
    """The command line of both decoders: decode(FILE.gcz bytes) gives
    (bytes, summary); exit 0 with "ok: N bytes, summary" if the bytes
    equal ORIGINAL, else 1 with the error or the first differing byte."""
    g = open(sys.argv[1], "rb").read()
    want = open(sys.argv[2], "rb").read()
    try:
        got, summary = decode(g)
    except Bad as e:
        print("decode error: %s" % e)
        sys.exit(1)
    if got != want:
        k = next((i for i in range(min(len(got), len(want))) if got[i] != want[i]), min(len(got), len(want)))
        print("MISMATCH at byte %d of %d/%d" % (k, len(got), len(want)))
        print("got  %r" % got[max(0, k - 80) : k + 40])
        print("want %r" % want[max(0, k - 80) : k + 40])
        sys.exit(1)
    print("ok: %d bytes, %s" % (len(got), summary))


def main():
    # The one container reader (FORMAT.md 2, 3, 5) is spec_decoder_default's,
    # which imports this file as the module spec_decoder; import it here,
    # not at the top (a cycle), and use that module's run so that it catches
    # the Bad the reader raises (this script itself runs as __main__).
    import spec_decoder
    from spec_decoder_default import decode_file

    def decode(g):
        got, nblocks, _models, _codings = decode_file(g, embedded=True)
        return got, "%d blocks" % nblocks

    spec_decoder.run(decode)


if __name__ == "__main__":
    main()
