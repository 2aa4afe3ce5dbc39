"""Screenshots of a recording's default view in Rerun's web viewer, without a display or GPU.

Hosts Rerun's web viewer with the ``rerun`` CLI (``--serve-web``, bound to 127.0.0.1),
serves ``FILE.rrd`` over HTTP on 127.0.0.1 (the viewer's ``?url=``), opens it in headless Chromium
with software rendering (SwiftShader through ANGLE, WebGL forced: the WebGPU path hangs
there) and saves PNG screenshots through the DevTools protocol: one after ``--wait``
seconds, then one after each ``--click X,Y`` (e.g. on a tab header of the layout).

Not part of the tests. Needs Chromium (Debian: ``apt-get install -y chromium``) and the
``websockets`` package (a dependency of rerun-sdk's tooling here). Usage::

    .venv/bin/python bench/screenshot.py runs/paper_nominal/comparison.rrd \\
        --out /tmp/shots [--wait 40] [--size 1600x1000] [--click 1010,62 --click 1130,62]
        [--every 30 --count 6]

``--every S --count N`` measures the time to usable: N screenshots of the default view, the
first ``--wait`` seconds after the page is opened and then every S seconds
(``shot-at-<T>s.png``, T the seconds since the page was opened, printed with each file);
the first on which the run card has every run's line filled and the panels are drawn to
the end of the runs is when the whole file is shown. (Rerun's web viewer says on its
console when it has decoded the file, but it ingests what it decoded frame by frame after
that, and its frames never settle to equal screenshots: so the screenshots are looked at.)

Prints the screenshot files. Every process it starts is stopped at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import contextlib
import functools
import http.server
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import websockets

REPO = Path(__file__).resolve().parents[1]
VERBOSE = False
CHROMIUM_FLAGS = [
    "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist", "--enable-webgl", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
    "--disable-default-apps", "--mute-audio",
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rerun_cli() -> str:
    local = Path(sys.executable).parent / "rerun"
    found = str(local) if local.exists() else shutil.which("rerun")
    if not found:
        sys.exit("no `rerun` CLI (it ships with rerun-sdk)")
    return found


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if found := shutil.which(name):
            return found
    sys.exit("no Chromium: apt-get install -y chromium")


def wait_http(url: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with contextlib.suppress(OSError):
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return
        time.sleep(0.3)
    raise TimeoutError(f"{url} did not answer within {timeout:g} s")


class DevTools:
    """The smallest DevTools-protocol client: one page target, request/response by id."""

    def __init__(self, ws) -> None:
        self.ws, self.next_id = ws, 0

    async def call(self, method: str, **params):
        self.next_id += 1
        my_id = self.next_id
        await self.ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
        while True:
            msg = json.loads(await self.ws.recv())
            if msg.get("id") == my_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    async def screenshot(self, path: Path) -> Path:
        shot = await self.call("Page.captureScreenshot", format="png")
        path.write_bytes(base64.b64decode(shot["data"]))
        return path

    async def click(self, x: int, y: int) -> None:
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            await self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left",
                            clickCount=1)
            await asyncio.sleep(0.15)


async def capture(devtools_port: int, url: str, out: Path, size: tuple[int, int], wait: float,
                  clicks: list[tuple[int, int]], settle: float,
                  every: tuple[float, int] | None = None) -> list[Path]:
    with urllib.request.urlopen(f"http://127.0.0.1:{devtools_port}/json/list") as r:
        pages = [t for t in json.load(r) if t.get("type") == "page"]
    async with websockets.connect(pages[0]["webSocketDebuggerUrl"], max_size=2**28) as ws:
        cdp = DevTools(ws)
        await cdp.call("Page.enable")
        await cdp.call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1],
                       deviceScaleFactor=1, mobile=False)
        t0 = time.monotonic()
        await cdp.call("Page.navigate", url=url)
        shots = []
        await asyncio.sleep(wait)
        shots.append(await cdp.screenshot(out / "shot-0-default.png"))
        if every is not None:  # timed screenshots: when is the whole file shown?
            for i in range(every[1]):
                if i:
                    await asyncio.sleep(max(0.0, t0 + wait + i * every[0] - time.monotonic()))
                t = time.monotonic() - t0
                shot = await cdp.screenshot(out / f"shot-at-{t:04.0f}s.png")
                print(f"{shot}  ({time.monotonic() - t0:.1f} s after opening, asked at "
                      f"{t:.1f} s)", flush=True)
        for i, (x, y) in enumerate(clicks, start=1):
            await cdp.click(x, y)
            await asyncio.sleep(settle)
            shots.append(await cdp.screenshot(out / f"shot-{i}-click-{x}-{y}.png"))
        return shots


class _CorsFiles(http.server.SimpleHTTPRequestHandler):
    """Static files with CORS allowed: the viewer (another port) fetches the .rrd."""

    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        super().end_headers()

    def log_message(self, format: str, *args) -> None:  # noqa: A002 -- the base's name
        if VERBOSE:
            super().log_message(format, *args)


def serve_file_dir(directory: Path, port: int) -> http.server.ThreadingHTTPServer:
    handler = functools.partial(_CorsFiles, directory=str(directory))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def stop_group(proc: subprocess.Popen) -> None:
    """SIGTERM, then SIGKILL, to the process group ``proc`` leads (started here)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)
    with contextlib.suppress(ProcessLookupError):  # whatever of the group is left
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=5)


def _exit_on_sigterm(signum, frame) -> None:  # so `timeout` still runs the cleanup
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("rrd", type=Path, help="the .rrd file to show")
    p.add_argument("--out", type=Path, default=Path("screenshots"), help="directory of the PNGs")
    p.add_argument("--wait", type=float, default=40.0,
                   help="seconds to let the viewer load before the first screenshot")
    p.add_argument("--settle", type=float, default=6.0, help="seconds after each click")
    p.add_argument("--size", default="1600x1000", help="viewport WIDTHxHEIGHT (px)")
    p.add_argument("--click", action="append", default=[], metavar="X,Y",
                   help="click at pixel (X, Y) then take a screenshot (repeatable)")
    p.add_argument("--every", type=float, default=None, metavar="S",
                   help="also take --count screenshots S seconds apart from --wait on")
    p.add_argument("--count", type=int, default=6, help="number of the --every screenshots")
    p.add_argument("--verbose", action="store_true", help="log the file server's requests")
    args = p.parse_args(argv)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    global VERBOSE
    VERBOSE = args.verbose
    if not args.rrd.is_file():
        sys.exit(f"{args.rrd}: no such file")
    width, height = (int(v) for v in args.size.lower().split("x"))
    clicks = [tuple(int(v) for v in c.split(",")) for c in args.click]
    args.out.mkdir(parents=True, exist_ok=True)
    web, grpc, devtools, files = free_port(), free_port(), free_port(), free_port()
    procs: list[subprocess.Popen] = []
    profile = tempfile.mkdtemp(prefix="auv-mj-chromium-")
    server = serve_file_dir(args.rrd.resolve().parent, files)
    try:
        # the rerun CLI hosts the web viewer (its gRPC proxy stays unused); the viewer
        # fetches the file over HTTP, as it would from any web server
        # own process groups: the `rerun` entry point is a wrapper that starts the real
        # binary as a child, so stopping the wrapper alone would leave the server running
        procs.append(subprocess.Popen(
            [rerun_cli(), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web),
             "--port", str(grpc)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))
        wait_http(f"http://127.0.0.1:{web}/", 60)
        rrd_url = urllib.request.quote(f"http://127.0.0.1:{files}/{args.rrd.name}", safe="")
        url = f"http://127.0.0.1:{web}/?url={rrd_url}&renderer=webgl"
        procs.append(subprocess.Popen(
            [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
             f"--remote-debugging-port={devtools}", f"--window-size={width},{height}",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))
        wait_http(f"http://127.0.0.1:{devtools}/json/version", 60)
        every = None if args.every is None else (args.every, args.count)
        shots = asyncio.run(capture(devtools, url, args.out, (width, height), args.wait, clicks,
                                    args.settle, every))
        for s in shots:
            print(s)
    finally:
        for proc in reversed(procs):  # only the process groups started here
            stop_group(proc)
        server.shutdown()
        shutil.rmtree(profile, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
