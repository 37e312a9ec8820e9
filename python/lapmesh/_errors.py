"""The exceptions of the package: core's error kinds (raised by the compiled module) and the
service's errors (raised by the client), all under lapmesh.Error. Pure Python, so the client
needs nothing compiled."""


class Error(Exception):
    """The base of every lapmesh error."""


class InputError(Error, ValueError):
    """The input is not usable: a file that is not a triangle mesh, arrays of the wrong shape
    or dtype, a non-finite coordinate, a face naming a vertex that does not exist."""


class ParameterError(Error, ValueError):
    """A parameter is out of its valid range (the message names it and the range)."""


class SolverError(Error, ArithmeticError):
    """A numerical method failed on this input (no factorisation, no convergence)."""


class IoError(Error, OSError):
    """A file lapmesh writes could not be written."""


class Cancelled(Error):
    """Long work was stopped on request."""


class ApiError(Error):
    """An error answer of the service: `status` (HTTP), `code` and `message` as the server
    sent them ({"error": {"code", "message"}})."""

    def __init__(self, status, code, message):
        super().__init__(f"{status} {code}: {message}")
        self.status = status
        self.code = code
        self.message = message
