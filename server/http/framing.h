#pragma once
// What a request sends besides its path: its Content-Length (parsed once, here), its body (read
// with the slow-body cut-off and the upload limit, a multipart form parsed from it), the body as
// a JSON object, and integer query parameters.
#include <cstddef>
#include <optional>

#include <nlohmann/json.hpp>

#include "server/memory_budget.h"
#include "server/net/httplib.h"
#include "server/net/request_context.h"

namespace lapmesh::server::http {

using Request = httplib::Request;
using Response = httplib::Response;

// The one message for a body over --max-upload-mb, however it was found out.
inline constexpr const char* kOverUploadLimit =
    "the request body is over the limit (--max-upload-mb)";

// The Content-Length the request announces (the poller let only decimal digits through), the
// largest size_t for one beyond it; nullopt without one.
std::optional<std::size_t> content_length(const Request& req);

// Reads the body into req.body, or a multipart form's fields into req.files (RFC 7578; a 400
// for a form that cannot be read, a 413 past 64 parts). `max_bytes` bounds the body as decoded:
// httplib applies its own limit to Content-Length only, not to chunked or gzip-encoded bodies
// (deflate packs up to about 1,000:1, so a 1 MB body may inflate to 1 GB). A body that may be
// large waits for a large-body slot of `context` (a 503 if none comes free in time); a body that
// stops arriving at a minimum rate is a 408. Either way, or over the limit (413), the
// connection closes after the answer. Such a body reserves, before it is read, its size from
// `bodies` (of unknown length, chunked or encoded: `max_bytes`), waiting as for the slot (then a
// 503); the reservation returned is to be held as long as the body.
std::optional<MemoryBudget::Reservation> read_body(Request& req, Response& res,
                                                   const httplib::ContentReader& content_reader,
                                                   std::size_t max_bytes, MemoryBudget& bodies,
                                                   net::RequestContext& context);

// The body as a JSON object: a 413 over 16 MiB, a 400 if it is not one.
nlohmann::json body_object(const Request& req);
// The same for `text` (a form's part); `what` names it in messages ("the body").
nlohmann::json json_object(std::string_view text, const std::string& what);

// Query parameter `name` as an integer in [lo, hi] (422 otherwise), `fallback` without it.
int query_int(const Request& req, const char* name, int fallback, int lo, int hi);
// A 0/1 query parameter, 0 without it.
bool query_flag(const Request& req, const char* name);

}  // namespace lapmesh::server::http
