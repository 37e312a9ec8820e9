#pragma once
// The two text rules of HTTP header fields that the transport and the body reader share.
#include <algorithm>
#include <cctype>
#include <string_view>

namespace lapmesh::server::net {

// Whether two header names (or tokens) are equal, ignoring ASCII case.
inline bool equals_ignoring_case(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

// `text` without the spaces and tabs around it (a header value's optional whitespace).
inline std::string_view trim_whitespace(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

}  // namespace lapmesh::server::net
