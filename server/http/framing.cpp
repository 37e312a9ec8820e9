#include "server/http/framing.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <limits>
#include <string>
#include <string_view>

#include "server/api_error.h"
#include "server/http/errors.h"
#include "server/net/text.h"

namespace lapmesh::server::http {
namespace {

using net::equals_ignoring_case;
using net::trim_whitespace;
using nlohmann::json;

// A body must keep coming: after kBodyGraceSeconds it must average kMinBodyRate bytes/s. httplib
// bounds each read (3 s) but not the whole body, so without this a client sending a byte a second
// held its connection slot for as long as its Content-Length promised.
// The rate is also what keeps a large-body slot (net/connection_threads.h) held: 16 slow uploads
// just over a lower minimum (8 KiB/s) held all 16 for as long as their Content-Length promised.
constexpr double kBodyGraceSeconds = 5.0;
constexpr double kMinBodyRate = 16 * 1024.0;
// A body up to this is read without a large-body slot (net/connection_threads.h): the page's
// requests.
constexpr std::size_t kSmallBodyBytes = 64 * 1024;
// How long a request waits for a large-body slot before it is a 503 (with Retry-After): waiting,
// it holds a thread, and requests that only send their header would otherwise pile up until
// every thread waits.
constexpr auto kBodySlotPatience = std::chrono::seconds(10);

// A form's parts beyond what an upload needs (its "file" and a few fields) are refused: each is
// a field kept in memory however small its content.
constexpr std::size_t kMaxFormParts = 64;

// A parameter of a header value ("name" of `form-data; name="file"`), its quotes removed.
std::string header_parameter(std::string_view value, std::string_view name) {
  for (std::size_t at = value.find(';'); at != std::string_view::npos;) {
    const std::size_t next = value.find(';', at + 1);
    std::string_view parameter = trim_whitespace(value.substr(at + 1, next - (at + 1)));
    at = next;
    const std::size_t equals = parameter.find('=');
    if (equals == std::string_view::npos ||
        !equals_ignoring_case(trim_whitespace(parameter.substr(0, equals)), name))
      continue;
    std::string_view text = trim_whitespace(parameter.substr(equals + 1));
    if (text.size() >= 2 && text.front() == '"' && text.back() == '"')
      text = text.substr(1, text.size() - 2);
    return std::string(text);
  }
  return {};
}

// The parts of the multipart/form-data body in req.body into req.files; the body is emptied.
void read_multipart_form(Request& req) {
  const std::string boundary = header_parameter(req.get_header_value("Content-Type"), "boundary");
  const auto malformed = [](const std::string& why) {
    return ApiError(api_errors::invalid_request, "the multipart form could not be read: " + why);
  };
  if (boundary.empty()) throw malformed("its Content-Type names no boundary");
  const std::string delimiter = "--" + boundary, separator = "\r\n" + delimiter;
  const std::string_view body = req.body;
  std::size_t at = body.substr(0, delimiter.size()) == delimiter ? 0 : body.find(separator);
  if (at == std::string_view::npos) throw malformed("it has no part");
  at = body.find(delimiter, at) + delimiter.size();
  httplib::MultipartFormDataMap parts;
  for (;;) {
    if (body.substr(at, 2) == "--") break;  // the closing delimiter
    if (body.substr(at, 2) != "\r\n") throw malformed("a boundary line has text after it");
    at += 2;
    if (parts.size() == kMaxFormParts)
      throw ApiError(api_errors::too_large, "a multipart form may have at most " +
                                                std::to_string(kMaxFormParts) + " parts");
    httplib::MultipartFormData part;
    // Header lines up to a blank one.
    for (;;) {
      const std::size_t line_end = body.find("\r\n", at);
      if (line_end == std::string_view::npos) throw malformed("a part's header does not end");
      const std::string_view line = body.substr(at, line_end - at);
      at = line_end + 2;
      if (line.empty()) break;
      const std::size_t colon = line.find(':');
      if (colon == std::string_view::npos) throw malformed("a part's header line has no colon");
      const std::string_view name = trim_whitespace(line.substr(0, colon));
      const std::string_view value = trim_whitespace(line.substr(colon + 1));
      if (equals_ignoring_case(name, "Content-Disposition")) {
        part.name = header_parameter(value, "name");
        part.filename = header_parameter(value, "filename");
      } else if (equals_ignoring_case(name, "Content-Type")) {
        part.content_type = std::string(value);
      }
    }
    const std::size_t content_end = body.find(separator, at);
    if (content_end == std::string_view::npos) throw malformed("a part does not end");
    part.content = std::string(body.substr(at, content_end - at));
    at = content_end + separator.size();
    std::string name = part.name;
    parts.emplace(std::move(name), std::move(part));
  }
  req.files = std::move(parts);
  std::string().swap(req.body);
}

}  // namespace

std::optional<std::size_t> content_length(const Request& req) {
  const std::string length = req.get_header_value("Content-Length");
  if (length.empty()) return std::nullopt;
  std::size_t announced = 0;
  const auto [end, ec] = std::from_chars(length.data(), length.data() + length.size(), announced);
  if (ec == std::errc::result_out_of_range) return std::numeric_limits<std::size_t>::max();
  return announced;
}

std::optional<MemoryBudget::Reservation> read_body(Request& req, Response& res,
                                                   const httplib::ContentReader& content_reader,
                                                   std::size_t max_bytes, MemoryBudget& bodies,
                                                   net::RequestContext& context) {
  // A body that may be large (announced so, chunked, or encoded) waits for a slot of its own,
  // then for the memory it may take.
  const std::optional<std::size_t> announced = content_length(req);
  const bool encoded = req.has_header("Transfer-Encoding") || req.has_header("Content-Encoding");
  std::optional<MemoryBudget::Reservation> charged;
  if (!announced || *announced > kSmallBodyBytes || encoded) {
    const auto deadline = std::chrono::steady_clock::now() + kBodySlotPatience;
    if (!context.acquire(net::Slot::large_body, kBodySlotPatience)) {
      context.close_after_answer();  // the body is not read
      throw server_busy(res, "reading a large request body");
    }
    // A multipart form's parts are copied out of the body (read_multipart_form): twice its size.
    const std::size_t size = (announced && !encoded ? std::min(*announced, max_bytes) : max_bytes) *
                             (req.is_multipart_form_data() ? 2 : 1);
    charged = bodies.reserve(MemoryBudget::Use::upload, size,
                             [&deadline] { return std::chrono::steady_clock::now() < deadline; });
    if (!charged) {
      context.close_after_answer();
      throw server_busy(res, "the memory of a large request body");
    }
  }
  const auto start = std::chrono::steady_clock::now();
  std::size_t received = 0;
  bool too_slow = false, too_large = false;
  const auto keeps_coming = [&](std::size_t length) {
    received += length;
    if (received > max_bytes) {
      too_large = true;
      return false;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    too_slow = seconds > kBodyGraceSeconds && received < kMinBodyRate * seconds;
    return !too_slow;
  };
  // The whole body at once, a multipart form's boundaries and part headers included, so that
  // the limit counts every byte it decodes to (httplib's form parser counted only the parts'
  // contents: a body of empty parts escaped every limit). Grown by doubling, a large upload holds
  // its old and new buffers together (up to 3x its size) while the last megabytes come in.
  if (announced && !req.has_header("Content-Encoding"))
    req.body.reserve(std::min(*announced, max_bytes));
  const bool complete = content_reader([&](const char* data, std::size_t length) {
    req.body.append(data, length);
    return keeps_coming(length);
  });
  context.release(net::Slot::large_body);
  if (complete) {
    if (req.is_multipart_form_data()) read_multipart_form(req);
    return charged;
  }
  context.close_after_answer();  // the rest of the body is not a request
  if (res.status == 413 || too_large) throw ApiError(api_errors::too_large, kOverUploadLimit);
  if (too_slow) throw ApiError(api_errors::request_timeout, "the request body arrived too slowly");
  throw ApiError(api_errors::invalid_request, "the request body could not be read");
}

// JSON bodies are parameters, not data: parsed, they take many times their size in memory
// (docs/http-api.md, "Options and limits", has the figure), hence their own, smaller cap.
constexpr std::size_t kMaxJsonBody = std::size_t{16} << 20;

json json_object(std::string_view text, const std::string& what) {
  if (text.size() > kMaxJsonBody)
    throw ApiError(api_errors::too_large, "a JSON body may have at most 16 MiB");
  json parsed;
  try {
    parsed = json::parse(text);
  } catch (const json::parse_error& e) {
    throw ApiError(api_errors::invalid_json, what + " is not valid JSON: " + e.what());
  }
  if (!parsed.is_object())
    throw ApiError(api_errors::invalid_json, what + " must be a JSON object");
  return parsed;
}

json body_object(const Request& req) { return json_object(req.body, "the body"); }

int query_int(const Request& req, const char* name, int fallback, int lo, int hi) {
  if (!req.has_param(name)) return fallback;
  const std::string text = req.get_param_value(name);
  int value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || value < lo ||
      value > hi)
    throw ApiError(api_errors::invalid_parameter,
                   std::string("query parameter ") + name + " must be an integer in [" +
                       std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'");
  return value;
}

bool query_flag(const Request& req, const char* name) { return query_int(req, name, 0, 0, 1) == 1; }

}  // namespace lapmesh::server::http
