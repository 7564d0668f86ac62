#!/usr/bin/env python3
"""Bridge OctoPrint's VirtualPrinter to a pseudo-terminal, so that a real
serial sender (`gcz send --port <pty>`) can talk to it.

Prints the pty path on the first line of stdout, then relays bytes until
killed. Every command VirtualPrinter goes on to execute (after its line
number and checksum checks) is appended to --log, one per line; with
--printer-log, every line VirtualPrinter sends back too.

VirtualPrinter is instantiated the way OctoPrint's virtual_printer plugin
does it (`VirtualPrinter(settings, printer_profile_manager, data_folder, ...)`),
with a minimal settings object holding the plugin's defaults plus overrides.
Its default simulated errors ("100:resend", "105:resend_with_timeout",
"110:missing_lineno", "115:checksum_mismatch") stay on unless --set
simulated_errors=[...] replaces them.

Bytes from the host go to VirtualPrinter one line per write() (OctoPrint
writes line by line; VirtualPrinter takes one line out of its buffer per
chunk it receives), and each write is repeated until VirtualPrinter has
taken every byte: its receive buffer holds `rxBuffer` (64) bytes, and
write() may take fewer than it is given.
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
    ap.add_argument("--printer-log", help="file receiving what VirtualPrinter sends")
    ap.add_argument("--fix-resend-ratio", action="store_true",
                    help="make the resend_ratio fault ask for the line it dropped (see below)")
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

    printer_log = open(args.printer_log, "w", buffering=1) if args.printer_log else None

    if args.fix_resend_ratio:
        # VirtualPrinter's resend_ratio fault (OctoPrint 1.11.8,
        # octoprint/plugins/virtual_printer/virtual.py, _processIncoming)
        # fires after the line's number was taken (lastN = N) and then asks
        # for lastN + 1: line N is dropped while the printer's own numbering
        # says it arrived, which no host can see. Marlin's checksum error
        # never does that (gcode_line_error asks for last_N + 1 with last_N
        # not yet updated). Here lastN goes back to what it was before the
        # line, so the fault asks for the line it dropped, as Marlin would.
        seen = {"lastN": None}
        real_simulate = vp._simulateTemps
        real_trigger = vp._triggerResend

        def simulate(*a, **kw):
            # Called at the top of every pass of the receive loop, before
            # the next line is taken.
            seen["lastN"] = vp.lastN
            return real_simulate(*a, **kw)

        def trigger(expected=None, actual=None, checksum=None):
            before = seen["lastN"]
            if (expected is None and actual is None and checksum
                    and vp._resend_every_n
                    and vp._received_lines % vp._resend_every_n == 0
                    and before is not None and vp.lastN == before + 1):
                vp.lastN = before
            return real_trigger(expected=expected, actual=actual, checksum=checksum)

        vp._simulateTemps = simulate
        vp._triggerResend = trigger

    def write_all(data):
        while data:
            try:
                n = vp.write(data)
            except SerialTimeoutException:
                # VirtualPrinter's receive buffer stayed full (it holds the
                # writer back instead of dropping bytes): keep trying.
                continue
            if n:
                data = data[n:]
            else:
                # Nothing taken (the buffer is full or closing): wait a bit.
                threading.Event().wait(0.002)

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
                if printer_log:
                    printer_log.write(line.decode("utf-8", "replace"))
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
