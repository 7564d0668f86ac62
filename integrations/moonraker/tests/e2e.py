#!/usr/bin/env python3
"""End to end: a real Moonraker on localhost (no Klipper: its file manager
serves uploads without one) with the ``gcz`` component. Uploads a G-code
file as ``.gcode`` and the same file as ``.gcode.gcz`` through ``POST
/server/files/upload`` and checks that the ``.gcz`` becomes the printable
``.gcode`` byte for byte, the ``.gcz`` is gone, and Moonraker's metadata of
the decoded file (slicer, estimated time, filament, layer heights,
thumbnails) equals that of the direct upload; and that a damaged ``.gcz``
produces no printable file.

Run with the Python of a venv holding Moonraker (``moonraker==0.11.0``)
and the gcz package; the component must be linked into Moonraker's
components folder (the test does it when ``--install`` is given)::

    python integrations/moonraker/tests/e2e.py --install [G-CODE FILE]

Everything runs in a temporary data folder on a free port; the server is
stopped at the end, also on failure. Each wait has a deadline.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import requests

import gcz

ROOT = Path(__file__).resolve().parents[3]
COMPONENT = ROOT / "integrations" / "moonraker" / "gcz.py"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait(what, deadline_s, probe, server):
    end = time.monotonic() + deadline_s
    last = None
    while time.monotonic() < end:
        if server.poll() is not None:
            raise SystemExit(f"Moonraker exited (code {server.returncode}) while waiting for {what}")
        try:
            last = probe()
            if last:
                return last
        except (requests.RequestException, KeyError, ValueError) as e:
            last = e
        time.sleep(0.25)
    raise SystemExit(f"timed out after {deadline_s:.0f} s waiting for {what} (last: {last!r})")


# Metadata that names or dates the file itself.
PER_FILE = {"filename", "modified", "uuid", "print_start_time", "job_id", "thumbnails"}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("gcode", nargs="?", default=str(ROOT / "testdata/handmade/klipper_thumbnail.gcode"))
    ap.add_argument("--install", action="store_true",
                    help="link the component into the installed Moonraker's components folder")
    ap.add_argument("--keep", action="store_true")
    args = ap.parse_args()

    import moonraker.components as comps

    target = Path(comps.__file__).parent / "gcz.py"
    if args.install:
        if target.is_symlink() or target.exists():
            target.unlink()
        target.symlink_to(COMPONENT)
    if not target.exists():
        raise SystemExit(f"the gcz component is not installed at {target} (run with --install)")

    gcode = Path(args.gcode).read_bytes()
    data = Path(tempfile.mkdtemp(prefix="gcz-moonraker-"))
    (data / "config").mkdir()
    (data / "gcodes").mkdir()
    port = free_port()
    (data / "config" / "moonraker.conf").write_text(
        "[server]\n"
        "host: 127.0.0.1\n"
        f"port: {port}\n"
        f"klippy_uds_address: {data / 'no-klippy.sock'}\n"
        # Moonraker's authorization is on by default: trust this host.
        "\n[authorization]\n"
        "trusted_clients:\n"
        "    127.0.0.0/8\n"
        "\n[file_manager]\n"
        "\n[gcz]\n"
    )
    log_path = data / "moonraker.log"
    out = open(data / "server.out", "w")
    server = subprocess.Popen(
        [sys.executable, "-m", "moonraker", "-d", str(data), "-l", str(log_path)],
        stdout=out, stderr=subprocess.STDOUT,
    )
    url = f"http://127.0.0.1:{port}"
    failed = True
    try:
        wait("the server", 120, lambda: requests.get(f"{url}/server/info", timeout=5).ok, server)
        info = requests.get(f"{url}/server/info", timeout=5).json()["result"]
        assert "gcz" in info["components"], f"gcz not loaded: {info['components']} {info.get('failed_components')}"

        name = Path(args.gcode).name
        stem = name.rsplit(".", 1)[0]
        ref_name, gcz_name = f"ref_{stem}.gcode", f"{stem}.gcode.gcz"
        requests.post(f"{url}/server/files/upload", timeout=60,
                      files={"file": (ref_name, gcode)}).raise_for_status()
        packed = gcz.compress(gcode)
        t0 = time.monotonic()
        requests.post(f"{url}/server/files/upload", timeout=60,
                      files={"file": (gcz_name, packed)}).raise_for_status()

        def metadata(fname):
            r = requests.get(f"{url}/server/files/metadata", params={"filename": fname}, timeout=5)
            if not r.ok:
                return None
            m = r.json()["result"]
            return m if "estimated_time" in m or "slicer" in m else None

        ref = wait("the reference metadata", 60, lambda: metadata(ref_name), server)
        got = wait("the decoded file's metadata", 60, lambda: metadata(f"{stem}.gcode"), server)
        took = time.monotonic() - t0
        stored = data / "gcodes" / f"{stem}.gcode"
        assert stored.read_bytes() == gcode, "the decoded file differs from the original"
        assert not (data / "gcodes" / gcz_name).exists(), "the .gcz was not removed"
        same = {k: v for k, v in ref.items() if k not in PER_FILE}
        mine = {k: v for k, v in got.items() if k not in PER_FILE}
        assert mine == same, f"metadata differs:\n .gcz  {mine}\n .gcode {same}"
        # Thumbnails: the same images, under each file's own name.
        def thumbs(m):
            return sorted((t["width"], t["height"], t["size"]) for t in m.get("thumbnails", []))
        assert thumbs(got) == thumbs(ref)
        listed = [f["path"] for f in requests.get(f"{url}/server/files/list", timeout=5).json()["result"]]
        assert f"{stem}.gcode" in listed and gcz_name not in listed, listed

        # A damaged .gcz: nothing printable appears, the log says why.
        bad = bytearray(packed)
        bad[random.Random(3).randrange(40, len(bad) - 40)] ^= 0x08
        requests.post(f"{url}/server/files/upload", timeout=60,
                      files={"file": ("damaged.gcode.gcz", bytes(bad))}).raise_for_status()
        wait("the error in moonraker.log", 30,
             lambda: "gcz: damaged.gcode.gcz not decoded" in log_path.read_text(errors="replace"), server)
        assert not (data / "gcodes" / "damaged.gcode").exists()

        print(
            f"Moonraker: {gcz_name} ({len(packed)} bytes for {len(gcode)}) became {stem}.gcode exact with "
            f"metadata equal to the .gcode upload's ({len(same)} fields, {len(thumbs(got))} thumbnails) "
            f"in {took:.2f} s; damaged upload left unprintable"
        )
        failed = False
        return 0
    finally:
        server.terminate()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
        out.close()
        if failed:
            for f in (data / "server.out", log_path):
                if f.exists():
                    tail = f.read_text(errors="replace").splitlines()[-30:]
                    print("\n".join([f"--- {f.name} (last 30 lines):"] + tail), file=sys.stderr)
        if args.keep:
            print(f"kept {data}", file=sys.stderr)
        else:
            shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
