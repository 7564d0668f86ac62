"""gcz: lossless G-code compression.

A ``.gcz`` file holds a G-code file byte for byte, several times smaller
than xz or Prusa's binary G-code. This package encodes and decodes them,
inspects them, and reads them as binary file objects over the *decoded*
G-code, one block in memory at a time, seeking through the file's index::

    import gcz

    gcz.encode("part.gcode", "part.gcode.gcz")
    with gcz.open("part.gcode.gcz") as f:
        f.seek_layer(10)          # the first line of layer 10
        for line in f:            # bytes, b"\\n" included
            ...

The work is done in Rust (the ``gcz-codec`` and ``gcz-stream`` crates) with
the GIL released. Damage, truncation, a file that is not a ``.gcz`` and a
seek beyond the file raise :class:`GczError` (a ``ValueError``; its
``block`` attribute names the damaged block when there is one); failures of
the operating system raise ``OSError`` with the path.
"""

from __future__ import annotations

import io
import json
import os
from typing import Any, Dict, Optional, Union

from . import _gcz
from ._gcz import GczError

__all__ = [
    "GczError",
    "GczReader",
    "compress",
    "decode",
    "decompress",
    "encode",
    "info",
    "open",
    "verify",
]

PathLike = Union[str, "os.PathLike[str]"]


def encode(
    src: PathLike,
    dst: Optional[PathLike] = None,
    *,
    profile: str = "default",
    level: int = 3,
    block_size: Optional[int] = None,
    threads: Optional[int] = None,
) -> Dict[str, int]:
    """Compresses the G-code file ``src`` to ``dst`` (default: ``src + ".gcz"``).

    ``profile`` is ``"default"`` (the best ratio, for hosts and print
    servers), ``"embedded"`` (files a printer board decodes in 32 KiB of
    RAM) or ``"verbatim"`` (zstd only, no G-code model). ``level`` is the
    zstd level of the text streams (1..22). The output is written through a
    temporary file: on failure nothing is left at ``dst``; an existing
    ``dst`` is replaced. Returns the sizes, block, line and layer counts.
    """
    if dst is None:
        dst = os.fspath(src) + ".gcz"
    return _gcz.encode(src, dst, profile, level, block_size, threads)


def decode(
    src: PathLike, dst: Optional[PathLike] = None, *, threads: Optional[int] = None
) -> Dict[str, int]:
    """Restores the original of the ``.gcz`` file ``src`` to ``dst``.

    The default ``dst`` is ``src`` without ``.gcz``. Every checksum is
    checked; on any error nothing is left at ``dst``.
    """
    if dst is None:
        s = os.fspath(src)
        if not s.endswith(".gcz") or len(s) == 4:
            raise ValueError(f"{s} does not end in .gcz; name the output")
        dst = s[:-4]
    return _gcz.decode(src, dst, threads)


def verify(path: PathLike, *, threads: Optional[int] = None) -> Dict[str, int]:
    """Decodes ``path`` and checks every checksum, writing nothing.

    Returns ``{"original_size": ..., "blocks": ...}``; raises
    :class:`GczError` naming the first damaged place.
    """
    return _gcz.verify(path, threads)


def info(path: PathLike) -> Dict[str, Any]:
    """What ``gcz info --json`` reports: sizes, ratio, blocks, lines,
    layers, layer rule, generator, content checksum, per-stream totals and
    the block list."""
    result: Dict[str, Any] = json.loads(_gcz.info_json(path))
    return result


def compress(
    data: bytes, *, profile: str = "default", level: int = 3, block_size: Optional[int] = None
) -> bytes:
    """Compresses G-code held in memory; see :func:`encode` for the options."""
    return _gcz.compress(data, profile, level, block_size)


def decompress(data: bytes) -> bytes:
    """Restores G-code from a ``.gcz`` held in memory, checking every checksum."""
    return _gcz.decompress(data)


class GczReader(io.BufferedIOBase):
    """A binary, seekable, read-only file object over a ``.gcz`` file's
    decoded G-code. Made by :func:`open`.

    Memory stays at about one block (2 MiB by default, 8 KiB for the
    embedded profile) whatever the file's size. ``seek`` goes through the
    file's index and decodes only the block holding the target. Offsets are
    those of the original G-code file, so a byte position saved while
    printing (Marlin's ``sdpos``, Klipper's ``file_position``) resumes at
    the same place.
    """

    def __init__(self, path: PathLike) -> None:
        super().__init__()
        self.name = os.fspath(path)
        self._r = _gcz.Reader(path)

    # io.IOBase -----------------------------------------------------------

    def readable(self) -> bool:
        self._check_open()
        return True

    def seekable(self) -> bool:
        self._check_open()
        return True

    def writable(self) -> bool:
        self._check_open()
        return False

    def close(self) -> None:
        r = getattr(self, "_r", None)  # absent when __init__ failed
        if r is not None and not self.closed:
            r.close()
        super().close()

    def _check_open(self) -> None:
        if self.closed:
            raise ValueError("I/O operation on closed file.")

    # reading -------------------------------------------------------------

    def read(self, size: Optional[int] = -1) -> bytes:
        self._check_open()
        return self._r.read(-1 if size is None else size)

    def read1(self, size: int = -1) -> bytes:
        return self.read(size)

    def readinto(self, b: Any) -> int:
        self._check_open()
        view = memoryview(b).cast("B")
        data = self._r.read(len(view))
        n = len(data)
        view[:n] = data
        return n

    def readinto1(self, b: Any) -> int:
        return self.readinto(b)

    def readline(self, size: Optional[int] = -1) -> bytes:
        self._check_open()
        return self._r.readline(-1 if size is None else size)

    # positions -----------------------------------------------------------

    def tell(self) -> int:
        self._check_open()
        return self._r.tell()

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        self._check_open()
        return self._r.seek(offset, whence)

    def seek_layer(self, n: int) -> int:
        """Moves to the first line of layer ``n`` (layer 0 is the start
        G-code, layer 1 the first printed layer) and returns its offset."""
        self._check_open()
        return self._r.seek_layer(n)

    def seek_line(self, n: int) -> int:
        """Moves to the start of line ``n`` (0-based) and returns its offset."""
        self._check_open()
        return self._r.seek_line(n)

    def position(self) -> Dict[str, int]:
        """Where the reader stands: ``block``, ``offset_in_block``,
        ``offset``, 0-based ``line`` and ``layer`` of the next byte."""
        self._check_open()
        return self._r.position()

    @property
    def size(self) -> int:
        """Size of the decoded G-code in bytes (from the index)."""
        self._check_open()
        return self._r.size

    @property
    def lines(self) -> int:
        """Number of lines of the decoded G-code (decodes the last block)."""
        self._check_open()
        return self._r.lines

    @property
    def layers(self) -> int:
        """Number of layers, the start G-code (layer 0) included."""
        self._check_open()
        return self._r.layers

    def __repr__(self) -> str:
        state = "closed" if self.closed else f"at {self._r.tell()}"
        return f"<gcz.GczReader {self.name!r} {state}>"


def open(path: PathLike) -> GczReader:  # noqa: A001 - the file-object idiom
    """Opens a ``.gcz`` file for reading its decoded G-code (binary mode).

    Wrap it in ``io.TextIOWrapper(gcz.open(p), encoding="utf-8")`` for text.
    """
    return GczReader(path)
