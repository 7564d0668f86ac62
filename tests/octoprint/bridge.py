#!/usr/bin/env python3
"""Bridge OctoPrint's VirtualPrinter to a pseudo-terminal, so that a real
serial sender (`gcz send --port <pty>`) can talk to it.

Prints the pty path on the first line of stdout, then relays bytes until
killed. Every command VirtualPrinter goes on to execute (after its line
number and checksum checks) is appended to --log, one per line.

VirtualPrinter is instantiated the way OctoPrint's virtual_printer plugin
does it (`VirtualPrinter(settings, printer_profile_manager, data_folder, ...)`),
with a minimal settings object holding the plugin's defaults plus overrides.
Its default simulated errors ("100:resend", "105:resend_with_timeout",
"110:missing_lineno", "115:checksum_mismatch") stay on.
"""

import argparse
import json
import os
import sys
import tempfile
import threading
import tty

from serial import SerialTimeoutException

from octoprint.plugins.virtual_printer import VirtualPrinterPlugin
from octoprint.plugins.virtual_printer import virtual


class Settings:
    """The part of OctoPrint's plugin settings API VirtualPrinter uses."""

    def __init__(self, values, basefolder):
        self._values = values
        self._basefolder = basefolder

    def global_get_basefolder(self, name, **kwargs):
        path = os.path.join(self._basefolder, name)
        os.makedirs(path, exist_ok=True)
        return path

    def get(self, path, merged=False, **kwargs):
        v = self._values
        for p in path:
            if not isinstance(v, dict) or p not in v:
                return None
            v = v[p]
        return v

    def get_int(self, path, **kwargs):
        v = self.get(path)
        return None if v is None else int(v)

    def get_float(self, path, **kwargs):
        v = self.get(path)
        return None if v is None else float(v)

    def get_boolean(self, path, **kwargs):
        return bool(self.get(path))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--log", required=True, help="file receiving executed commands")
    ap.add_argument("--set", action="append", default=[],
                    help="override a setting: key=JSON (e.g. okAfterResend=true)")
    args = ap.parse_args()

    values = VirtualPrinterPlugin().get_settings_defaults()
    values["enabled"] = True
    for s in args.set:
        k, v = s.split("=", 1)
        values[k] = json.loads(v)

    log = open(args.log, "w", buffering=1)
    real_regex = virtual.VirtualPrinter.command_regex

    class Recording:
        """Wraps VirtualPrinter.command_regex: sees each command it runs."""

        def match(self, data):
            log.write(data.strip() + "\n")
            return real_regex.match(data)

        def __getattr__(self, name):
            return getattr(real_regex, name)

    virtual.VirtualPrinter.command_regex = Recording()

    class NoPlugins:
        """OctoPrint's plugin manager, with no plugin hooks installed."""

        def get_hooks(self, name):
            return {}

    # VirtualPrinter asks OctoPrint's plugin manager for custom action hooks.
    virtual.plugin_manager = lambda: NoPlugins()

    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)

    data_folder = tempfile.mkdtemp(prefix="gcz-virtual-printer-")
    seriallog = None
    if os.environ.get("GCZ_BRIDGE_SERIALLOG"):
        import logging
        seriallog = logging.FileHandler(os.environ["GCZ_BRIDGE_SERIALLOG"])
        seriallog.setFormatter(logging.Formatter("%(relativeCreated)d %(message)s"))
    vp = virtual.VirtualPrinter(
        Settings(values, data_folder), None, data_folder, seriallog_handler=seriallog, read_timeout=0.1
    )

    def write_all(data):
        while data:
            try:
                n = vp.write(data)
            except SerialTimeoutException:
                # VirtualPrinter's receive buffer stayed full (it holds the
                # writer back instead of dropping bytes): keep trying.
                continue
            data = data[n:] if n else data

    def host_to_printer():
        while True:
            try:
                data = os.read(master, 1024)
            except OSError:
                # EIO while no one has the slave open: wait for the sender.
                threading.Event().wait(0.01)
                continue
            # One line per write: VirtualPrinter takes one line out of its
            # buffer per chunk it receives, so a chunk of several lines would
            # leave the later ones waiting for more input (OctoPrint itself
            # writes line by line).
            pieces = data.split(b"\n")
            for i, piece in enumerate(pieces):
                if i < len(pieces) - 1:
                    piece += b"\n"
                if piece:
                    write_all(piece)

    def printer_to_host():
        while True:
            line = vp.readline()
            if line:
                # VirtualPrinter queues most lines without their newline
                # (OctoPrint's readline() treats each item as one line).
                if not line.endswith(b"\n"):
                    line += b"\n"
                os.write(master, line)

    for f in (host_to_printer, printer_to_host):
        threading.Thread(target=f, daemon=True).start()

    print(path, flush=True)
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        vp.close()
        os.close(slave)


if __name__ == "__main__":
    sys.exit(main())
