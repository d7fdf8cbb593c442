"""``sar-gcs serve`` with ``[http] listen`` as an operator starts it: a real process, the map in its ready line,
SIGINT stops both; a taken port stops the start with the address named."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

from tests.integration.conftest import endpoint, free_port
from tests.web.conftest import http

ROOT = Path(__file__).resolve().parents[2]


def start(tmp_path: Path, port: int) -> subprocess.Popen[str]:
    config = tmp_path / "serve.toml"
    config.write_text(f'[http]\nlisten = "127.0.0.1:{port}"\n')
    cmd = [sys.executable, "-m", "gcs", "serve", "--config", str(config), "--data-dir", str(tmp_path / "data"),
           "--incident", "alpha", "--listen", endpoint()]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)


def test_serve_prints_the_map_and_stops_on_sigint(tmp_path: Path) -> None:
    port = free_port()
    proc = start(tmp_path, port)
    try:
        assert proc.stdout is not None
        ready = proc.stdout.readline()
        assert "ready" in ready and f"map on http://127.0.0.1:{port}/" in ready, ready
        status, _, body = http(f"http://127.0.0.1:{port}/")
        assert status == 200 and b"leaflet.js" in body
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0 and "stopped" in err
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=10)


def test_a_taken_port_stops_the_start_naming_it(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = start(tmp_path, port)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert f"cannot serve the map on 127.0.0.1:{port} ([http] listen)" in err
