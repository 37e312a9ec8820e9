#include "server/http/errors.h"

#include <cstdio>
#include <new>

#include <nlohmann/json.hpp>

#include "lapmesh/error.h"
#include "requests/json_encode.h"
#include "server/http/encode.h"
#include "server/store.h"

namespace lapmesh::server::http {

using nlohmann::json;

namespace {
// What a 503 busy's Retry-After asks: a slot or memory is held by requests that take seconds.
constexpr const char* kRetryAfterSeconds = "5";
}  // namespace

void send_error(Response& res, int status, const ErrorCode& error, const std::string& message) {
  send_json(res, status,
            {{"error", {{"code", std::string(error.code)}, {"message", printable_utf8(message)}}}});
}

void send_error(Response& res, const ErrorCode& error, const std::string& message) {
  send_error(res, error.status, error, message);
}

void send_exception(const Request& req, Response& res, std::exception_ptr error) noexcept {
  const auto log = [&](const char* what) {
    std::fprintf(stderr, "lapmesh serve: %s %s: %s\n", printable_utf8(req.method).c_str(),
                 printable_utf8(req.path).c_str(), printable_utf8(what).c_str());
  };
  const auto internal = [&](const char* what) {
    std::fprintf(stderr, "lapmesh serve: internal error in %s %s: %s\n",
                 printable_utf8(req.method).c_str(), printable_utf8(req.path).c_str(),
                 printable_utf8(what).c_str());
    send_error(res, api_errors::internal,
               "internal server error (the server's log has the details)");
  };
  try {
    try {
      std::rethrow_exception(error);
    } catch (const ApiError& e) {
      // Every 503 busy says when to come back, whichever layer found no room.
      if (&e.error() == &api_errors::busy && !res.has_header("Retry-After"))
        res.set_header("Retry-After", kRetryAfterSeconds);
      send_error(res, e.error(), e.what());
    } catch (const InputError& e) {
      send_error(res, api_errors::invalid_input, e.what());
    } catch (const ParameterError& e) {
      send_error(res, api_errors::invalid_parameter, e.what());
    } catch (const SolverError& e) {
      send_error(res, api_errors::solver_failed, e.what());
    } catch (const StorageFull& e) {
      log(e.what());
      send_error(res, api_errors::insufficient_storage,
                 "the server's disk is full: nothing was stored; try again when space is freed");
    } catch (const IoError& e) {
      log(e.what());
      send_error(res, api_errors::storage_error, "the server could not read or write its data");
    } catch (const json::exception& e) {
      send_error(res, api_errors::invalid_parameter, e.what());
    } catch (const std::bad_alloc&) {
      send_error(res, api_errors::out_of_memory, "the server ran out of memory for this request");
    } catch (const std::exception& e) {
      internal(e.what());
    } catch (...) {
      internal("an exception of unknown type");
    }
  } catch (...) {
    // Encoding the answer itself failed (out of memory): a fixed body, or none.
    res.status = 500;
    try {
      res.set_content(R"({"error":{"code":"internal","message":"internal server error"}})",
                      "application/json");
    } catch (...) {
    }
  }
}

ApiError server_busy(Response& res, const char* what) {
  res.set_header("Retry-After", kRetryAfterSeconds);
  return ApiError(api_errors::busy, std::string("the server is busy: no slot for ") + what +
                                        " came free in time; try again in " + kRetryAfterSeconds +
                                        " s");
}

}  // namespace lapmesh::server::http
