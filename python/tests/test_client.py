"""lapmesh.Client against the real `lapmesh serve` on loopback (conftest.Server): uploads,
spectra with progress, filters, edits, downloads (the GLB parsed), errors, the token, a server
restarted in the middle of a job, and two replicas over one data dir."""
import io
import json
import struct
import threading
import time

import numpy as np
import pytest

import lapmesh
from conftest import mesh_path
from lapmesh import _progress


def parse_glb(data):
    """(glTF JSON, POSITION as n x 3 float32) of a GLB file (glTF 2.0 binary container)."""
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2 and length == len(data)
    json_length, json_type = struct.unpack_from("<I4s", data, 12)
    assert json_type == b"JSON"
    gltf = json.loads(data[20:20 + json_length])
    offset = 20 + json_length
    bin_length, bin_type = struct.unpack_from("<I4s", data, offset)
    assert bin_type == b"BIN\0"
    binary = data[offset + 8:offset + 8 + bin_length]
    primitive = gltf["meshes"][0]["primitives"][0]
    if "KHR_draco_mesh_compression" in primitive.get("extensions", {}):
        return gltf, None
    accessor = gltf["accessors"][primitive["attributes"]["POSITION"]]
    view = gltf["bufferViews"][accessor["bufferView"]]
    assert accessor["componentType"] == 5126 and accessor["type"] == "VEC3"
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    positions = np.frombuffer(binary, "<f4", accessor["count"] * 3, start).reshape(-1, 3)
    return gltf, positions


@pytest.fixture(scope="module")
def hand():
    return lapmesh.read(mesh_path("hand_lowres.obj"))


def test_upload_spectrum_filter_edit_download(server, hand, tmp_path):
    client = lapmesh.Client(server.url)
    assert client.health()["status"] == "ok"
    mesh = client.upload(mesh_path("hand_lowres.obj"))
    assert mesh.vertices == 810 and mesh.name == "hand_lowres.obj" and len(mesh.id) == 32
    assert client.upload((hand.V, hand.F)).vertices == 810  # arrays, sent as OBJ
    assert [m.id for m in client.meshes()][0] == mesh.id and len(list(client.meshes())) == 2
    assert client.mesh(mesh.id).report == mesh.report

    seen = []
    spectrum = mesh.spectrum(k=20, progress=seen.append)
    assert spectrum["k"] == 20 and spectrum["complete"] and seen[-1] == 1.0
    values, vectors = lapmesh.eigs(hand.V, hand.F, k=20)
    assert np.array_equal(mesh.eigenvalues(), values)  # the same solver, the same doubles
    assert np.array_equal(mesh.eigenvector(3), vectors[:, 3].astype(np.float32))

    low = mesh.filter("lowpass", k=10)
    assert low.dtype == np.float32 and low.shape == (810, 3)
    expected = lapmesh.filter(hand.V, hand.F, "lowpass", k=10, basis=(values, vectors))
    assert np.array_equal(low, expected.astype(np.float32))
    taubin = mesh.filter("taubin", iterations=4)
    assert np.array_equal(taubin, lapmesh.smooth(hand.V, hand.F, "taubin", iterations=4)
                          .astype(np.float32))
    edit = dict(roi={"center": 100, "radius": 0.05}, handles={100: (0.0, 0.1, 0.0)})
    assert np.array_equal(mesh.edit(**edit), lapmesh.edit(hand.V, hand.F, **edit)
                          .astype(np.float32))

    _, positions = parse_glb(open(mesh.download(tmp_path / "m.glb"), "rb").read())
    assert np.array_equal(positions, hand.V.astype(np.float32))
    gltf, _ = parse_glb(open(mesh.download(tmp_path / "m.drc.glb", "drc.glb"), "rb").read())
    assert "KHR_draco_mesh_compression" in gltf["extensionsUsed"]
    mesh.download(tmp_path / "m.obj", format="obj")
    assert np.array_equal(lapmesh.read(tmp_path / "m.obj").V, hand.V)

    mesh.delete()
    with pytest.raises(lapmesh.ApiError) as error:
        mesh.eigenvalues()
    assert error.value.status == 404 and error.value.code == "not_found"


def test_a_float32_spectrum_passes_through(server, hand):
    mesh = lapmesh.Client(server.url).upload(mesh_path("hand_lowres.obj"))
    spectrum = mesh.spectrum(k=20, basis_precision="float32", progress=False)
    assert spectrum["basis_precision"] == "float32" and spectrum["k"] == 20
    values, vectors = lapmesh.eigs(hand.V, hand.F, k=20, basis_precision="float32")
    assert np.array_equal(mesh.eigenvalues(basis_precision="float32"), values)
    assert np.array_equal(mesh.eigenvector(3, basis_precision="float32"), vectors[:, 3])
    low = mesh.filter("lowpass", k=10, basis_precision="float32")
    expected = lapmesh.filter(hand.V, hand.F, "lowpass", k=10, basis=(values, vectors))
    assert np.array_equal(low, expected.astype(np.float32))
    with pytest.raises(lapmesh.ApiError) as error:  # the float64 one is another spectrum
        mesh.filter("lowpass", k=10)
    assert error.value.status == 409
    mesh.delete()


def test_api_errors_carry_status_code_and_message(server):
    client = lapmesh.Client(server.url)
    with pytest.raises(lapmesh.ApiError) as error:
        client.mesh("0" * 32)
    assert (error.value.status, error.value.code) == (404, "not_found")
    mesh = client.upload(mesh_path("spot_low_resolution.obj"))
    with pytest.raises(lapmesh.ApiError) as error:
        mesh.filter("lowpass", k=5)
    assert (error.value.status, error.value.code) == (409, "spectrum_required")
    with pytest.raises(lapmesh.ApiError) as error:
        mesh.spectrum(k=5000)
    assert error.value.status == 422 and error.value.code == "invalid_parameter"
    assert '"k"' in error.value.message and isinstance(error.value, lapmesh.Error)
    with pytest.raises(lapmesh.ApiError) as error:
        client.upload((np.zeros((3, 3)), np.array([[0, 1, 2]])))  # no area
    assert error.value.status == 400
    with pytest.raises(ValueError):
        mesh.download("x", format="ply")


def test_the_token(start_server):
    server = start_server(args=["--token", "s3cret"])
    with pytest.raises(lapmesh.ApiError) as error:
        lapmesh.Client(server.url).upload(mesh_path("hand_lowres.obj"))
    assert (error.value.status, error.value.code) == (401, "unauthorized")
    with pytest.raises(lapmesh.ApiError):
        list(lapmesh.Client(server.url, token="wrong").meshes())
    # The liveness probe needs no token.
    assert lapmesh.Client(server.url).health()["status"] == "ok"
    client = lapmesh.Client(server.url, token="s3cret")
    assert client.upload(mesh_path("hand_lowres.obj")).vertices == 810


def test_a_server_restarted_mid_job(start_server, tmp_path):
    first = start_server(data_dir=tmp_path / "data")
    client = lapmesh.Client(first.url)
    mesh = client.upload(mesh_path("fandisk.obj"))
    job = mesh.spectrum(k=150, wait=False)
    lost = job.id
    while job.refresh()["state"] == "queued":
        time.sleep(0.01)
    first.kill()  # mid-job: kill -9, nothing of it is stored
    restarted = []
    timer = threading.Timer(0.5, lambda: restarted.append(
        start_server(data_dir=tmp_path / "data", port=first.port)))
    timer.start()
    spectrum = job.wait(progress=False)  # connections refused, retried; the job posted again
    timer.join()
    assert restarted and spectrum["k"] == 150 and spectrum["complete"]
    assert job.id != lost  # the new server's job


def test_a_job_followed_across_two_replicas(start_server, tmp_path):
    a = start_server(data_dir=tmp_path / "shared")
    b = start_server(data_dir=tmp_path / "shared")
    client = lapmesh.Client([a.url, b.url])
    mesh = client.upload(mesh_path("fandisk.obj"))
    job = mesh.spectrum(k=60, wait=False)  # on a
    first = job.id
    client.http.current = 1  # the next requests reach b, which does not know the job
    spectrum = job.wait(progress=False)
    assert spectrum["k"] == 60 and job.id == first  # followed to a, not posted again
    # b serves what a computed (from the shared data dir), and carries on once a is gone.
    job = mesh.spectrum(k=120, wait=False)
    first, running_on = job.id, client.http.current
    [a, b][running_on].kill()
    spectrum = job.wait(progress=False)
    assert spectrum["k"] == 120 and client.http.current != running_on and job.id != first
    assert np.array_equal(mesh.eigenvalues()[:60], np.asarray(spectrum["eigenvalues"][:60]))


def test_a_full_queue_is_retried(start_server):
    server = start_server(args=["--max-queued-jobs", "1", "--workers", "1"])
    client = lapmesh.Client(server.url, retries=60)
    meshes = [client.upload(mesh_path(name)) for name in
              ("fandisk.obj", "hand_lowres.obj", "spot_low_resolution.obj")]
    running = meshes[0].spectrum(k=150, wait=False)  # long enough for the queue to stay full
    queued = meshes[1].spectrum(k=10, wait=False)
    with pytest.raises(lapmesh.ApiError) as error:
        lapmesh.Client(server.url, retries=0).mesh(meshes[2].id).spectrum(k=10, wait=False)
    assert (error.value.status, error.value.code) == (503, "overloaded")
    assert meshes[2].spectrum(k=10, progress=False)["k"] == 10  # retried until the queue moved
    assert running.wait(progress=False)["k"] == 150 and queued.wait(progress=False)["k"] == 10


def test_the_text_progress_bar():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream = Terminal()
    bar = _progress._TextBar("spectrum", stream, width=10)
    for fraction in (0.0, 0.5, 0.5, 1.0):
        bar(fraction)
    bar.close()
    assert stream.getvalue() == ("\rspectrum [          ]   0%\rspectrum [#####     ]  50%"
                                 "\rspectrum [##########] 100%\n")
    assert _progress.progress_callable(True, "x", stream=io.StringIO()) is None  # no terminal
    assert _progress.progress_callable(True, "x", stream=stream) is not None


def test_the_client_needs_neither_numpy_nor_the_compiled_module(server, tmp_path):
    import subprocess
    import sys

    script = f"""
import sys
sys.modules['numpy'] = None          # import numpy fails
sys.modules['lapmesh._lapmesh'] = None
import lapmesh
client = lapmesh.Client({server.url!r})
mesh = client.upload({mesh_path("hand_lowres.obj")!r})
spectrum = mesh.spectrum(k=5, progress=False)
mesh.download({str(tmp_path / "x.obj")!r}, format="obj")
print(spectrum["k"], [m.id for m in client.meshes()] == [mesh.id])
try:
    lapmesh.eigs
except ImportError as e:
    print("ImportError", "compiled module" in str(e) or "numpy" in str(e))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["5", "True", "ImportError", "True"]
