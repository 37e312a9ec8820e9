#pragma once
// Errors as answers: {"error": {"code", "message"}} with a code of the table (api_error.h), and
// the one mapping of every exception a handler or httplib's routing lets out to its answer.
#include <exception>
#include <string>

#include "server/api_error.h"
#include "server/net/httplib.h"

namespace lapmesh::server::http {

using Request = httplib::Request;
using Response = httplib::Response;

// The error answer; messages quote what the client sent, escaped to printable UTF-8.
void send_error(Response& res, const ErrorCode& error, const std::string& message);
// With another status than the table's: httplib's own, for what httplib refused itself.
void send_error(Response& res, int status, const ErrorCode& error, const std::string& message);

// The answer for an exception out of a handler, or out of httplib's routing: ApiError as it
// says, core's errors (lapmesh/error.h) by kind, anything else a 500 that names no internals (the
// message goes to stderr with the request). Never throws: it is the last net.
void send_exception(const Request& req, Response& res, std::exception_ptr error) noexcept;

// The 503 (with Retry-After) for a request that found no slot for `what` in time.
ApiError server_busy(Response& res, const char* what);

}  // namespace lapmesh::server::http
