"""The examples of docs/python.md run as printed: its Python blocks in order as one script (the
walk-through's cells, then the client's against a test server: the only change is the server's
URL), and python/examples/batch.py on a folder of two meshes."""
import os
import re
import shutil
import subprocess
import sys

import numpy as np

from conftest import MESHES, SOURCE_DIR


def python_blocks():
    text = (SOURCE_DIR / "docs" / "python.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, re.S)


def run(args, cwd):
    done = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True)
    assert done.returncode == 0, f"{args[0]}: {done.stdout}\n{done.stderr}"
    return done.stdout


def test_the_walk_through_runs_as_printed(server, tmp_path):
    blocks = python_blocks()
    assert len(blocks) >= 6
    script = "\n".join(blocks)
    assert script.count('url = "http://127.0.0.1:8080"') == 1
    script = script.replace('url = "http://127.0.0.1:8080"', f"url = {server.url!r}")
    work = tmp_path / "work"
    work.mkdir()
    (work / "walk.py").write_text(script)
    os.symlink(SOURCE_DIR / "data", work / "data")  # as if run from the repository's root
    out = run(["walk.py"], work)
    assert out.startswith("11533 vertices, 23062 faces")
    png = (work / "spot_phi10.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000
    for name in ("spot_lowpass.obj", "spot_drag.obj", "spot.glb"):
        assert (work / name).stat().st_size > 0
    assert "409 spectrum_required" in out or "422" in out  # the error the example shows


def test_the_batch_script(server, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("hand_lowres.obj", "spot_low_resolution.obj"):
        shutil.copy(MESHES / name, folder / name)
    (folder / "notes.txt").write_text("not a mesh\n")
    out = run([str(SOURCE_DIR / "python" / "examples" / "batch.py"), server.url, str(folder),
               str(tmp_path / "out"), "--k", "12", "--lowpass", "5"], tmp_path)
    assert out.count("vertices, lambda_1") == 2
    import json

    result = json.loads((tmp_path / "out" / "hand_lowres.json").read_text())
    assert result["mesh"]["vertices"] == 810 and len(result["eigenvalues"]) == 12
    positions = np.load(tmp_path / "out" / "spot_low_resolution.lowpass.npy")
    assert positions.shape == (829, 3) and positions.dtype == np.float32
