#include "server/net/connection.h"

#include <algorithm>
#include <cctype>
#include <optional>

#include "server/net/text.h"

namespace lapmesh::server::net {
namespace {

// A token character of a field name (RFC 9110, 5.6.2).
bool is_token_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) ||
         std::string_view("!#$%&'*+-.^_`|~").find(c) != std::string_view::npos;
}

}  // namespace

std::string framing_problem(std::string_view header) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if ((header[i] == '\n' && (i == 0 || header[i - 1] != '\r')) ||
        (header[i] == '\r' && i + 1 < header.size() && header[i + 1] != '\n'))
      return std::string(kBareLineEnd);
  header.remove_suffix(kHeaderEnd.size() - 2);  // the blank line; the last field's CRLF stays
  const std::size_t line_end = header.find("\r\n");
  const std::string_view request_line = header.substr(0, line_end);
  const std::size_t last_space = request_line.rfind(' ');
  const std::string_view version = last_space == std::string_view::npos
                                       ? std::string_view()
                                       : request_line.substr(last_space + 1);
  std::optional<std::string_view> length;
  std::string coding;  // Transfer-Encoding, every field's value joined
  bool has_coding = false;
  int hosts = 0;
  for (std::size_t at = line_end; at != std::string_view::npos && at + 2 <= header.size();) {
    const std::size_t next = header.find("\r\n", at + 2);
    const std::string_view line = header.substr(at + 2, next - (at + 2));
    at = next;
    if (line.empty()) continue;
    if (line.front() == ' ' || line.front() == '\t')
      return "a header line continues the one before it (obs-fold), which HTTP/1.1 no longer "
             "allows";
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) return "a header line has no colon";
    const std::string_view name = line.substr(0, colon);
    if (name.empty() || !std::all_of(name.begin(), name.end(), is_token_char))
      return "the header name '" + std::string(name.substr(0, 64)) +
             "' is not a token (no whitespace may come before the colon)";
    const std::string_view value = trim_whitespace(line.substr(colon + 1));
    if (std::any_of(value.begin(), value.end(), [](char c) {
          return (static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f;
        }))
      return "the value of header " + std::string(name) + " has a control character";
    if (equals_ignoring_case(name, "Content-Length")) {
      if (value.empty() ||
          !std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return "Content-Length must be a decimal number, got '" + std::string(value.substr(0, 64)) +
               "'";
      if (length && *length != value) return "the request has two different Content-Lengths";
      length = value;
    } else if (equals_ignoring_case(name, "Transfer-Encoding")) {
      if (has_coding) coding += ',';
      coding += value;
      has_coding = true;
    } else if (equals_ignoring_case(name, "Host")) {
      ++hosts;
    }
  }
  if (has_coding && length)
    return "a request may not have both Content-Length and Transfer-Encoding";
  if (has_coding && !equals_ignoring_case(trim_whitespace(coding), "chunked"))
    return "Transfer-Encoding must be exactly chunked, got '" + coding.substr(0, 64) + "'";
  if (hosts > 1) return "the request has more than one Host header";
  if (hosts == 0 && version == "HTTP/1.1") return "an HTTP/1.1 request needs a Host header";
  return {};
}

HeaderState header_state(Connection& c, const ConnectionLimits& limits) {
  const std::size_t length = c.header_length();
  if (length > limits.max_header_bytes || (length == 0 && c.buffered() > limits.max_header_bytes))
    return HeaderState::too_large;
  if (length == 0) return c.bare_line_end() ? HeaderState::malformed : HeaderState::incomplete;
  const bool framed = framing_problem(std::string_view(c.buffer.data() + c.begin, length)).empty();
  return framed ? HeaderState::complete : HeaderState::malformed;
}

}  // namespace lapmesh::server::net
