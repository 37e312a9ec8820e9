#pragma once
// The API's error codes, once: each an HTTP status, a stable machine-readable code and what it
// means (proto/openapi.yaml lists the same, checked by tests/server/test_api_errors.cpp), and the
// one error type HTTP handlers throw with one of them and a message a person can act on. The
// routing layer (http/errors.h) turns it into {"error": {"code", "message"}}.
#include <stdexcept>
#include <string>
#include <string_view>

namespace lapmesh::server {

struct ErrorCode {
  int status;
  std::string_view code;
  std::string_view meaning;
};

namespace api_errors {
// 400: what the request sent cannot be read.
inline constexpr ErrorCode invalid_request{
    400, "invalid_request",
    "the request cannot be read or framed safely (httplib's own status for what it refuses "
    "itself)"};
inline constexpr ErrorCode invalid_json{400, "invalid_json", "the body is not a JSON object"};
inline constexpr ErrorCode invalid_mesh{400, "invalid_mesh",
                                        "the upload is empty or not a mesh the server reads"};
inline constexpr ErrorCode invalid_input{400, "invalid_input",
                                         "the input is not usable as a triangle mesh"};
inline constexpr ErrorCode unauthorized{401, "unauthorized",
                                        "the server needs Authorization: Bearer <token>"};
inline constexpr ErrorCode not_found{404, "not_found", "no such mesh, job, route or eigenvector"};
inline constexpr ErrorCode not_computed{404, "not_computed",
                                        "the spectrum asked for is not computed yet"};
inline constexpr ErrorCode method_not_allowed{405, "method_not_allowed",
                                              "the path has no such method (Allow lists its own)"};
inline constexpr ErrorCode request_timeout{408, "request_timeout",
                                           "the request header or body arrived too slowly"};
inline constexpr ErrorCode spectrum_required{
    409, "spectrum_required", "a spectral filter needs a computed spectrum with enough pairs"};
inline constexpr ErrorCode base_unavailable{
    409, "base_unavailable",
    "the result named as base is no longer held: send its positions instead"};
inline constexpr ErrorCode too_large{
    413, "too_large", "the body is over a limit, or sent to a route that reads none"};
inline constexpr ErrorCode invalid_parameter{
    422, "invalid_parameter", "a parameter is out of its range, or the result would be"};
inline constexpr ErrorCode solver_failed{422, "solver_failed",
                                         "a numerical method failed on this input"};
inline constexpr ErrorCode header_too_large{431, "header_too_large",
                                            "the request header is over 64 KiB"};
inline constexpr ErrorCode client_closed{
    499, "client_closed", "the client left before its answer (recorded, never received)"};
inline constexpr ErrorCode internal{500, "internal",
                                    "an internal error (the server's log has the details)"};
inline constexpr ErrorCode storage_error{500, "storage_error",
                                         "the data dir cannot be read or written"};
inline constexpr ErrorCode busy{503, "busy", "no slot came free in time (with Retry-After)"};
inline constexpr ErrorCode overloaded{503, "overloaded", "too many jobs are queued"};
inline constexpr ErrorCode over_time_limit{503, "over_time_limit",
                                           "the request took longer than --max-request-seconds"};
inline constexpr ErrorCode out_of_memory{503, "out_of_memory",
                                         "the server ran out of memory for this request"};
inline constexpr ErrorCode insufficient_storage{
    507, "insufficient_storage",
    "the data dir's disk is full, or the store's index (--max-index-mb); nothing was stored"};
}  // namespace api_errors

// Every code above, in the order proto/openapi.yaml lists them.
inline constexpr const ErrorCode* kApiErrors[] = {&api_errors::invalid_request,
                                                  &api_errors::invalid_json,
                                                  &api_errors::invalid_mesh,
                                                  &api_errors::invalid_input,
                                                  &api_errors::unauthorized,
                                                  &api_errors::not_found,
                                                  &api_errors::not_computed,
                                                  &api_errors::method_not_allowed,
                                                  &api_errors::request_timeout,
                                                  &api_errors::spectrum_required,
                                                  &api_errors::base_unavailable,
                                                  &api_errors::too_large,
                                                  &api_errors::invalid_parameter,
                                                  &api_errors::solver_failed,
                                                  &api_errors::header_too_large,
                                                  &api_errors::client_closed,
                                                  &api_errors::internal,
                                                  &api_errors::storage_error,
                                                  &api_errors::busy,
                                                  &api_errors::overloaded,
                                                  &api_errors::over_time_limit,
                                                  &api_errors::out_of_memory,
                                                  &api_errors::insufficient_storage};

class ApiError : public std::runtime_error {
 public:
  ApiError(const ErrorCode& error, const std::string& message)
      : std::runtime_error(message), error_(&error) {}
  int status() const { return error_->status; }
  std::string code() const { return std::string(error_->code); }
  const ErrorCode& error() const { return *error_; }

 private:
  const ErrorCode* error_;
};

}  // namespace lapmesh::server
