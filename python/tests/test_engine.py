"""The in-process functions against independent references (SciPy's eigsh, the reference
operators of tests/data/reference) and against the CLI's own answers, bit for bit."""
import json
import os
import signal
import struct
import threading
import time

import numpy as np
import pytest
import scipy.io
import scipy.sparse
import scipy.sparse.linalg

import lapmesh
from conftest import DATA, mesh_path, run_cli


@pytest.fixture(scope="module")
def hand():
    return lapmesh.read(mesh_path("hand_lowres.obj"))


@pytest.fixture(scope="module")
def fandisk():
    return lapmesh.read(mesh_path("fandisk.obj"))


def read_basis_file(path):
    """A `lapmesh spectrum --basis` file (core/include/lapmesh/io/basis_file.h's layout)."""
    data = open(path, "rb").read()
    assert data[:8] == b"LAPBASIS"
    n, k = struct.unpack_from("<QQ", data, 24)
    values = np.frombuffer(data, "<f8", k, 48)
    vectors = np.frombuffer(data, "<f8", n * k, 48 + 8 * k).reshape(k, n).T
    return values, vectors


def read_obj_positions(path):
    return lapmesh.read(path).V


# ---- reading and operators ----------------------------------------------------------------------

def test_read_gives_the_cleaned_mesh_and_its_report():
    mesh = lapmesh.read(mesh_path("stanford-bunny.obj"))
    V, F, report = mesh
    assert V.dtype == np.float64 and V.shape == (34834, 3) and V.flags.c_contiguous
    assert F.dtype == np.int32 and F.shape == (69451, 3)
    assert report["vertices"] == 34834 and report["removed_unreferenced_vertices"] == 1113
    assert report == json.loads(run_cli("info", mesh_path("stanford-bunny.obj"), "--json"))


def test_write_then_read_round_trips(tmp_path, hand):
    lapmesh.write(tmp_path / "hand.obj", hand.V, hand.F)
    again = lapmesh.read(tmp_path / "hand.obj")
    assert np.array_equal(again.V, hand.V) and np.array_equal(again.F, hand.F)


def test_read_welds_a_split_export_unless_told_not_to(tmp_path, hand):
    # Every triangle its own three vertices, as a flat-shaded export writes it.
    split_V = hand.V[hand.F.reshape(-1)]
    split_F = np.arange(len(split_V), dtype=np.int32).reshape(-1, 3)
    lapmesh.write(tmp_path / "split.obj", split_V, split_F)
    welded = lapmesh.read(tmp_path / "split.obj")
    assert welded.V.shape == hand.V.shape and welded.F.shape == hand.F.shape
    assert welded.report["welded_vertices"] == len(split_V) - len(hand.V)
    assert np.array_equal(welded.V[welded.F], hand.V[hand.F])  # the same triangles
    unwelded = lapmesh.read(tmp_path / "split.obj", weld="off")
    assert unwelded.V.shape == split_V.shape and unwelded.report["welded_vertices"] == 0
    assert lapmesh.read(tmp_path / "split.obj", weld=1e-9).V.shape == hand.V.shape
    with pytest.raises(lapmesh.ParameterError, match="weld"):
        lapmesh.read(tmp_path / "split.obj", weld="sometimes")


@pytest.mark.parametrize("name", ["hand_lowres", "spot_low_resolution"])
def test_operators_equal_the_independent_reference(name):
    mesh = lapmesh.read(mesh_path(f"{name}.obj"))
    for kind in ("cotan", "graph"):
        reference = scipy.io.mmread(str(DATA / "reference" / f"{name}.{kind}.laplacian.mtx"))
        assert abs(lapmesh.laplacian(mesh.V, mesh.F, kind) - reference).max() < 1e-10
    for kind in ("voronoi", "barycentric"):
        reference = scipy.io.mmread(str(DATA / "reference" / f"{name}.{kind}.mass.mtx"))
        assert abs(lapmesh.mass(mesh.V, mesh.F, kind) - reference).max() < 1e-14


@pytest.mark.parametrize("laplacian,mass", [("cotan", "voronoi"), ("graph", "barycentric")])
def test_operators_equal_lapmesh_operators(tmp_path, hand, laplacian, mass):
    run_cli("operators", mesh_path("hand_lowres.obj"), "--laplacian", laplacian, "--mass", mass,
            "--out", tmp_path)
    L = lapmesh.laplacian(hand.V, hand.F, kind=laplacian)
    M = lapmesh.mass(hand.V, hand.F, kind=mass)
    assert isinstance(L, scipy.sparse.csr_matrix) and isinstance(M, scipy.sparse.csr_matrix)
    for ours, file in ((L, "laplacian.mtx"), (M, "mass.mtx")):
        theirs = scipy.sparse.csr_matrix(scipy.io.mmread(str(tmp_path / file)))
        assert ours.nnz == theirs.nnz
        assert (ours != theirs).nnz == 0  # every entry bit for bit (%.17g)


# ---- eigenpairs ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name,k", [("hand_lowres.obj", 30), ("spot_low_resolution.obj", 30),
                                    ("fandisk.obj", 20)])
def test_eigs_agrees_with_scipy_eigsh(name, k):
    V, F, _ = lapmesh.read(mesh_path(name))
    values, vectors = lapmesh.eigs(V, F, k=k)
    L = lapmesh.laplacian(V, F).tocsc()
    M = lapmesh.mass(V, F).tocsc()
    theirs, their_vectors = scipy.sparse.linalg.eigsh(L, k=k, M=M, sigma=-1e-3 * values[-1],
                                                      which="LM", tol=0)
    order = np.argsort(theirs)
    theirs, their_vectors = theirs[order], their_vectors[:, order]
    assert np.all(np.abs(values - theirs) <= 1e-10 * np.maximum(np.abs(theirs), 1.0))
    # M-orthonormal, and each vector of a well-separated eigenvalue is SciPy's up to its sign.
    assert np.abs(vectors.T @ (M @ vectors) - np.eye(k)).max() < 1e-10
    gaps = np.minimum(np.diff(theirs, prepend=-np.inf), np.diff(theirs, append=np.inf))
    for i in np.flatnonzero(gaps > 1e-3 * theirs[-1]):
        assert abs(abs(vectors[:, i] @ (M @ their_vectors[:, i])) - 1) < 1e-8


def test_eigs_equals_lapmesh_spectrum_bit_for_bit(tmp_path, hand, fandisk):
    # hand: the dense solve (810 vertices); fandisk: the block Krylov-Schur method.
    for mesh, name, args in ((hand, "hand_lowres.obj", ["--k", "25", "--laplacian", "graph"]),
                             (fandisk, "fandisk.obj", ["--k", "20", "--mass", "barycentric"])):
        run_cli("spectrum", mesh_path(name), *args, "--basis", tmp_path / "basis.bin")
        values, vectors = read_basis_file(tmp_path / "basis.bin")
        options = dict(zip((a.lstrip("-") for a in args[::2]), args[1::2]))
        ours, our_vectors = lapmesh.eigs(mesh.V, mesh.F, k=int(options.pop("k")), **options)
        assert np.array_equal(ours, values)
        assert np.array_equal(our_vectors, vectors)


def test_eigs_vectors_are_fortran_ordered_and_own_no_copy(hand):
    values, vectors = lapmesh.eigs(hand.V, hand.F, k=10)
    assert values.shape == (10,) and vectors.shape == (810, 10)
    assert vectors.flags.f_contiguous and not vectors.flags.c_contiguous
    assert vectors.base is not None  # a view of the solver's own matrix, not a copy


def test_eigs_defaults_are_the_spectrum_requests():
    V, F, _ = lapmesh.read(mesh_path("spot_low_resolution.obj"))
    values, _ = lapmesh.eigs(V, F)
    assert len(values) == 100  # requests::SpectrumSpec's k
    reference = json.load(open(DATA / "reference" / "reference.json"))
    expected = reference["spot_low_resolution.obj"]["eigenvalues.cotan.voronoi"]
    assert np.allclose(values[:len(expected)], expected, rtol=1e-9, atol=1e-9)


def test_progress_is_reported_up_to_one(fandisk):
    seen = []
    lapmesh.eigs(fandisk.V, fandisk.F, k=20, progress=seen.append)
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)


def test_the_gil_is_released_during_an_eigensolve(fandisk):
    counter = [0]
    running = threading.Event()
    stop = threading.Event()

    def count():
        running.set()
        while not stop.is_set():
            counter[0] += 1

    thread = threading.Thread(target=count)
    thread.start()
    running.wait()
    try:
        before = counter[0]
        start = time.monotonic()
        lapmesh.eigs(fandisk.V, fandisk.F, k=30)
        seconds = time.monotonic() - start
        during = counter[0] - before
    finally:
        stop.set()
        thread.join()
    assert seconds > 0.1
    assert during > 10000, f"the other thread ran {during} times in {seconds:.2f} s"


def test_keyboard_interrupt_cancels_an_eigensolve(fandisk):
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        lapmesh.eigs(fandisk.V, fandisk.F, k=1000)  # many seconds if it were not stopped
    assert time.monotonic() - start < 5.0
    values, _ = lapmesh.eigs(fandisk.V, fandisk.F, k=5)  # and the module still works
    assert len(values) == 5


def test_an_exception_in_progress_stops_the_solve(fandisk):
    def fail(fraction):
        if fraction > 0:
            raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        lapmesh.eigs(fandisk.V, fandisk.F, k=50, progress=fail)


# ---- filters and edits against the CLI ----------------------------------------------------------

SPECTRAL = [
    ({"type": "lowpass", "k": 20}, ["--type", "lowpass", "--k", "20"]),
    ({"type": "bandreject", "frequencies": [3, 4]}, ["--type", "bandreject", "--frequencies", "3,4"]),
    ({"type": "transfer", "gains": [1, 1.5, 2.0, 0.5], "laplacian": "graph"},
     ["--type", "transfer", "--gains", "1,1.5,2,0.5", "--laplacian", "graph"]),
    ({"type": "heat", "t": 1e-4}, ["--type", "heat", "--t", "1e-4"]),
]


@pytest.mark.parametrize("fields,args", SPECTRAL)
def test_spectral_filters_equal_lapmesh_filter(tmp_path, hand, fields, args):
    run_cli("filter", mesh_path("hand_lowres.obj"), *args, "--out", tmp_path / "out.obj")
    expected = read_obj_positions(tmp_path / "out.obj")
    assert np.array_equal(lapmesh.filter(hand.V, hand.F, **fields), expected)


def test_a_filter_on_a_given_basis_equals_lapmesh_filter_basis(tmp_path, fandisk):
    run_cli("spectrum", mesh_path("fandisk.obj"), "--k", "20", "--basis", tmp_path / "b.bin")
    run_cli("filter", mesh_path("fandisk.obj"), "--type", "heat", "--t", "1e-5", "--basis",
            tmp_path / "b.bin", "--out", tmp_path / "out.obj")
    basis = lapmesh.eigs(fandisk.V, fandisk.F, k=20)
    ours = lapmesh.filter(fandisk.V, fandisk.F, "heat", t=1e-5, basis=basis)
    assert np.array_equal(ours, read_obj_positions(tmp_path / "out.obj"))
    low = lapmesh.filter(fandisk.V, fandisk.F, "lowpass", k=20, basis=basis)
    assert np.abs(low - fandisk.V).max() > 0


def test_a_float32_basis_is_the_rounded_one_and_filters_within_its_stated_error(hand):
    values, vectors = lapmesh.eigs(hand.V, hand.F, k=20)
    values32, vectors32 = lapmesh.eigs(hand.V, hand.F, k=20, basis_precision="float32")
    assert vectors32.dtype == np.float32 and vectors32.flags.f_contiguous
    assert np.array_equal(values32, values)  # the same solve, eigenvalues stay float64
    assert np.array_equal(vectors32, vectors.astype(np.float32))  # each rounded to nearest
    # The float32 basis given, computed for the filter, or given widened: the same doubles.
    low = lapmesh.filter(hand.V, hand.F, "lowpass", k=10, basis=(values32, vectors32))
    computed = lapmesh.filter(hand.V, hand.F, "lowpass", k=10, basis_precision="float32")
    widened = lapmesh.filter(hand.V, hand.F, "lowpass", k=10,
                             basis=(values32, vectors32.astype(np.float64)))
    assert np.array_equal(low, computed) and np.array_equal(low, widened)
    # Within 1e-6 of the bounding-box diagonal of the float64 answer (docs/eigenbasis.md).
    exact = lapmesh.filter(hand.V, hand.F, "lowpass", k=10, basis=(values, vectors))
    diagonal = np.linalg.norm(exact.max(axis=0) - exact.min(axis=0))
    assert 0 < np.abs(low - exact).max() < 1e-6 * diagonal
    with pytest.raises(lapmesh.ParameterError, match='basis_precision" must be "float64" or'):
        lapmesh.eigs(hand.V, hand.F, k=5, basis_precision="float16")


SMOOTHING = [
    ({"type": "taubin", "iterations": 5}, ["--type", "taubin", "--iterations", "5"]),
    ({"type": "laplacian_explicit", "lambda_": 0.3, "weights": "cotan"},
     ["--type", "laplacian_explicit", "--lambda", "0.3", "--weights", "cotan"]),
    ({"type": "laplacian_implicit", "weights": "cotan", "t": 1e-4, "iterations": 2},
     ["--type", "laplacian_implicit", "--weights", "cotan", "--t", "1e-4", "--iterations", "2"]),
]


@pytest.mark.parametrize("fields,args", SMOOTHING)
def test_smoothing_equals_lapmesh_filter(tmp_path, hand, fields, args):
    run_cli("filter", mesh_path("hand_lowres.obj"), *args, "--out", tmp_path / "out.obj")
    assert np.array_equal(lapmesh.smooth(hand.V, hand.F, **fields),
                          read_obj_positions(tmp_path / "out.obj"))


EDITS = [
    ({"roi": {"center": 100, "radius": 0.05}, "handles": {100: (0.0, 0.1, 0.0)}},
     ["--roi-center", "100", "--roi-radius", "0.05", "--handle", "100:0,0.1,0"]),
    ({"method": "arap", "roi": list(range(0, 300)), "anchors": [0, 1, 2],
      "handles": [(150, (0.01, 0.02, 0.03))], "iterations": 20},
     ["--method", "arap", "--roi", ",".join(map(str, range(300))), "--anchors", "0,1,2",
      "--handle", "150:0.01,0.02,0.03", "--iterations", "20"]),
    # Handles with regions (the vertices within 0.07 and 0.05 of them move with them; the anchor
    # and what the first region took stay out of the second).
    ({"roi": {"center": 100, "radius": 0.2}, "anchors": [101],
      "handles": [(100, (0.0, 0.1, 0.0), 0.07), (117, (0.01, 0.0, 0.0), 0.05)]},
     ["--roi-center", "100", "--roi-radius", "0.2", "--anchors", "101", "--handle",
      "100:0,0.1,0:0.07", "--handle", "117:0.01,0,0:0.05"]),
    ({"method": "stretch", "axis": "x", "rate": 0.2}, ["--method", "stretch", "--axis", "x",
                                                       "--rate", "0.2"]),
]


@pytest.mark.parametrize("fields,args", EDITS)
def test_edits_equal_lapmesh_edit(tmp_path, hand, fields, args):
    run_cli("edit", mesh_path("hand_lowres.obj"), *args, "--out", tmp_path / "out.obj")
    expected = read_obj_positions(tmp_path / "out.obj")
    assert np.array_equal(lapmesh.edit(hand.V, hand.F, **fields), expected)
    if fields.get("method") != "stretch":
        editor = lapmesh.Editor(hand.V, hand.F, **fields)
        assert np.array_equal(editor.move(), expected)  # the first move is the one-shot edit


def test_an_arap_editor_keeps_its_factorisation_and_continues_a_drag(hand):
    roi = lapmesh.roi(hand.V, hand.F, center=100, radius=0.08)
    assert roi.dtype == np.int32 and 100 in roi and len(roi) < len(hand.V)
    editor = lapmesh.Editor(hand.V, hand.F, method="arap", roi=roi, handles=[100], iterations=3)
    assert editor.handles == [100] and editor.free_vertices == len(roi) - 1
    rest = hand.V[100]
    first = editor.move(rest + [0, 0.02, 0])
    second = editor.move(rest + [0, 0.04, 0])
    assert editor.last["iterations"] <= 3
    assert np.allclose(second[100], rest + [0, 0.04, 0]) and not np.array_equal(first, second)
    # A frame continues from the last: not what a fresh solve of the same target gives.
    fresh = lapmesh.Editor(hand.V, hand.F, method="arap", roi=roi, handles=[100], iterations=3)
    assert not np.array_equal(fresh.move(rest + [0, 0.04, 0]), second)
    editor.reset()  # from the rest shape again: the fresh solve's answer
    again = lapmesh.Editor(hand.V, hand.F, method="arap", roi=roi, handles=[100], iterations=3)
    assert np.array_equal(editor.move(rest + [0, 0.04, 0]), again.move(rest + [0, 0.04, 0]))


# ---- bad input raises, never crashes ------------------------------------------------------------

def test_bad_arrays_raise_input_errors(hand):
    V, F = hand.V, hand.F
    cases = [
        (V[:, :2], F, "n x 3"),
        (V.astype(str), F, "numbers"),
        (V, F.astype(np.float64), "integer"),
        (V, F.astype(bool), "integer"),
        (V, F[:, :2], "m x 3"),
        (V, F[:0], "no triangle"),
        (np.where(np.arange(len(V))[:, None] == 7, np.nan, V), F, r"V\[7\]"),
        (V, np.where(F == 3, len(V), F), "not in"),
        (V, np.where(F == 3, -1, F), "not in"),
        (V, F.astype(np.int64) + 2**32, "not in"),
        (V[0], F, "n x 3"),
    ]
    for bad_V, bad_F, message in cases:
        for call in (lambda: lapmesh.laplacian(bad_V, bad_F),
                     lambda: lapmesh.eigs(bad_V, bad_F, k=5)):
            with pytest.raises(lapmesh.InputError, match=message):
                call()
    # Views and other layouts are fine.
    assert lapmesh.laplacian(np.asfortranarray(V), F[:, :].astype(np.int64)).shape == (810, 810)


def test_bad_parameters_raise_parameter_errors(hand):
    V, F = hand.V, hand.F
    cases = [
        (lambda: lapmesh.eigs(V, F, k=0), '"k" must be'),
        (lambda: lapmesh.eigs(V, F, k=810), '"k" must be between 1 and 809'),
        (lambda: lapmesh.eigs(V, F, k=2.5), '"k"'),
        (lambda: lapmesh.eigs(V, F, laplacian="cubic"), '"laplacian"'),
        (lambda: lapmesh.laplacian(V, F, kind="cubic"), "cubic"),
        (lambda: lapmesh.mass(V, F, kind="cubic"), "cubic"),
        (lambda: lapmesh.filter(V, F, "lowpass"), '"k"'),
        (lambda: lapmesh.filter(V, F, "nope", k=3), '"type" must be one of'),
        (lambda: lapmesh.filter(V, F, "lowpass", k=3, gains=[1]), "gains"),
        (lambda: lapmesh.filter(V, F, "transfer", gains=[1, float("nan")]), "gains must be finite"),
        (lambda: lapmesh.filter(V, F, "taubin"), "lapmesh.smooth"),
        (lambda: lapmesh.smooth(V, F, "lowpass", iterations=3), "lowpass"),
        (lambda: lapmesh.smooth(V, F, "taubin", mu=0.2), '"mu"'),
        (lambda: lapmesh.edit(V, F, roi=[1, 2, 5000], handles={1: (0, 0, 0)}), "5000"),
        (lambda: lapmesh.edit(V, F, roi=[1, 2], handles={9: (0, 0, 0)}), ""),
        (lambda: lapmesh.edit(V, F, roi=[1, 2], handles={1: (0, float("inf"), 0)}), "finite"),
        (lambda: lapmesh.edit(V, F, roi=[1, 2]), "handle"),
        (lambda: lapmesh.Editor(V, F, roi=[1, 2], handles=[4000]), "4000"),
        (lambda: lapmesh.roi(V, F, center=-1, radius=1), '"center"'),
        (lambda: lapmesh.filter(V, F, "lowpass", k=5, basis=(np.ones(3), np.ones((810, 4)))),
         "basis"),
    ]
    for call, message in cases:
        with pytest.raises(lapmesh.ParameterError, match=message):
            call()
    editor = lapmesh.Editor(V, F, roi=[1, 2, 3], handles=[1])
    with pytest.raises(lapmesh.InputError, match="1 x 3"):
        editor.move(np.zeros((2, 3)))
    with pytest.raises(lapmesh.InputError, match="finite"):
        editor.move([0, np.nan, 0])


def test_file_errors(tmp_path):
    with pytest.raises(lapmesh.InputError, match="missing.obj"):
        lapmesh.read(tmp_path / "missing.obj")
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(lapmesh.InputError):
        lapmesh.read(tmp_path / "bad.obj")
    V, F, _ = lapmesh.read(mesh_path("hand_lowres.obj"))
    with pytest.raises(lapmesh.Error):
        lapmesh.write(tmp_path / "no-such-dir" / "x.obj", V, F)
    assert issubclass(lapmesh.InputError, ValueError) and issubclass(lapmesh.IoError, OSError)
