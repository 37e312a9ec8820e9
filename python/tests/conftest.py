"""Shared fixtures of the Python tests: paths from the environment CTest sets (python/
CMakeLists.txt), the CLI as a subprocess, and the real `lapmesh serve` on a free loopback port
with a temporary data dir."""
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

BINARY = os.environ.get("LAPMESH_BINARY")
SOURCE_DIR = Path(os.environ.get("LAPMESH_SOURCE_DIR", Path(__file__).resolve().parents[2]))
DATA = Path(os.environ.get("LAPMESH_TEST_DATA_DIR", SOURCE_DIR / "tests" / "data"))
MESHES = DATA / "meshes"

if not BINARY:
    raise RuntimeError("set LAPMESH_BINARY (the tests run from CTest: ctest -R python)")


def mesh_path(name):
    return str(MESHES / name)


def run_cli(*args):
    """Runs `lapmesh ARGS`; returns stdout, raising with stderr when it fails."""
    done = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True,
                          env=server_env())
    if done.returncode != 0:
        raise AssertionError(f"lapmesh {' '.join(map(str, args))}: exit {done.returncode}\n"
                             f"{done.stderr}")
    return done.stdout


def server_env():
    """The environment without LAPMESH_* (serve reads its options from them)."""
    return {k: v for k, v in os.environ.items() if not k.startswith("LAPMESH_")}


class Server:
    """`lapmesh serve` on loopback: start() waits for its "listening on URL" line."""

    def __init__(self, data_dir, args=(), port=0):
        self.data_dir, self.args, self.port = str(data_dir), list(args), port
        self.process = None
        self.url = None
        self.stderr = []

    def start(self):
        self.process = subprocess.Popen(
            [BINARY, "serve", "--port", str(self.port), "--data-dir", self.data_dir, *self.args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=server_env())
        threading.Thread(target=lambda: self.stderr.extend(self.process.stderr), daemon=True).start()
        deadline = time.monotonic() + 30
        for line in self.process.stdout:
            match = re.search(r"listening on (http://\S+?)/?$", line.strip())
            if match:
                self.url = match.group(1)
                self.port = int(self.url.rsplit(":", 1)[1])
                threading.Thread(target=lambda: [None for _ in self.process.stdout],
                                 daemon=True).start()
                return self
            if time.monotonic() > deadline:
                break
        raise RuntimeError(f"server did not start: {''.join(self.stderr)}")

    def stop(self):
        """SIGTERM; the server must exit 0."""
        if self.process and self.process.poll() is None:
            self.process.terminate()
            assert self.process.wait(30) == 0, "".join(self.stderr)

    def kill(self):
        self.process.kill()
        self.process.wait(30)


@pytest.fixture
def start_server(tmp_path):
    started = []

    def start(data_dir=None, args=(), port=0):
        server = Server(data_dir or tmp_path / "data", args, port).start()
        started.append(server)
        return server

    yield start
    for server in started:
        if server.process.poll() is None:
            server.stop()


@pytest.fixture
def server(start_server):
    return start_server()


sys.path.insert(0, str(Path(__file__).parent))
