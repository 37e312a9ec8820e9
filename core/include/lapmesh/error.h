#pragma once
// Every error core throws, in one header. Each kind is mapped once to a CLI exit status
// (cli/main.cpp) and an HTTP status (server/http/errors.cpp):
//   InputError      2 / 400  the input is not usable: bytes that are not a triangle mesh, or a
//                            file given as input (a mesh, an @FILE list) that cannot be opened
//                            or read (read_file_bytes): the caller's mistake, as a bad file is
//   ParameterError  2 / 422  a parameter is out of its valid range
//   SolverError     1 / 422  a numerical method failed on this input (no factorisation, no
//                            convergence); the message says which and why
//   IoError         1 / 500  a file lapmesh writes (an output, the server's data dir) could not
//                            be written, or its own stored data read back (permissions, a
//                            broken disk); answered without the path
//   StorageFull     - / 507  an IoError for a full disk or quota (server/store.h; server only)
//   Cancelled       1 / -    long work was stopped on request
#include <stdexcept>
#include <string>

namespace lapmesh {

// The base of every lapmesh error.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The input (a file, its bytes) is malformed or unusable as a triangle mesh.
class InputError : public Error {
 public:
  using Error::Error;
};

// A parameter is out of its valid range (k too large, unknown vertex id, NaN target, ...).
class ParameterError : public Error {
 public:
  using Error::Error;
};

// A numerical method failed: a factorisation that does not exist or ran out of memory, an
// iteration that did not converge.
class SolverError : public Error {
 public:
  using Error::Error;
};

// The matrix to factorise is not (numerically) positive definite.
class NotPositiveDefinite : public SolverError {
 public:
  using SolverError::SolverError;
};

// A file lapmesh writes could not be opened or written, or data it stored could not be read
// back. (An input file that cannot be opened is an InputError: see the table above.)
class IoError : public Error {
 public:
  using Error::Error;
};

// Long work was stopped on request (a cancelled job).
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
};

}  // namespace lapmesh
