"""OctoPrint-Gcz: upload a ``.gcz`` (gcz's lossless compressed G-code) to
OctoPrint and print it.

What it does:

- registers ``.gcz`` as a G-code extension (hook
  ``octoprint.filemanager.extension_tree``), so the web UI's upload dialog
  and ``POST /api/files/local`` accept it and list it as printable G-code;
- decodes the upload as it is stored (hook
  ``octoprint.filemanager.preprocessor``), checking every checksum, so what
  lands in OctoPrint's uploads folder is the original G-code byte for byte,
  under the uploaded name. OctoPrint's own analysis (estimated print time,
  filament), the G-code viewer, progress, pause, resume and cancel then
  work as for any ``.gcode``. A damaged or foreign file is refused with
  HTTP 415 and gcz's message in ``octoprint.log``; nothing is stored.

Why not keep the file compressed on the Pi: OctoPrint's print job
(``octoprint.util.comm.PrintingGcodeFileInformation``) and its analysis
open the stored file by path with ``open()``; no plugin hook hands them
another file object, so printing from a compressed file would mean
replacing OctoPrint internals. The saving gcz brings to an OctoPrint user
is the upload over the network, which is where the file is compressed.
"""

from __future__ import annotations

import io
import logging
import os
import shutil
import tempfile

import gcz
from octoprint import UMASK
from octoprint.filemanager.storage import StorageError
from octoprint.filemanager.util import AbstractFileWrapper

__plugin_name__ = "gcz"
__plugin_description__ = "Accepts .gcz uploads (lossless compressed G-code) and prints them"
__plugin_version__ = "0.1.0"
__plugin_license__ = "MIT OR Apache-2.0"
__plugin_pythoncompat__ = ">=3.9,<4"

_log = logging.getLogger("octoprint.plugins.gcz")


def extension_tree(*args, **kwargs):
    """``.gcz`` is G-code: OctoPrint lists it as printable machine code and
    runs its G-code analysis on it (on the decoded content, stored)."""
    return {"machinecode": {"gcode": ["gcz"]}}


def is_gcz(path: str) -> bool:
    return path.lower().endswith(".gcz")


class DecodedGcz(AbstractFileWrapper):
    """An uploaded ``.gcz`` that saves as its decoded G-code."""

    def __init__(self, filename: str, source: AbstractFileWrapper) -> None:
        AbstractFileWrapper.__init__(self, filename)
        self.source = source

    def _source_path(self):
        p = getattr(self.source, "path", None)
        return p if isinstance(p, str) and os.path.isfile(p) else None

    def save(self, path, permissions=None):
        src = self._source_path()
        spooled = None
        try:
            if src is None:
                # An upload held in memory or a stream: spool it beside the
                # destination (decoding reads the index at the file's end).
                fd, spooled = tempfile.mkstemp(
                    prefix=".gcz-upload-", dir=os.path.dirname(path) or "."
                )
                with os.fdopen(fd, "wb") as out:
                    shutil.copyfileobj(self.source.stream(), out)
                src = spooled
            try:
                st = gcz.decode(src, path)
            except gcz.GczError as e:
                _log.error("refused %s: %s", self.filename, e)
                raise StorageError(
                    f"{self.filename} is not a valid .gcz file: {e}",
                    code=StorageError.INVALID_FILE,
                    cause=e,
                )
            if permissions is None:
                permissions = self.DEFAULT_PERMISSIONS & ~UMASK
            os.chmod(path, permissions)
            _log.info(
                "stored %s decoded: %d bytes of G-code from %d bytes of .gcz",
                self.filename,
                st["original_size"],
                os.path.getsize(src),
            )
        finally:
            if spooled is not None:
                os.unlink(spooled)
            # A DiskFileWrapper that would have moved the upload into place
            # leaves nothing behind either.
            if getattr(self.source, "move", False) and self._source_path():
                os.unlink(self.source.path)

    def stream(self):
        src = self._source_path()
        if src is not None:
            return gcz.open(src)
        return io.BytesIO(gcz.decompress(self.source.stream().read()))


def preprocessor(path, file_object, links=None, printer_profile=None, allow_overwrite=False, *args, **kwargs):
    """Uploads named ``*.gcz`` are stored decoded; others pass through."""
    if not is_gcz(path):
        return file_object
    return DecodedGcz(file_object.filename, file_object)


__plugin_hooks__ = {
    "octoprint.filemanager.extension_tree": extension_tree,
    "octoprint.filemanager.preprocessor": preprocessor,
}
