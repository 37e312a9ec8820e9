#pragma once
// The one error type HTTP handlers throw: a status, a stable machine-readable code and a message a
// person can act on. The routing layer turns it into {"error": {"code", "message"}}.
#include <stdexcept>
#include <string>

namespace lapmesh::server {

class ApiError : public std::runtime_error {
 public:
  ApiError(int status, std::string code, const std::string& message)
      : std::runtime_error(message), status_(status), code_(std::move(code)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }

 private:
  int status_;
  std::string code_;
};

}  // namespace lapmesh::server
