"""Serve a ``.rrd`` in rerun's web viewer (``simlidar view --serve``): the viewer bundled in the
rerun-sdk wheel, on this machine only (127.0.0.1), with no internet access needed."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
import webbrowser
from pathlib import Path

from simlidar.errors import fail


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def viewer_url(web_port: int, grpc_port: int) -> str:
    """The web viewer's address, told to connect to the recording's gRPC proxy."""
    proxy = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    return f"http://127.0.0.1:{web_port}/?url={urllib.parse.quote(proxy, safe='')}"


def start_web_viewer(rrd: str | Path, web_port: int | None = None, grpc_port: int | None = None,
                     timeout_s: float = 30.0) -> tuple[subprocess.Popen, str]:
    """Start ``rerun --serve-web`` on ``rrd`` (rerun's own CLI, from the installed package) bound to
    127.0.0.1; returns (process, viewer address) once the web server answers. The caller stops it
    with :func:`stop_process_group`."""
    rrd = Path(rrd)
    if not rrd.is_file():
        raise fail(str(rrd), None, "an existing .rrd file")
    web_port = web_port or free_port()
    grpc_port = grpc_port or free_port()
    cmd = [sys.executable, "-m", "rerun", "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web_port),
           "--port", str(grpc_port), str(rrd)]  # fmt: skip
    log = tempfile.TemporaryFile()  # not a pipe: a long session's log must never block the viewer
    # its own process group: `python -m rerun` runs the viewer binary as a child, and stopping the
    # group stops both (stop_process_group)
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            log.seek(0)
            err = log.read().decode(errors="replace")[-500:]
            raise fail("simlidar view --serve", None, f"rerun's web viewer to start (exit {proc.returncode}: {err})")
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=1).close()
            return proc, viewer_url(web_port, grpc_port)
        except OSError:
            time.sleep(0.2)
    stop_process_group(proc)
    raise fail("simlidar view --serve", None, f"rerun's web viewer to answer on port {web_port} within {timeout_s:.0f} s")


def serve_recording(rrd: str | Path, web_port: int = 9090, open_browser: bool = True) -> None:
    """Serve ``rrd`` until Ctrl-C (which stops the viewer and returns)."""
    proc, url = start_web_viewer(rrd, web_port)
    print(f"serving {rrd} at {url}  (Ctrl-C stops)", flush=True)
    if open_browser:
        webbrowser.open(url)
    try:
        proc.wait()
    except KeyboardInterrupt:
        pass
    finally:
        stop_process_group(proc)


def stop_process_group(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """Stop a process started in its own session and everything in its group (the viewer: wrapper
    and binary), SIGTERM first, SIGKILL after ``timeout_s``."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=timeout_s)
            return
        except subprocess.TimeoutExpired:
            continue
