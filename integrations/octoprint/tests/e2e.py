#!/usr/bin/env python3
"""End to end: a real OctoPrint server on localhost with the gcz plugin and
its virtual printer. Uploads a ``.gcz`` through the REST API, prints it,
and checks that the virtual printer executed exactly the file's commands,
in order; checks that OctoPrint's analysis of the ``.gcz`` equals that of
the same file uploaded as ``.gcode``; and that a damaged ``.gcz`` is
refused (HTTP 415) with nothing stored.

Run with the Python of a venv holding OctoPrint, gcz (bindings/python) and
this plugin (integrations/octoprint)::

    python integrations/octoprint/tests/e2e.py [G-CODE FILE]

Everything runs in a temporary base folder on a free port; the server is
stopped at the end, also on failure. Bounded: each wait has a deadline.

How the printer side is observed: a test-only single-file plugin in the
base folder wraps VirtualPrinter's ``command_regex`` (the match every
command goes through after VirtualPrinter's line-number and checksum
checks) and appends each command it runs to a file. VirtualPrinter's
simulated transmission errors are off: they test the sender, not this
plugin (``crates/send``'s tests run them against gcz's own sender), and
one of them, ``resend_with_timeout``, drops a line on the printer side
that no host can see.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import secrets
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import requests
import yaml

import gcz

ROOT = Path(__file__).resolve().parents[3]

RECORDER = '''
"""Test only: records every command VirtualPrinter runs (see e2e.py)."""
import os
from octoprint.plugins.virtual_printer import virtual

__plugin_name__ = "gcz test recorder"
__plugin_pythoncompat__ = ">=3.9,<4"

_log = open(os.environ["GCZ_RECORD"], "a", buffering=1)
_real = virtual.VirtualPrinter.command_regex


class _Recording:
    def match(self, data):
        _log.write(data.strip() + "\\n")
        return _real.match(data)

    def __getattr__(self, name):
        return getattr(_real, name)


virtual.VirtualPrinter.command_regex = _Recording()
'''

# Commands OctoPrint sends on its own (connection, temperature and SD
# polls). The test file must not contain them, so that the printer's record
# without them is exactly the file's commands.
OCTOPRINT_OWN = {"M105", "M110", "M115", "M20", "M21", "M27", "M114", "M155", "M400"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def peak_kib(pid: int) -> int:
    """Peak resident memory (VmHWM) of a process, in KiB."""
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return -1


def file_commands(gcode: bytes) -> list:
    """What OctoPrint sends of a G-code file: each line without its
    comment and surrounding white space, empty lines skipped."""
    out = []
    for raw in gcode.decode("utf-8").splitlines():
        line = raw.split(";", 1)[0].strip()
        if line:
            out.append(line)
    return out


def code_of(cmd: str) -> str:
    m = re.match(r"([A-Za-z])0*(\d+)", cmd)
    return (m.group(1).upper() + m.group(2)) if m else cmd.split()[0].upper()


def wait(what: str, deadline_s: float, probe, alive=None):
    end = time.monotonic() + deadline_s
    last = None
    while time.monotonic() < end:
        if alive is not None and alive.poll() is not None:
            raise SystemExit(f"OctoPrint exited (code {alive.returncode}) while waiting for {what}")
        try:
            last = probe()
            if last:
                return last
        except requests.RequestException as e:
            last = e
        time.sleep(0.25)
    raise SystemExit(f"timed out after {deadline_s:.0f} s waiting for {what} (last: {last!r})")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("gcode", nargs="?", default=str(ROOT / "testdata/prusa_box10_grid.gcode"))
    ap.add_argument("--keep", action="store_true", help="keep the base folder")
    ap.add_argument("--upload-only", action="store_true",
                    help="measure: upload the file as .gcz (stored decoded) and report the time and "
                         "OctoPrint's peak memory; no print")
    args = ap.parse_args()

    gcode = Path(args.gcode).read_bytes()
    expected = file_commands(gcode)
    own = sorted({code_of(c) for c in expected} & OCTOPRINT_OWN)
    if own and not args.upload_only:
        raise SystemExit(f"{args.gcode} contains {own}, which OctoPrint also sends itself; pick another file")

    base = Path(tempfile.mkdtemp(prefix="gcz-octoprint-"))
    record = base / "executed.log"
    record.write_text("")
    octoprint = [sys.executable, "-m", "octoprint", "--basedir", str(base)]
    subprocess.run(octoprint + ["user", "add", "gcz", "--password", secrets.token_hex(8), "--admin"],
                   check=True, capture_output=True, timeout=120)
    users = yaml.safe_load((base / "users.yaml").read_text())
    key = secrets.token_hex(16)
    users["gcz"]["apikey"] = key
    (base / "users.yaml").write_text(yaml.safe_dump(users))
    port = free_port()
    config = {
        "server": {
            "firstRun": False,
            "seenWizards": {"corewizard": 4, "backup": None, "tracking": None},
            "onlineCheck": {"enabled": False},
            "pluginBlacklist": {"enabled": False},
        },
        "serial": {"autoconnect": False, "log": False},
        "plugins": {
            "virtual_printer": {"enabled": True, "simulated_errors": [], "throttle": 0.001},
            "tracking": {"enabled": False},
            "announcements": {"enabled_channels": []},
            "softwareupdate": {"check_overlay_urls": []},
            "_disabled": ["softwareupdate", "announcements", "tracking", "pluginmanager", "backup"],
        },
    }
    (base / "config.yaml").write_text(yaml.safe_dump(config))
    (base / "plugins").mkdir(exist_ok=True)
    (base / "plugins" / "gcz_test_recorder.py").write_text(RECORDER)

    env = dict(os.environ, GCZ_RECORD=str(record))
    log = open(base / "server.out", "w")
    server = subprocess.Popen(
        octoprint + ["serve", "--host", "127.0.0.1", "--port", str(port)]
        # CI runs as root, which OctoPrint refuses without this flag.
        + (["--iknowwhatimdoing"] if os.geteuid() == 0 else []),
        stdout=log, stderr=subprocess.STDOUT, env=env,
    )
    url = f"http://127.0.0.1:{port}"
    h = {"X-Api-Key": key}
    try:
        wait("the server", 180, lambda: requests.get(f"{url}/api/version", headers=h, timeout=5).ok, server)
        r = requests.post(f"{url}/api/connection", headers=h, timeout=10,
                          json={"command": "connect", "port": "VIRTUAL", "baudrate": 115200})
        r.raise_for_status()
        wait("the virtual printer", 60, lambda: requests.get(f"{url}/api/connection", headers=h, timeout=5)
             .json()["current"]["state"] == "Operational")

        # The same file as .gcode (reference analysis) and as .gcz.
        name = Path(args.gcode).name
        gcz_bytes = gcz.compress(gcode)
        if args.upload_only:
            before = peak_kib(server.pid)
            t0 = time.monotonic()
            r = requests.post(f"{url}/api/files/local", headers=h, timeout=600,
                              files={"file": (name + ".gcz", gcz_bytes)})
            r.raise_for_status()
            took = time.monotonic() - t0
            assert (base / "uploads" / (name + ".gcz")).read_bytes() == gcode
            print(f"{name}: {len(gcz_bytes)} bytes of .gcz stored as {len(gcode)} bytes of G-code "
                  f"in {took:.2f} s over loopback; OctoPrint's peak RSS {before} KiB before, "
                  f"{peak_kib(server.pid)} KiB after")
            return 0
        r = requests.post(f"{url}/api/files/local", headers=h, timeout=60,
                          files={"file": (name, gcode)})
        r.raise_for_status()
        t0 = time.monotonic()
        r = requests.post(f"{url}/api/files/local", headers=h, timeout=60,
                          files={"file": (name + ".gcz", gcz_bytes)},
                          data={"select": "true", "print": "true"})
        r.raise_for_status()
        upload_s = time.monotonic() - t0
        stored = base / "uploads" / (name + ".gcz")
        assert stored.read_bytes() == gcode, "the stored file is not the decoded G-code"

        def job_done():
            j = requests.get(f"{url}/api/job", headers=h, timeout=5).json()
            return j if (j["state"] == "Operational" and (j.get("progress") or {}).get("completion") == 100) else None

        t0 = time.monotonic()
        wait("the print to finish", 600, job_done)
        print_s = time.monotonic() - t0

        executed = [c for c in record.read_text().splitlines() if c and code_of(c) not in OCTOPRINT_OWN]
        if executed != expected:
            for i, (a, b) in enumerate(zip(executed, expected)):
                if a != b:
                    raise SystemExit(f"command {i + 1}: the printer ran {a!r}, the file has {b!r}")
            raise SystemExit(f"the printer ran {len(executed)} commands, the file has {len(expected)}")

        def analysis(n):
            return (requests.get(f"{url}/api/files/local/{n}", headers=h, timeout=5)
                    .json().get("gcodeAnalysis"))

        a_gcode = wait("the .gcode analysis", 120, lambda: analysis(name))
        a_gcz = wait("the .gcz analysis", 120, lambda: analysis(name + ".gcz"))
        for a in (a_gcode, a_gcz):
            a.pop("analysisPending", None)
        assert a_gcz == a_gcode, f"analysis differs: .gcz {a_gcz} vs .gcode {a_gcode}"
        assert a_gcz.get("estimatedPrintTime", 0) > 0 and a_gcz["filament"]["tool0"]["length"] > 0

        # A damaged .gcz: refused, nothing stored.
        bad = bytearray(gcz_bytes)
        bad[random.Random(5).randrange(64, len(bad) - 64)] ^= 0x10
        r = requests.post(f"{url}/api/files/local", headers=h, timeout=60,
                          files={"file": ("damaged.gcz", bytes(bad))})
        assert r.status_code == 415, f"damaged upload: HTTP {r.status_code} {r.text[:200]}"
        assert not (base / "uploads" / "damaged.gcz").exists()
        listed = [f["name"] for f in requests.get(f"{url}/api/files/local", headers=h, timeout=5).json()["files"]]
        assert "damaged.gcz" not in listed, listed
        assert name + ".gcz" in listed

        print(
            f"OctoPrint: {name}.gcz ({len(gcz_bytes)} bytes for {len(gcode)}) uploaded in {upload_s:.2f} s, "
            f"printed {len(expected)} commands exact in {print_s:.1f} s; analysis equals the .gcode's "
            f"({a_gcz['estimatedPrintTime']:.0f} s, {a_gcz['filament']['tool0']['length']:.0f} mm); "
            f"damaged upload refused (415); OctoPrint's peak RSS {peak_kib(server.pid)} KiB"
        )
        return 0
    finally:
        server.terminate()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()
        if sys.exc_info()[0] is not None:
            tail = (base / "server.out").read_text(errors="replace").splitlines()[-40:]
            print("\n".join(["--- OctoPrint's output (last 40 lines):"] + tail), file=sys.stderr)
        if not args.keep:
            import shutil
            shutil.rmtree(base, ignore_errors=True)
        else:
            print(f"kept {base}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
