#pragma once
// Typed errors: the CLI turns them into exit status 2, the server into 4xx answers.
#include <stdexcept>
#include <string>

namespace lapmesh {

// The input (a file, its bytes) is malformed or unusable as a triangle mesh.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A parameter is out of its valid range (k too large, unknown vertex id, NaN target, ...).
class ParameterError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Long work was stopped on request (a cancelled job).
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

}  // namespace lapmesh
