# gcz_sdcard: print .gcz files (lossless compressed G-code) with Klipper's
# virtual_sdcard, straight from the Pi's storage, kept compressed on disk.
#
# Install: link this file into ~/klipper/klippy/extras/, pip install the gcz
# wheel into Klipper's Python (~/klippy-env) and add a [gcz_sdcard] section
# beside [virtual_sdcard]. See integrations/klipper/README.md in the gcz
# repository.
#
# Design: this object does not replace Klipper's virtual_sdcard; it wraps the
# loaded one, so the printer object and its status keep the name
# "virtual_sdcard" that Moonraker, Mainsail and Fluidd read, and every command
# (M20-M27, SDCARD_PRINT_FILE, SDCARD_RESET_FILE) stays Klipper's own code.
# Three seams are touched, all on the virtual_sdcard object or its module:
#
#  - opening: Klipper's VirtualSD._load_file opens the chosen file with
#    io.open(fname, 'r', newline='') and takes its size from
#    seek(0, SEEK_END) / tell() (Klipper3d/klipper,
#    klippy/extras/virtual_sdcard.py). The module's `io` name is given an
#    `open` that hands back a gcz reader for names ending in .gcz and calls
#    the real io.open for everything else. So file_size is the decoded size.
#  - listing: get_file_list(check_subdirs=True), used by SDCARD_PRINT_FILE,
#    keeps only the extensions of the module's VALID_GCODE_EXTS list
#    ('gcode', 'g', 'gco'); "gcz" is added to it. The sizes it reports
#    (M20) are replaced by the decoded sizes for .gcz files.
#  - errors: _load_file turns every open failure into a bare "Unable to open
#    file"; for a .gcz that gcz refuses, the error is raised again naming the
#    file and gcz's own message.
#
# Text and positions: Klipper reads 8192 characters at a time from a text
# file, splits them on '\n' and advances file_position by len(line) + 1 per
# dispatched line; M26 S<n> sets file_position and the next start seeks
# there; get_status() reports file_position, file_size and progress =
# file_position / file_size (same file). Characters are counted, not bytes.
# The .gcz view here decodes the G-code as latin-1, one character per byte,
# so that every count Klipper makes is a byte offset of the decoded G-code:
# progress, M27, file_position saved by resume tools and M26 S are exact
# byte offsets of the original file, whatever the file holds. (Bytes above
# 0x7f, in practice only in comments, reach Klipper as latin-1 characters;
# comments are dropped by Klipper's G-code parser.)
#
# This file may be distributed under the terms of the MIT or Apache-2.0
# license, like the rest of gcz.

import io
import logging
import os
import sys

try:
    import gcz
except ImportError:  # reported as a config error by GczSDCard
    gcz = None

GCZ_EXT = "gcz"


def is_gcz_name(fname):
    return fname.lower().endswith("." + GCZ_EXT)


class GczTextFile:
    """The decoded G-code of a .gcz file as a read-only, seekable text file
    of one character per byte (latin-1): what Klipper's virtual_sdcard
    expects of the file it opens (read, seek, tell, close, name)."""

    def __init__(self, path, on_error=None):
        self.name = path
        self._reader = gcz.open(path)
        self._on_error = on_error

    def _failed(self, exc):
        if self._on_error is not None:
            self._on_error(self.name, exc)

    @property
    def size(self):
        return self._reader.size

    @property
    def closed(self):
        return self._reader.closed

    def readable(self):
        return True

    def seekable(self):
        return True

    def writable(self):
        return False

    def read(self, size=-1):
        try:
            data = self._reader.read(-1 if size is None else size)
        except gcz.GczError as e:
            self._failed(e)
            raise
        return data.decode("latin-1")

    def readline(self, size=-1):
        try:
            data = self._reader.readline(-1 if size is None else size)
        except gcz.GczError as e:
            self._failed(e)
            raise
        return data.decode("latin-1")

    def seek(self, offset, whence=io.SEEK_SET):
        try:
            return self._reader.seek(offset, whence)
        except gcz.GczError as e:
            self._failed(e)
            raise

    def tell(self):
        return self._reader.tell()

    def close(self):
        self._reader.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _IoWithGcz:
    """Stands for the `io` module inside virtual_sdcard's module: `open`
    of a .gcz name returns a gcz reader, everything else is the real io."""

    def __init__(self, real_io, opener):
        self._gcz_real_io = real_io
        self._gcz_opener = opener

    def open(self, file, mode="r", *args, **kwargs):
        if isinstance(file, str) and is_gcz_name(file) and "r" in mode \
                and not any(c in mode for c in "wax+"):
            return self._gcz_opener(file, mode)
        return self._gcz_real_io.open(file, mode, *args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._gcz_real_io, name)


class GczSDCard:
    def __init__(self, config):
        self.printer = config.get_printer()
        if gcz is None:
            raise config.error(
                "gcz_sdcard: the Python package gcz is not installed in"
                " Klipper's Python (%s); install the gcz wheel with that"
                " interpreter's pip" % (sys.executable,))
        self.gcode = self.printer.lookup_object("gcode")
        self.vsd = self.printer.load_object(config, "virtual_sdcard")
        mod = sys.modules.get(type(self.vsd).__module__)
        exts = getattr(mod, "VALID_GCODE_EXTS", None)
        if (mod is None or not isinstance(exts, list)
                or not hasattr(mod, "io")
                or not callable(getattr(self.vsd, "_load_file", None))
                or not callable(getattr(self.vsd, "get_file_list", None))):
            raise config.error(
                "gcz_sdcard: this Klipper's virtual_sdcard is not one"
                " gcz_sdcard supports (it needs VALID_GCODE_EXTS, io.open in"
                " _load_file and get_file_list, as in Klipper v0.12 and"
                " later)")
        self._sizes = {}
        self._open_error = None
        if GCZ_EXT not in exts:
            exts.append(GCZ_EXT)
        if not isinstance(mod.io, _IoWithGcz):
            mod.io = _IoWithGcz(mod.io, self._open_gcz)
        self._orig_get_file_list = self.vsd.get_file_list
        self._orig_load_file = self.vsd._load_file
        self.vsd.get_file_list = self.get_file_list
        self.vsd._load_file = self._load_file
        logging.info("gcz_sdcard: virtual_sdcard prints .gcz files")

    # opening -------------------------------------------------------------

    def _open_gcz(self, path, mode):
        try:
            if "b" in mode:
                return gcz.open(path)
            return GczTextFile(path, on_error=self._report_read_error)
        except (gcz.GczError, OSError) as e:
            self._open_error = e
            raise

    def _report_read_error(self, path, exc):
        # A damaged block is found when it is decoded: by the seek to the
        # end in _load_file (the last block), or by a read while printing;
        # virtual_sdcard's print loop then logs the failed read and stops,
        # leaving the print paused. Say why on the console too.
        self._open_error = exc
        msg = "gcz_sdcard: %s: %s" % (os.path.basename(path), exc)
        logging.error(msg)
        self.gcode.respond_raw("!! " + msg)

    def _load_file(self, gcmd, filename, *args, **kwargs):
        self._open_error = None
        try:
            return self._orig_load_file(gcmd, filename, *args, **kwargs)
        except self.gcode.error:
            err = self._open_error
            if err is None:
                raise
            raise gcmd.error("Unable to open file %s: %s" % (filename, err))
        finally:
            self._open_error = None

    # listing -------------------------------------------------------------

    def _decoded_size(self, path, disk_size):
        # The index gives the size without decoding; cached per file
        # (mtime, size) since SDCARD_PRINT_FILE lists the whole tree.
        try:
            st = os.stat(path)
        except OSError:
            return disk_size
        key = (st.st_mtime_ns, st.st_size)
        hit = self._sizes.get(path)
        if hit is not None and hit[0] == key:
            return hit[1]
        try:
            with gcz.open(path) as r:
                size = r.size
        except (gcz.GczError, OSError) as e:
            logging.info("gcz_sdcard: listing size: %s", e)
            size = disk_size
        self._sizes[path] = (key, size)
        return size

    def get_file_list(self, *args, **kwargs):
        files = self._orig_get_file_list(*args, **kwargs)
        dname = self.vsd.sdcard_dirname
        if len(self._sizes) > 4096:
            self._sizes.clear()
        out = []
        for fname, fsize in files:
            if is_gcz_name(fname):
                fsize = self._decoded_size(os.path.join(dname, fname), fsize)
            out.append((fname, fsize))
        return out


def load_config(config):
    return GczSDCard(config)
