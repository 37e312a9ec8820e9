"""lapmesh from Python (docs/python.md).

In process, on NumPy arrays (the compiled module _lapmesh, NumPy and SciPy): read, write,
laplacian, mass, eigs, filter, smooth, roi, edit, Editor, tune_process.
A client for `lapmesh serve`, standard library only: Client, RemoteMesh, Job.
Errors: Error and its kinds InputError, ParameterError, SolverError, IoError, Cancelled, ApiError.

The in-process names are loaded on first use, so `import lapmesh` and the client work where only
Python is installed.
"""
from ._errors import (ApiError, Cancelled, Error, InputError, IoError, ParameterError,
                      SolverError)
from .client import Client, Job, RemoteMesh

try:
    from ._version import __version__  # written by CMake from project(VERSION)
except ImportError:  # the source tree, not a build
    __version__ = "unknown"

_ENGINE = ("Mesh", "read", "write", "laplacian", "mass", "eigs", "filter", "smooth", "roi",
           "edit", "Editor", "tune_process")

__all__ = ["ApiError", "Cancelled", "Error", "InputError", "IoError", "ParameterError",
           "SolverError", "Client", "Job", "RemoteMesh", *_ENGINE]


def __getattr__(name):
    if name in _ENGINE:
        from . import _engine

        value = getattr(_engine, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'lapmesh' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_ENGINE))
