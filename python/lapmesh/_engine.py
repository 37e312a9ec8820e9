"""The in-process functions: lapmesh's core on NumPy arrays and SciPy sparse matrices, through
the compiled module _lapmesh. Loaded on first use of one of them (lapmesh/__init__.py), so that
`import lapmesh` and the client need neither NumPy nor the compiled module."""
from typing import NamedTuple

import numpy as np
import scipy.sparse

from . import _fields, _progress
from ._errors import InputError

try:
    from . import _lapmesh
except ImportError as e:  # pragma: no cover - depends on the installation
    raise ImportError(
        "lapmesh's compiled module (_lapmesh) is missing: build it with CMake (docs/python.md); "
        "lapmesh.Client works without it") from e


class Mesh(NamedTuple):
    """A mesh as read: V (n x 3 float64), F (m x 3 int32), report (lapmesh info's fields)."""

    V: np.ndarray
    F: np.ndarray
    report: dict


def _arrays(V, F):
    """V as C-ordered float64 n x 3 and F as C-ordered int32 m x 3, or InputError saying why."""
    V = np.asarray(V)
    if V.dtype.kind not in "fiu":
        raise InputError(f"V must hold numbers (float64), got dtype {V.dtype}")
    if V.ndim != 2 or V.shape[1] != 3:
        raise InputError(f"V must be an n x 3 array, got shape {V.shape}")
    V = np.ascontiguousarray(V, dtype=np.float64)
    finite = np.isfinite(V).all(axis=1)
    if not finite.all():
        raise InputError(f"V[{int(np.argmin(finite))}] has a non-finite coordinate")
    F = np.asarray(F)
    if F.dtype.kind not in "iu":
        raise InputError(f"F must hold integer vertex ids, got dtype {F.dtype}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"F must be an m x 3 array, got shape {F.shape}")
    if F.shape[0] == 0:
        raise InputError("F has no triangle")
    bad = (F < 0) | (F >= V.shape[0])
    if bad.any():
        face = int(np.argmax(bad.any(axis=1)))
        raise InputError(f"F[{face}] = {F[face].tolist()} names a vertex not in "
                         f"[0, {V.shape[0]})")
    return V, np.ascontiguousarray(F, dtype=np.int32)


def read(path, weld="exact"):
    """Reads a mesh file (any format lapmesh reads), welds and cleans it as the CLI does: returns
    Mesh(V, F, report), vertex ids those of the welded, cleaned mesh. weld is the CLI's --weld:
    "exact" (vertices at bit-identical positions are one vertex), "off", or a tolerance relative
    to the bounding-box diagonal (a number, at most 0.01)."""
    import json

    weld = weld if isinstance(weld, str) else repr(float(weld))
    V, F, report = _lapmesh.read(str(path), weld)
    return Mesh(V, F, json.loads(report))


def write(path, V, F):
    """Writes a mesh, format from the file name's extension (obj, off, ply, stl, glb, ...)."""
    _lapmesh.write(str(path), *_arrays(V, F))


def laplacian(V, F, kind="cotan"):
    """The Laplacian L (n x n, positive semi-definite: L = D - W) as scipy.sparse.csr_matrix;
    kind "cotan", "graph" or "robust" (and what core's parser accepts)."""
    V, F = _arrays(V, F)
    data, indices, indptr = _lapmesh.laplacian_csr(V, F, str(kind))
    return scipy.sparse.csr_matrix((data, indices, indptr), shape=(len(V), len(V)))


def mass(V, F, kind="voronoi"):
    """The lumped mass matrix M (n x n diagonal) as scipy.sparse.csr_matrix; kind "voronoi" or
    "barycentric"."""
    V, F = _arrays(V, F)
    n = len(V)
    areas = _lapmesh.mass_diagonal(V, F, str(kind))
    return scipy.sparse.csr_matrix((areas, np.arange(n, dtype=np.int32),
                                    np.arange(n + 1, dtype=np.int32)), shape=(n, n))


def _run(work, progress, description):
    bar = _progress.progress_callable(progress, description)
    try:
        return work(bar)
    finally:
        _progress.close(bar)


def eigs(V, F, k=None, laplacian=None, mass=None, progress=None, basis_precision=None):
    """The k smallest eigenpairs of L phi = lambda M phi, as `lapmesh spectrum` computes them:
    (eigenvalues (k, ascending), vectors (n x k, Fortran order, M-orthonormal)). Defaults are the
    spectrum request's (k 100, laplacian "cotan", mass "voronoi"). basis_precision "float32"
    returns the vectors as float32 (half the memory; docs/eigenbasis.md states the error), the
    eigenvalues stay float64. progress: a callable taking the fraction done, or True for a bar on
    a terminal. Ctrl-C (KeyboardInterrupt) stops it."""
    V, F = _arrays(V, F)
    spec = _fields.fields(k=k, laplacian=laplacian, mass=mass, basis_precision=basis_precision)
    return _run(lambda bar: _lapmesh.eigs(V, F, spec, bar), progress, "spectrum")


def _basis(basis):
    if basis is None:
        return None, None
    try:
        eigenvalues, vectors = basis
    except (TypeError, ValueError):
        raise InputError("basis must be (eigenvalues, vectors) as lapmesh.eigs returns") from None
    eigenvalues = np.asarray(eigenvalues, dtype=np.float64)
    vectors = np.asarray(vectors)
    if vectors.dtype != np.float32:  # float32 vectors (eigs' basis_precision) stay float32
        vectors = np.asarray(vectors, dtype=np.float64)
    if eigenvalues.ndim != 1 or vectors.ndim != 2:
        raise InputError("basis must be (eigenvalues of length k, an n x k array)")
    if not (np.isfinite(eigenvalues).all() and np.isfinite(vectors).all()):
        raise InputError("basis has a non-finite value")
    return eigenvalues, vectors


def filter(V, F, type, *, k=None, frequencies=None, gains=None, t=None, laplacian=None,
           mass=None, basis=None, progress=None, basis_precision=None):
    """A spectral filter (lowpass k, bandreject frequencies, transfer gains, heat t) as
    `lapmesh filter` applies it: returns the new n x 3 positions. basis: (eigenvalues, vectors)
    from lapmesh.eigs with the same laplacian and mass, reused across calls (float32 vectors are
    read as they are); without it the pairs the filter reads are computed (heat: the spectrum's
    default k). basis_precision "float32" runs the filter on a float32 basis (the given one
    rounded, or the one computed)."""
    V, F = _arrays(V, F)
    spec = _fields.fields(type=type, k=k, frequencies=frequencies, gains=gains, t=t,
                          laplacian=laplacian, mass=mass, basis_precision=basis_precision)
    eigenvalues, vectors = _basis(basis)
    single = vectors is not None and vectors.dtype == np.float32
    wide, narrow = (None, vectors) if single else (vectors, None)
    return _run(lambda bar: _lapmesh.filter(V, F, spec, True, eigenvalues, wide, narrow, bar),
                progress, "spectrum")


def smooth(V, F, type, *, iterations=None, weights=None, lambda_=None, mu=None, t=None,
           mass=None):
    """Classical smoothing (laplacian_explicit lambda_, laplacian_implicit t and mass, taubin
    lambda_ and mu; each with weights and iterations) as `lapmesh filter` applies it: returns
    the new n x 3 positions. `lambda_` is the request's "lambda"."""
    V, F = _arrays(V, F)
    spec = _fields.fields(type=type, iterations=iterations, weights=weights, lambda_=lambda_,
                          mu=mu, t=t, mass=mass)
    return _lapmesh.filter(V, F, spec, False, None, None, None, None)


def roi(V, F, center, radius):
    """The vertices within `radius` of vertex `center` along edges (an edit's roi as a ball),
    ascending."""
    V, F = _arrays(V, F)
    return _lapmesh.roi(V, F, _fields.fields(center=center, radius=radius))


def edit(V, F, *, roi=None, handles=None, anchors=None, method=None, laplacian=None,
         iterations=None, axis=None, rate=None):
    """Laplacian or ARAP editing (method "laplacian", "arap") or the "stretch" preset, solved once
    as `lapmesh edit` does: returns the new n x 3 positions. roi: vertex ids or
    {"center": v, "radius": r}; handles: {vertex: (x, y, z)}, pairs (vertex, (x, y, z)) or
    triples (vertex, (x, y, z), region), region the radius along edges of the vertices that move
    with the handle."""
    V, F = _arrays(V, F)
    spec = _fields.fields(method=method, laplacian=laplacian, roi=roi, anchors=anchors,
                          handles=_fields.handles(handles), iterations=iterations, axis=axis,
                          rate=rate)
    return _lapmesh.edit(V, F, spec)["positions"]


class Editor:
    """An edit's session: the region and its factorisation built once, then move() per set of
    handle targets (a drag costs one solve per frame; ARAP continues from the previous frame
    until reset()). Takes edit()'s arguments; handles may be bare vertex ids (at rest until
    moved). After a move, `last` holds the solve's free_vertices, iterations, converged and
    energies (ARAP)."""

    def __init__(self, V, F, *, roi=None, handles=None, anchors=None, method=None,
                 laplacian=None, iterations=None, axis=None, rate=None):
        V, F = _arrays(V, F)
        spec = _fields.fields(method=method, laplacian=laplacian, roi=roi, anchors=anchors,
                              handles=_fields.handles(handles, V), iterations=iterations,
                              axis=axis, rate=rate)
        self._session = _lapmesh.Editor(V, F, spec)
        self.last = None

    @property
    def handles(self):
        return self._session.handles

    @property
    def roi(self):
        return self._session.roi

    @property
    def free_vertices(self):
        return self._session.free_vertices

    def move(self, targets=None, iterations=None):
        """New n x 3 positions with the handles at `targets` (one row per handle, in the order of
        `handles`; None: where the handles were given)."""
        if targets is not None:
            targets = np.asarray(targets, dtype=np.float64)
            if targets.ndim == 1:
                targets = targets.reshape(1, -1)
            if targets.shape != (len(self.handles), 3):
                raise InputError(f"targets must be {len(self.handles)} x 3 (one row per handle),"
                                 f" got shape {targets.shape}")
            if not np.isfinite(targets).all():
                raise InputError("targets must be finite")
        self.last = self._session.solve(targets, iterations)
        return self.last.pop("positions")

    def reset(self):
        """The next move starts from the rest shape again (ARAP)."""
        self._session.reset()


def tune_process():
    """All of lapmesh's process-wide solver settings (lapmesh/tuning.h), as the CLI sets them:
    OpenBLAS on one thread with its workers stopped for the whole process, NumPy's products
    included. Without it lapmesh sets OpenBLAS to one thread only during its own calls (and
    SuiteSparse's huge-page allocation at import), which gives the same results."""
    _lapmesh.tune_process()
