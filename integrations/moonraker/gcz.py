"""Moonraker component ``gcz``: a ``.gcz`` (gcz's lossless compressed
G-code) uploaded to the ``gcodes`` root becomes the printable G-code file
beside it, with Moonraker's metadata, as ``.ufp`` uploads do.

Install (Moonraker loads components from its own package)::

    pip install ./bindings/python                       # in Moonraker's venv
    ln -s "$PWD/integrations/moonraker/gcz.py" ~/moonraker/moonraker/components/gcz.py

and add a ``[gcz]`` section to ``moonraker.conf``; restart Moonraker.

What it does: Moonraker stores an upload whose extension it does not know
as it is and announces it (``file_manager:filelist_changed``, action
``create_file``). For a ``*.gcz`` in ``gcodes`` this component decodes it,
off the event loop, with ``gcz.decode`` (every checksum checked, the
output written to a temporary file and renamed) to the same path without
``.gcz`` (``part.gcode.gcz`` -> ``part.gcode``; ``part.gcz`` ->
``part.gcode``), then removes the ``.gcz`` (``keep_gcz: True`` keeps it).
Moonraker's file watcher sees the new G-code file and runs its metadata
extraction (estimated time, filament, layers, thumbnails) as for an
uploaded ``.gcode``. A damaged ``.gcz`` is left as it is and the error,
naming the damaged block, goes to ``moonraker.log``; nothing printable
appears.

Options (``[gcz]``):

- ``keep_gcz`` (default ``False``): keep the ``.gcz`` after decoding.
"""

from __future__ import annotations

import logging
import os
from typing import Any, Dict

import gcz

GCODE_EXTS = (".gcode", ".g", ".gco", ".nc")


def decoded_name(path: str) -> str:
    """``part.gcode.gcz`` -> ``part.gcode``, ``part.gcz`` -> ``part.gcode``."""
    stem = path[: -len(".gcz")]
    return stem if stem.lower().endswith(GCODE_EXTS) else stem + ".gcode"


class Gcz:
    def __init__(self, config: Any) -> None:
        self.server = config.get_server()
        self.keep_gcz = config.getboolean("keep_gcz", False)
        self.server.register_event_handler(
            "file_manager:filelist_changed", self._on_filelist_changed
        )

    async def _on_filelist_changed(self, info: Dict[str, Any]) -> None:
        item = info.get("item") or {}
        path = item.get("path", "")
        if (
            info.get("action") != "create_file"
            or item.get("root") != "gcodes"
            or not path.lower().endswith(".gcz")
        ):
            return
        fm = self.server.lookup_component("file_manager")
        root = fm.get_directory("gcodes")
        src = os.path.join(root, path)
        dst = os.path.join(root, decoded_name(path))
        if not os.path.isfile(src):
            return
        loop = self.server.get_event_loop()
        try:
            st = await loop.run_in_thread(gcz.decode, src, dst)
        except (gcz.GczError, OSError) as e:
            logging.error(f"gcz: {path} not decoded: {e}")
            return
        logging.info(
            f"gcz: {path} ({os.path.getsize(src)} bytes) decoded to "
            f"{decoded_name(path)} ({st['original_size']} bytes)"
        )
        if not self.keep_gcz:
            os.remove(src)


def load_component(config: Any) -> Gcz:
    return Gcz(config)
