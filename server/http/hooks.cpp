#include "server/http/hooks.h"

#include <algorithm>
#include <cctype>
#include <string_view>

#include "server/api_error.h"
#include "server/http/errors.h"
#include "server/http/framing.h"

namespace lapmesh::server::http {
namespace {

constexpr const char* kNeedsToken = "this server needs \"Authorization: Bearer <token>\"";

// A request answered without its body being read: what follows on the connection is not a
// request, so it closes (the lingering close drops the body, and the client gets this answer
// rather than a reset or a 400 for its body's bytes).
void refuse_unread(const Request& req, Response& res, Metrics& metrics,
                   net::RequestContext& context, const ErrorCode& error, const std::string& message,
                   const char* label) {
  send_error(res, error, message);
  res.set_header("Connection", "close");
  set_server_timing(res, context.seconds_since_routing());
  context.close_after_answer();
  metrics.record(req.method, label, error.status, 0.0);
}

std::string no_route(const Request& req) { return "no route for " + req.method + " " + req.path; }
std::string not_a_method(const Request& req, const std::string& allow) {
  return req.method + " is not a method of " + req.path + " (allowed: " + allow + ")";
}

bool is_allowed(const std::string& allow, const std::string& method) {
  for (std::size_t at = 0; at < allow.size();) {
    const std::size_t end = std::min(allow.find(", ", at), allow.size());
    if (allow.compare(at, end - at, method) == 0) return true;
    at = end + 2;
  }
  return false;
}

bool token_matches(const std::string& given, const std::string& token) {
  // Constant time in the token's length, so the comparison leaks nothing about it.
  unsigned char diff = given.size() != token.size();
  for (std::size_t i = 0; i < token.size(); ++i)
    diff |= static_cast<unsigned char>(token[i] ^ (i < given.size() ? given[i] : 0));
  return diff == 0;
}

// "Authorization: Bearer <token>", the scheme in any case (RFC 9110, 11.1).
bool authorized(const Request& req, const std::string& token) {
  const std::string header = req.get_header_value("Authorization");
  constexpr std::string_view scheme = "bearer ";
  if (header.size() < scheme.size()) return false;
  for (std::size_t i = 0; i < scheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(header[i])) != scheme[i]) return false;
  return token_matches(header.substr(scheme.size()), token);
}

}  // namespace

void install_hooks(httplib::Server& http, std::shared_ptr<const Router> router, Metrics& metrics,
                   const HookOptions& options) {
  http.set_pre_routing_handler([token = options.token, &metrics, router,
                                max_body = options.max_body](const Request& req, Response& res) {
    net::RequestContext& context = this_request();
    context.begin_routing();
    // Framing that a proxy could read otherwise (two Content-Lengths, one beside
    // Transfer-Encoding, ...) never gets here: the poller answers it 400 (net/connection.cpp).
    // A body announced over the limit is refused before it is read: httplib would read and drop
    // all of it first, at whatever pace the client sends it, holding the connection's slot.
    if (const auto announced = content_length(req); announced && *announced > max_body) {
      refuse_unread(req, res, metrics, context, api_errors::too_large, kOverUploadLimit,
                    "(unmatched)");
      return httplib::Server::HandlerResponse::Handled;
    }
    // A request with neither framing header has no body (RFC 9112, 6.3); httplib would read one
    // until the connection closes or its read times out.
    if (!req.has_header("Content-Length") && !req.has_header("Transfer-Encoding"))
      const_cast<Request&>(req).set_header("Content-Length", "0");
    // A multi-range answer holds a copy of the body per range (1,500 ranges of a 1 MB file are
    // 1.5 GB): such requests get the whole body, as HTTP allows (RFC 9110, 14.2). The request
    // is httplib's own, handed over as const.
    if (req.ranges.size() > 1) {
      auto& request = const_cast<Request&>(req);
      request.ranges.clear();
      request.headers.erase("Range");
    }
    const bool has_body =
        req.has_header("Transfer-Encoding") || req.get_header_value("Content-Length") != "0";
    // The liveness probe (load balancers, Docker's HEALTHCHECK) needs no token: it tells only
    // that the server answers and its version.
    const bool probe = req.path == "/api/health" && (req.method == "GET" || req.method == "HEAD");
    if (!token.empty() && !probe && req.path.rfind("/api", 0) == 0 && !authorized(req, token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      if (has_body) {
        refuse_unread(req, res, metrics, context, api_errors::unauthorized, kNeedsToken,
                      "(unauthorized)");
      } else {
        send_error(res, api_errors::unauthorized, kNeedsToken);
        set_server_timing(res, context.seconds_since_routing());
        metrics.record(req.method, "(unauthorized)", api_errors::unauthorized.status, 0.0);
      }
      return httplib::Server::HandlerResponse::Handled;
    }
    // A body sent where no route reads one is refused before it is read (after auth): a 413, or a
    // 405 for a known path. httplib would read all of it (inflating a gzip body, past every limit
    // a body route applies) only to answer 404.
    if (has_body && !router->takes_body(req.method, req.path)) {
      const std::string allow = router->allowed_methods(req.path);
      if (!allow.empty() && !is_allowed(allow, req.method)) {
        res.set_header("Allow", allow);
        refuse_unread(req, res, metrics, context, api_errors::method_not_allowed,
                      not_a_method(req, allow), "(unmatched)");
      } else {
        refuse_unread(req, res, metrics, context, api_errors::too_large,
                      req.method + " " + req.path + " takes no request body", "(unmatched)");
      }
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  // What httplib answers by itself (no route, body over the limit, unreadable request) gets
  // the same JSON error shape as everything else.
  // httplib calls it outside its own try block: it must not throw.
  http.set_error_handler(httplib::Server::HandlerWithResponse([&metrics, router](const Request& req,
                                                                                 Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    try {
      net::RequestContext& context = this_request();
      set_server_timing(res, context.seconds_since_routing());
      // httplib knows routes per method: a known path with another method is a 405.
      if (res.status == 404)
        if (const std::string allow = router->allowed_methods(req.path); !allow.empty()) {
          res.status = 405;
          res.set_header("Allow", allow);
        }
      switch (res.status) {
        case 404:
          send_error(res, api_errors::not_found, no_route(req));
          break;
        case 413:
          send_error(res, api_errors::too_large, kOverUploadLimit);
          break;
        case 405:
          send_error(res, api_errors::method_not_allowed,
                     not_a_method(req, res.get_header_value("Allow")));
          break;
        default:
          send_error(res, res.status, api_errors::invalid_request, "the request could not be read");
      }
      // A request that could not be read (or whose body was not): what follows on the
      // connection cannot be trusted to start a request.
      if (res.status != 404 && res.status != 405) {
        res.set_header("Connection", "close");
        context.close_after_answer();
      }
      metrics.record(req.method, "(unmatched)", res.status, 0.0);
    } catch (...) {
      send_exception(req, res, std::current_exception());
    }
    return httplib::Server::HandlerResponse::Handled;
  }));
  // What escapes httplib's routing (the pre-routing handler, the wrappers around handlers).
  http.set_exception_handler([](const Request& req, Response& res, std::exception_ptr error) {
    send_exception(req, res, error);
  });
}

}  // namespace lapmesh::server::http
