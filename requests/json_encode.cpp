#include "requests/json_encode.h"

namespace lapmesh {

nlohmann::json to_json(const MeshReport& r) {
  return {
      {"vertices", r.vertices},
      {"faces", r.faces},
      {"components", r.components},
      {"boundary_loops", r.boundary_loops},
      {"non_manifold_edges", r.non_manifold_edges},
      {"non_manifold_vertices", r.non_manifold_vertices},
      {"degenerate_faces", r.degenerate_faces},
      {"negative_cotan_weights", r.negative_cotan_weights},
      {"welded_vertices", r.welded_vertices},
      {"removed_unreferenced_vertices", r.removed_unreferenced_vertices},
      {"removed_repeated_index_faces", r.removed_repeated_index_faces},
      {"bbox",
       {{"min", {r.bbox_min.x(), r.bbox_min.y(), r.bbox_min.z()}},
        {"max", {r.bbox_max.x(), r.bbox_max.y(), r.bbox_max.z()}}}},
      {"area", r.area},
      {"warnings", r.warnings},
  };
}

}  // namespace lapmesh

namespace lapmesh {
namespace {

// Length of the well-formed, printable UTF-8 sequence at the start of `s`, or 0.
std::size_t printable_sequence(std::string_view s) {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char lead = byte(0);
  if (lead < 0x80) return lead >= 0x20 && lead != 0x7f ? 1 : 0;
  std::size_t length;
  char32_t code;
  if (lead >= 0xc2 && lead <= 0xdf) {
    length = 2, code = lead & 0x1f;
  } else if (lead >= 0xe0 && lead <= 0xef) {
    length = 3, code = lead & 0x0f;
  } else if (lead >= 0xf0 && lead <= 0xf4) {
    length = 4, code = lead & 0x07;
  } else {
    return 0;  // a continuation byte, an overlong lead (C0, C1) or beyond U+10FFFF (F5..FF)
  }
  if (s.size() < length) return 0;
  for (std::size_t i = 1; i < length; ++i) {
    if ((byte(i) & 0xc0) != 0x80) return 0;
    code = (code << 6) | (byte(i) & 0x3f);
  }
  const bool overlong = (length == 3 && code < 0x800) || (length == 4 && code < 0x10000);
  const bool surrogate = code >= 0xd800 && code <= 0xdfff;
  const bool c1_control = code >= 0x80 && code <= 0x9f;
  if (overlong || surrogate || c1_control || code > 0x10ffff) return 0;
  return length;
}

}  // namespace

std::string printable_utf8(std::string_view text) {
  static const char hex[] = "0123456789abcdef";
  std::string out;
  out.reserve(text.size());
  while (!text.empty()) {
    if (const std::size_t length = printable_sequence(text)) {
      out.append(text.substr(0, length));
      text.remove_prefix(length);
    } else {
      const auto c = static_cast<unsigned char>(text.front());
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
      text.remove_prefix(1);
    }
  }
  return out;
}

}  // namespace lapmesh
