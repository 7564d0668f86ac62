"""Tests of the gcz Python package against the repository's testdata and
the shared corpus: round trips, seeks checked against the plain file's
bytes, damaged files, threads and bounded memory.

Run from a checkout: ``pip install ./bindings/python pytest`` then
``pytest bindings/python/tests``. The corpus tests need
``../shared/corpus`` beside the checkout; they fail when it is missing and
``GCZ_REQUIRE_CORPUS=1`` (as in CI), and are skipped otherwise.
"""

from __future__ import annotations

import io
import os
import random
import subprocess
import sys
import threading
from pathlib import Path
from typing import List

import pytest

import gcz

ROOT = Path(__file__).resolve().parents[3]
TESTDATA = ROOT / "testdata"
CORPUS = ROOT.parent / "shared" / "corpus"

GCODE_SUFFIXES = {".gcode", ".gco", ".g", ".nc", ".txt"}


def sample_files() -> List[Path]:
    files = sorted(
        p for p in TESTDATA.rglob("*") if p.is_file() and p.suffix.lower() in GCODE_SUFFIXES
    )
    assert len(files) >= 5, f"testdata has only {len(files)} G-code files under {TESTDATA}"
    return files


def corpus_files() -> List[Path]:
    manifest = CORPUS / "MANIFEST.tsv"
    if not manifest.exists():
        if os.environ.get("GCZ_REQUIRE_CORPUS") == "1":
            pytest.fail(f"the corpus is required (GCZ_REQUIRE_CORPUS=1) but {manifest} is missing")
        pytest.skip(f"corpus absent ({manifest})")
    files = sorted(
        p
        for p in CORPUS.rglob("*")
        if p.is_file() and p.suffix.lower() in {".gcode", ".gco", ".g", ".nc"}
    )
    assert files, f"no G-code files under {CORPUS}"
    return files


def marker_offsets(data: bytes, marker: bytes) -> List[int]:
    """Byte offsets of the lines that start with `marker`."""
    out = []
    at = 0
    for line in data.splitlines(keepends=True):
        if line.startswith(marker):
            out.append(at)
        at += len(line)
    return out


@pytest.mark.parametrize("profile", ["default", "fast", "max", "embedded", "verbatim"])
def test_round_trip_every_testdata_file(tmp_path: Path, profile: str) -> None:
    for src in sample_files():
        data = src.read_bytes()
        dst = tmp_path / (src.name + ".gcz")
        st = gcz.encode(src, dst, profile=profile)
        assert st["original_size"] == len(data)
        assert st["encoded_size"] == dst.stat().st_size
        back = tmp_path / src.name
        gcz.decode(dst, back)
        assert back.read_bytes() == data, src
        assert gcz.verify(dst)["original_size"] == len(data)
        with gcz.open(dst) as f:
            assert f.size == len(data)
            assert f.read() == data
            assert f.read() == b""
        assert gcz.decompress(gcz.compress(data, profile=profile)) == data


def test_lines_iteration_and_text_mode(tmp_path: Path) -> None:
    for src in sample_files():
        data = src.read_bytes()
        dst = tmp_path / "x.gcz"
        gcz.encode(src, dst, block_size=4096)
        with gcz.open(dst) as f:
            lines = list(f)
            assert lines == data.splitlines(keepends=True), src
            assert f.lines == len(lines)
        with gcz.open(dst) as f:
            assert [f.readline(7) for _ in range(3)] == _readline_limited(data, 7, 3)
        if data.isascii():
            with io.TextIOWrapper(gcz.open(dst), encoding="ascii", newline="") as t:
                assert t.read() == data.decode("ascii")


def _readline_limited(data: bytes, limit: int, n: int) -> List[bytes]:
    ref = io.BytesIO(data)
    return [ref.readline(limit) for _ in range(n)]


def test_seek_and_read_match_the_plain_file(tmp_path: Path) -> None:
    rng = random.Random(20261222)
    for src in sample_files():
        data = src.read_bytes()
        dst = tmp_path / "x.gcz"
        # Small blocks: seeks cross many blocks.
        st = gcz.encode(src, dst, block_size=2048)
        assert st["blocks"] > 1 or len(data) < 4096
        with gcz.open(dst) as f:
            assert f.seekable() and f.readable() and not f.writable()
            for _ in range(60):
                at = rng.randrange(0, len(data) + 1)
                n = rng.randrange(0, 5000)
                assert f.seek(at) == at
                assert f.read(n) == data[at : at + n]
                assert f.tell() == min(at + n, len(data))
            # whence: from the end and from here
            assert f.seek(-10, io.SEEK_END) == len(data) - 10
            assert f.read() == data[-10:]
            f.seek(5)
            assert f.seek(7, io.SEEK_CUR) == 12
            assert f.read(3) == data[12:15]
            # readinto
            f.seek(100)
            buf = bytearray(64)
            assert f.readinto(buf) == len(data[100:164])
            assert bytes(buf[: len(data[100:164])]) == data[100:164]
            # past the end: reads nothing
            assert f.seek(len(data) + 50) == len(data) + 50
            assert f.read(10) == b""
            with pytest.raises(gcz.GczError):
                f.seek(-1)


def test_seek_line_matches_the_plain_file(tmp_path: Path) -> None:
    rng = random.Random(7)
    for src in sample_files():
        data = src.read_bytes()
        starts = [0]
        for i, c in enumerate(data):
            if c == 0x0A and i + 1 < len(data):
                starts.append(i + 1)
        dst = tmp_path / "x.gcz"
        gcz.encode(src, dst, block_size=2048)
        with gcz.open(dst) as f:
            for n in [0, len(starts) - 1] + [rng.randrange(len(starts)) for _ in range(30)]:
                assert f.seek_line(n) == starts[n], (src, n)
                assert f.position()["line"] == n
                expect = data[starts[n] :].split(b"\n", 1)[0]
                assert f.readline().rstrip(b"\n") == expect
            with pytest.raises(gcz.GczError):
                f.seek_line(len(starts) + 5)


def test_seek_layer_lands_on_prusaslicer_layer_changes(tmp_path: Path) -> None:
    # PrusaSlicer writes ";LAYER_CHANGE" before every layer: layer k (1-based,
    # FORMAT.md section 6) starts at the k-th of those lines.
    files = [p for p in sample_files() if p.name.startswith("prusa_")]
    assert files
    for src in files:
        data = src.read_bytes()
        changes = marker_offsets(data, b";LAYER_CHANGE")
        assert len(changes) >= 3
        for block_size in (2048, 1 << 21):
            dst = tmp_path / "x.gcz"
            gcz.encode(src, dst, block_size=block_size)
            with gcz.open(dst) as f:
                assert f.layers == len(changes) + 1
                assert f.seek_layer(0) == 0
                for k, at in enumerate(changes, start=1):
                    assert f.seek_layer(k) == at, (src, k)
                    assert f.readline() == b";LAYER_CHANGE\n"
                with pytest.raises(gcz.GczError):
                    f.seek_layer(len(changes) + 1)


def test_info_reports_the_file(tmp_path: Path) -> None:
    src = TESTDATA / "prusa_box10_grid.gcode"
    data = src.read_bytes()
    dst = tmp_path / "box.gcz"
    gcz.encode(src, dst, block_size=4096)
    i = gcz.info(dst)
    assert i["original_bytes"] == len(data)
    assert i["stored_bytes"] == dst.stat().st_size
    assert i["lines"] == data.count(b"\n")
    assert i["layers"] == len(marker_offsets(data, b";LAYER_CHANGE"))
    assert i["blocks"] == len(i["block_list"]) > 1
    assert i["generator"].startswith("PrusaSlicer")


def damaged_copies(gcz_bytes: bytes) -> List[bytes]:
    rng = random.Random(99)
    out = [b"", gcz_bytes[:3], gcz_bytes[: len(gcz_bytes) // 2], gcz_bytes[:-1]]
    for _ in range(40):
        b = bytearray(gcz_bytes)
        b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        out.append(bytes(b))
    return out


def test_damaged_files_raise_gcz_errors_and_leave_nothing(tmp_path: Path) -> None:
    src = TESTDATA / "prusa_box10_grid.gcode"
    good = gcz.compress(src.read_bytes(), block_size=4096)
    named_block = 0
    for n, bad in enumerate(damaged_copies(good)):
        p = tmp_path / f"bad{n}.gcz"
        p.write_bytes(bad)
        with pytest.raises(gcz.GczError) as e:
            gcz.verify(p)
        assert str(p) in str(e.value)
        if e.value.block is not None:
            named_block += 1
            assert f"block {e.value.block}" in str(e.value)
        out = tmp_path / f"out{n}"
        with pytest.raises(gcz.GczError):
            gcz.decode(p, out)
        assert not out.exists()
        with pytest.raises(gcz.GczError):
            gcz.decompress(bad)
        # The reader fails at open or when it reaches the damage, never
        # with anything but GczError.
        with pytest.raises(gcz.GczError):
            with gcz.open(p) as f:
                while f.read(4096):
                    pass
    assert named_block > 10, "most bit flips land in a block, and the error names it"
    assert not [x for x in tmp_path.iterdir() if x.name.startswith(".gcz-tmp-")]


def test_os_errors_and_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        gcz.open(tmp_path / "missing.gcz")
    with pytest.raises(FileNotFoundError):
        gcz.encode(tmp_path / "missing.gcode", tmp_path / "x.gcz")
    assert not (tmp_path / "x.gcz").exists()
    with pytest.raises(gcz.GczError):
        gcz.open(TESTDATA / "prusa_box10_grid.gcode")  # not a .gcz
    with pytest.raises(ValueError):
        gcz.encode(TESTDATA / "prusa_box10_grid.gcode", tmp_path / "x.gcz", profile="best")
    with pytest.raises(ValueError):
        gcz.decode(tmp_path / "name.gcode")  # no .gcz suffix to strip
    f = gcz.open(gcz_file(tmp_path))
    f.close()
    assert f.closed
    with pytest.raises(ValueError):
        f.read(1)


def gcz_file(tmp_path: Path) -> Path:
    dst = tmp_path / "box.gcode.gcz"
    gcz.encode(TESTDATA / "prusa_box10_grid.gcode", dst, block_size=4096)
    return dst


def test_default_names(tmp_path: Path) -> None:
    src = tmp_path / "box.gcode"
    src.write_bytes((TESTDATA / "prusa_box10_grid.gcode").read_bytes())
    gcz.encode(src)
    assert (tmp_path / "box.gcode.gcz").exists()
    src.unlink()
    gcz.decode(tmp_path / "box.gcode.gcz")
    assert src.read_bytes() == (TESTDATA / "prusa_box10_grid.gcode").read_bytes()


def test_threads_share_nothing_but_the_file(tmp_path: Path) -> None:
    src = TESTDATA / "prusa_torus_gyroid.gcode"
    data = src.read_bytes()
    dst = tmp_path / "t.gcz"
    gcz.encode(src, dst, block_size=2048)
    errors: List[BaseException] = []

    def own_reader(seed: int) -> None:
        try:
            rng = random.Random(seed)
            with gcz.open(dst) as f:
                for _ in range(200):
                    at = rng.randrange(len(data))
                    f.seek(at)
                    assert f.read(300) == data[at : at + 300]
        except BaseException as e:  # reported below
            errors.append(e)

    ts = [threading.Thread(target=own_reader, args=(i,)) for i in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not errors, errors

    # One reader shared by threads: every call is whole (a lock), so the
    # chunks are disjoint and together are the file.
    shared = gcz.open(dst)
    got: List[bytes] = []
    lock = threading.Lock()

    def drain() -> None:
        while True:
            b = shared.read(1000)
            if not b:
                return
            with lock:
                got.append(b)

    ts = [threading.Thread(target=drain) for _ in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert sum(len(b) for b in got) == len(data)
    assert sorted(got) == sorted(data[i : i + 1000] for i in range(0, len(data), 1000))


def test_the_gil_is_released_while_coding() -> None:
    # A synthetic 8 MB print: while another thread compresses and
    # decompresses it, this thread keeps running Python code. With the GIL
    # held through the call it would not run at all until the call ended.
    lines = [b"G1 X%d.%03d Y%d.%03d E%d.%05d\n" % (i % 200, i % 997, i % 180, i % 991, i, i % 99991) for i in range(300_000)]
    data = b";LAYER_CHANGE\nG1 Z0.2\n" + b"".join(lines)
    done = threading.Event()
    out: List[bytes] = []

    def work() -> None:
        out.append(gcz.decompress(gcz.compress(data)))
        done.set()

    t = threading.Thread(target=work)
    ticks = 0
    t.start()
    while not done.is_set():
        ticks += 1
        done.wait(0.001)
    t.join()
    assert out[0] == data
    assert ticks > 20, f"the main thread ran only {ticks} times while gcz worked"


def test_corpus_round_trips_through_the_reader(tmp_path: Path) -> None:
    files = corpus_files()
    rng = random.Random(3)
    for src in files:
        data = src.read_bytes()
        dst = tmp_path / "c.gcz"
        gcz.encode(src, dst)
        with gcz.open(dst) as f:
            h = bytearray()
            while True:
                b = f.read(1 << 16)
                if not b:
                    break
                h += b
            assert bytes(h) == data, src
            for _ in range(5):
                at = rng.randrange(len(data) + 1)
                f.seek(at)
                assert f.read(4096) == data[at : at + 4096], src


# Peak RSS of the child itself: VmHWM (ru_maxrss would carry the parent's
# peak across fork and exec).
READ_ALL = """
import sys, gcz
n = 0
if sys.argv[2] == "read":
    with gcz.open(sys.argv[1]) as f:
        for line in f:
            n += len(line)
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0]
print(n, hwm.split()[1])
"""


def peak_rss_kib(path: Path, mode: str) -> "tuple[int, int]":
    out = subprocess.run(
        [sys.executable, "-c", READ_ALL, str(path), mode],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    ).stdout.split()
    return int(out[0]), int(out[1])


def test_memory_stays_bounded_on_a_large_file(tmp_path: Path) -> None:
    # The largest corpus file six times over (a G-code file may be
    # concatenated): several times the bound below, so a reader that held
    # the decoded file would fail.
    src = max(corpus_files(), key=lambda p: p.stat().st_size)
    big = tmp_path / "big.gcode"
    with big.open("wb") as w:
        for _ in range(6):
            w.write(src.read_bytes())
    size = big.stat().st_size
    dst = tmp_path / "big.gcz"
    gcz.encode(big, dst)
    big.unlink()
    n, read_kib = peak_rss_kib(dst, "read")
    _, idle_kib = peak_rss_kib(dst, "idle")
    assert n == size
    grew_mib = (read_kib - idle_kib) / 1024
    bound_mib = 24  # one 2 MiB block, its streams and zstd's window
    assert size > 3 * bound_mib * 2**20
    print(f"peak RSS: {read_kib} KiB reading, {idle_kib} KiB idle, {size} bytes")
    assert grew_mib < bound_mib, (
        f"reading {size} bytes line by line took {grew_mib:.1f} MiB above an idle interpreter"
    )
