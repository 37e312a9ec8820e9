// Stanford PLY: ASCII and binary (both byte orders), with faces given as polygons or as
// triangle strips (the "tristrips" element of classic scanned datasets).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "io/formats_internal.h"
#include "io/text_tokens.h"
#include "lapmesh/error.h"
#include "platform/memory.h"

namespace lapmesh::io {
namespace {

enum class Encoding { ascii, little_endian, big_endian };
enum class Type { int8, uint8, int16, uint16, int32, uint32, float32, float64 };

int size_of(Type type) {
  switch (type) {
    case Type::int8:
    case Type::uint8:
      return 1;
    case Type::int16:
    case Type::uint16:
      return 2;
    case Type::int32:
    case Type::uint32:
    case Type::float32:
      return 4;
    case Type::float64:
      return 8;
  }
  return 1;
}

bool parse_type(std::string_view name, Type* type) {
  static constexpr std::pair<std::string_view, Type> kTypes[] = {
      {"char", Type::int8},      {"int8", Type::int8},       {"uchar", Type::uint8},
      {"uint8", Type::uint8},    {"short", Type::int16},     {"int16", Type::int16},
      {"ushort", Type::uint16},  {"uint16", Type::uint16},   {"int", Type::int32},
      {"int32", Type::int32},    {"uint", Type::uint32},     {"uint32", Type::uint32},
      {"float", Type::float32},  {"float32", Type::float32}, {"double", Type::float64},
      {"float64", Type::float64}};
  for (const auto& [text, value] : kTypes)
    if (name == text) {
      *type = value;
      return true;
    }
  return false;
}

struct Property {
  std::string name;
  Type type = Type::float32;
  bool is_list = false;
  Type count_type = Type::uint8;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> properties;
};

struct Header {
  Encoding encoding = Encoding::ascii;
  std::vector<Element> elements;
  size_t body_offset = 0;  // first byte after end_header's line
  size_t body_line = 1;    // its line number, for ASCII messages
};

[[noreturn]] void fail(const std::string& message) { throw InputError("PLY: " + message); }

Header parse_header(std::string_view bytes) {
  Header header;
  size_t pos = 0, line_number = 0;
  bool have_format = false;
  while (true) {
    if (pos >= bytes.size()) fail("the header has no end_header line");
    size_t end = bytes.find('\n', pos);
    if (end == std::string_view::npos) end = bytes.size();
    std::string_view line = bytes.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = end + 1;
    ++line_number;
    TextTokens words(line, "PLY", '\0', line_number);
    const std::string_view keyword = words.next();
    if (line_number == 1) {
      if (keyword != "ply") fail("the file does not start with 'ply'");
    } else if (keyword == "format") {
      const std::string_view format = words.next();
      if (format == "ascii")
        header.encoding = Encoding::ascii;
      else if (format == "binary_little_endian")
        header.encoding = Encoding::little_endian;
      else if (format == "binary_big_endian")
        header.encoding = Encoding::big_endian;
      else
        words.fail("unknown format '" + std::string(format.substr(0, 40)) + "'");
      have_format = true;
    } else if (keyword == "element") {
      Element element;
      element.name = std::string(words.next());
      const long long count = words.integer("the element count");
      if (count < 0) words.fail("negative element count");
      element.count = static_cast<uint64_t>(count);
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) words.fail("a property before any element");
      Property property;
      std::string_view type = words.next();
      if (type == "list") {
        property.is_list = true;
        if (!parse_type(words.next(), &property.count_type)) words.fail("unknown list count type");
        if (property.count_type == Type::float32 || property.count_type == Type::float64)
          words.fail("a list count must be an integer type");
        type = words.next();
      }
      if (!parse_type(type, &property.type))
        words.fail("unknown property type '" + std::string(type.substr(0, 40)) + "'");
      property.name = std::string(words.next());
      header.elements.back().properties.push_back(std::move(property));
    } else if (keyword == "end_header") {
      break;
    } else if (keyword != "comment" && keyword != "obj_info" && !keyword.empty()) {
      words.fail("unexpected header keyword '" + std::string(keyword.substr(0, 40)) + "'");
    }
  }
  if (!have_format) fail("the header has no format line");
  for (const Element& element : header.elements)
    if (element.properties.empty() && element.count > 0)
      fail("element '" + element.name + "' has no properties");
  header.body_offset = std::min(pos, bytes.size());
  header.body_line = line_number + 1;
  return header;
}

// Reads the values of the body one at a time, in the file's encoding, never past its end.
class BodyReader {
 public:
  BodyReader(std::string_view body, Encoding encoding, size_t first_line)
      : body_(body), encoding_(encoding), tokens_(body, "PLY", '\0', first_line) {}

  double value(Type type, const std::string& what) {
    if (encoding_ == Encoding::ascii) return tokens_.number(what);
    const size_t size = static_cast<size_t>(size_of(type));
    if (body_.size() - pos_ < size) throw Truncated{};
    const double value = at(pos_, type);
    pos_ += size;
    return value;
  }

  // A binary list of exactly three vertex indices, each in [0, vertex_count), read at once: the
  // common face. False, with nothing consumed, for any other item (value() then reads it, and
  // reports what is wrong with it).
  bool triangle(Type count_type, Type index_type, uint64_t vertex_count, int* out) {
    if (encoding_ == Encoding::ascii) return false;
    const size_t count_size = static_cast<size_t>(size_of(count_type));
    const size_t index_size = static_cast<size_t>(size_of(index_type));
    if (body_.size() - pos_ < count_size + 3 * index_size || at(pos_, count_type) != 3)
      return false;
    for (int k = 0; k < 3; ++k) {
      const double index = at(pos_ + count_size + k * index_size, index_type);
      if (!(index >= 0 && index < static_cast<double>(vertex_count)) ||
          static_cast<double>(static_cast<long long>(index)) != index)
        return false;
      out[k] = static_cast<int>(index);
    }
    pos_ += count_size + 3 * index_size;
    return true;
  }

  bool at_end() { return encoding_ == Encoding::ascii ? tokens_.at_end() : pos_ >= body_.size(); }
  size_t remaining_bytes() const {
    return encoding_ == Encoding::ascii ? tokens_.remaining_bytes() : body_.size() - pos_;
  }
  [[noreturn]] void fail(const std::string& message) const {
    if (encoding_ == Encoding::ascii) tokens_.fail(message);
    throw InputError("PLY: " + message);
  }

  struct Truncated {};

 private:
  // The binary value of `type` at `offset` (in bounds) as a double.
  double at(size_t offset, Type type) const {
    const int size = size_of(type);
    unsigned char raw[8];
    std::memcpy(raw, body_.data() + offset, size);
    const bool swap =
        (encoding_ == Encoding::big_endian) == (std::endian::native == std::endian::little);
    if (swap)
      for (int i = 0; i < size / 2; ++i) std::swap(raw[i], raw[size - 1 - i]);
    switch (type) {
      case Type::int8:
        return static_cast<int8_t>(raw[0]);
      case Type::uint8:
        return raw[0];
      case Type::int16:
        return load<int16_t>(raw);
      case Type::uint16:
        return load<uint16_t>(raw);
      case Type::int32:
        return load<int32_t>(raw);
      case Type::uint32:
        return load<uint32_t>(raw);
      case Type::float32:
        return load<float>(raw);
      case Type::float64:
        return load<double>(raw);
    }
    return 0.0;
  }

  template <typename T>
  static double load(const unsigned char* raw) {
    T value;
    std::memcpy(&value, raw, sizeof value);
    return static_cast<double>(value);
  }

  std::string_view body_;
  Encoding encoding_;
  TextTokens tokens_;
  size_t pos_ = 0;
};

// Smallest number of bytes one binary item of the element takes (lists may be empty).
size_t min_item_bytes(const Element& element) {
  size_t bytes = 0;
  for (const Property& property : element.properties)
    bytes += size_of(property.is_list ? property.count_type : property.type);
  return std::max<size_t>(bytes, 1);
}

std::string plural(const std::string& name) {
  if (name == "vertex") return "vertices";
  return name + "s";
}

long long to_index(double value, BodyReader& reader, const Element& element, uint64_t item) {
  if (!(value >= -2147483648.0 && value <= 2147483647.0) || value != static_cast<long long>(value))
    reader.fail(element.name + " " + std::to_string(item) + ": " + std::to_string(value) +
                " is not a valid vertex index");
  return static_cast<long long>(value);
}

}  // namespace

std::uint64_t ply_declared_faces(std::string_view bytes) {
  for (const Element& element : parse_header(bytes).elements)
    if (element.name == "face") return element.count;
  return 0;
}

Mesh read_ply(std::string_view bytes) {
  const Header header = parse_header(bytes);
  BodyReader reader(bytes.substr(header.body_offset), header.encoding, header.body_line);

  // On huge pages (platform/memory.h): a binary file's are reserved at their full size at once.
  ScratchVector<double> positions, colors, normals;
  ScratchVector<int> triangles;
  std::vector<long long> list;
  bool has_vertices = false, has_colors = false, has_normals = false;
  uint64_t vertex_count = 0;
  for (const Element& element : header.elements) {
    // A binary header's counts are checked against the bytes that follow before anything is
    // reserved (ASCII storage only grows with the values actually read).
    const bool binary = header.encoding != Encoding::ascii;
    const size_t item_bytes = min_item_bytes(element);
    if (binary && element.count > reader.remaining_bytes() / item_bytes) {
      const bool fixed_size = std::none_of(element.properties.begin(), element.properties.end(),
                                           [](const Property& p) { return p.is_list; });
      if (fixed_size)
        fail("file truncated: expected " + std::to_string(element.count) + " " +
             plural(element.name) + ", got data for " +
             std::to_string(reader.remaining_bytes() / item_bytes));
      fail("file truncated: the header claims " + std::to_string(element.count) + " " +
           plural(element.name) + " but only " + std::to_string(reader.remaining_bytes()) +
           " bytes of data follow it");
    }
    const bool is_vertex = element.name == "vertex";
    const bool is_face = element.name == "face";
    const bool is_strip = element.name == "tristrips";
    // Where each property goes: for vertices a slot of (x y z r g b nx ny nz), for faces and
    // strips the index list.
    std::vector<int> slot(element.properties.size(), -1);
    double color_scale[3] = {1, 1, 1};
    if (is_vertex) {
      if (has_vertices) fail("more than one vertex element");
      has_vertices = true;
      vertex_count = element.count;
      if (vertex_count > static_cast<uint64_t>(std::numeric_limits<int>::max()))
        fail("too many vertices (" + std::to_string(vertex_count) + ")");
      static constexpr const char* kSlots[] = {"x",    "y",  "z",  "red", "green",
                                               "blue", "nx", "ny", "nz"};
      for (size_t p = 0; p < element.properties.size(); ++p)
        for (int s = 0; s < 9; ++s)
          if (element.properties[p].name == kSlots[s] && !element.properties[p].is_list) {
            slot[p] = s;
            if (s >= 3 && s < 6) {
              const Type type = element.properties[p].type;
              color_scale[s - 3] = type == Type::uint8    ? 1.0 / 255
                                   : type == Type::uint16 ? 1.0 / 65535
                                                          : 1.0;
            }
          }
      int found = 0;
      for (int s : slot) found |= s >= 0 ? 1 << s : 0;
      if ((found & 7) != 7) fail("the vertex element needs x, y and z properties");
      has_colors = (found & 0x38) == 0x38;
      has_normals = (found & 0x1c0) == 0x1c0;
      if (binary) positions.reserve(element.count * 3);
    } else if (is_face || is_strip) {
      for (size_t p = 0; p < element.properties.size(); ++p)
        if (element.properties[p].is_list && (element.properties[p].name == "vertex_indices" ||
                                              element.properties[p].name == "vertex_index"))
          slot[p] = 0;
    }

    // Messages for each property, built once rather than per value.
    std::vector<std::string> labels;
    for (const Property& property : element.properties)
      labels.push_back(property.is_list ? "list '" + property.name + "'"
                                        : "property '" + property.name + "'");
    double vertex[9] = {0, 0, 0, 1, 1, 1, 0, 0, 0};
    // Faces that are one list of vertex indices: triangles are read at once (BodyReader::triangle).
    const bool index_list_only =
        is_face && element.properties.size() == 1 && element.properties[0].is_list && slot[0] == 0;
    if (index_list_only && binary) {
      const size_t triangle_bytes = static_cast<size_t>(size_of(element.properties[0].count_type) +
                                                        3 * size_of(element.properties[0].type));
      triangles.reserve(
          3 * std::min<uint64_t>(element.count, reader.remaining_bytes() / triangle_bytes));
    }
    for (uint64_t item = 0; item < element.count; ++item) {
      int triangle[3];
      if (index_list_only && has_vertices &&
          reader.triangle(element.properties[0].count_type, element.properties[0].type,
                          vertex_count, triangle)) {
        triangles.insert(triangles.end(), triangle, triangle + 3);
        continue;
      }
      try {
        if (reader.at_end()) throw BodyReader::Truncated{};
        for (size_t p = 0; p < element.properties.size(); ++p) {
          const Property& property = element.properties[p];
          if (!property.is_list) {
            const double value = reader.value(property.type, labels[p]);
            if (slot[p] >= 0) vertex[slot[p]] = value;
            continue;
          }
          const double count_value = reader.value(property.count_type, labels[p]);
          if (count_value < 0 || count_value > static_cast<double>(reader.remaining_bytes()))
            reader.fail(element.name + " " + std::to_string(item) + ": list '" + property.name +
                        "' claims " + std::to_string(static_cast<long long>(count_value)) +
                        " entries");
          const size_t count = static_cast<size_t>(count_value);
          list.clear();
          for (size_t k = 0; k < count; ++k) {
            const double value = reader.value(property.type, labels[p]);
            if (slot[p] == 0) list.push_back(to_index(value, reader, element, item));
          }
          if (slot[p] != 0) continue;
          auto where = [&] { return element.name + " " + std::to_string(item); };
          for (long long index : list)
            if ((index < 0 && !(is_strip && index == -1)) ||
                (has_vertices && index >= static_cast<long long>(vertex_count)))
              reader.fail(where() + ": vertex index " + std::to_string(index) + " out of range (" +
                          std::to_string(vertex_count) + " vertices)");
          if (is_face) {
            if (list.size() < 3)
              reader.fail(where() + ": a face needs at least 3 vertices, found " +
                          std::to_string(list.size()));
            for (size_t k = 1; k + 1 < list.size(); ++k)
              triangles.insert(triangles.end(),
                               {static_cast<int>(list[0]), static_cast<int>(list[k]),
                                static_cast<int>(list[k + 1])});
          } else {
            // A strip a b c d ... makes (a b c), (c b d), ... : every other triangle is flipped to
            // keep one orientation. -1 restarts; repeated indices (the zero-area triangles that
            // join strips) are skipped.
            size_t start = 0;
            for (size_t k = 0; k <= list.size(); ++k) {
              if (k < list.size() && list[k] != -1) continue;
              for (size_t t = start; t + 2 < k; ++t) {
                long long a = list[t], b = list[t + 1], c = list[t + 2];
                if ((t - start) % 2 == 1) std::swap(a, b);
                if (a == b || b == c || a == c) continue;
                triangles.insert(triangles.end(),
                                 {static_cast<int>(a), static_cast<int>(b), static_cast<int>(c)});
              }
              start = k + 1;
            }
          }
        }
      } catch (const BodyReader::Truncated&) {
        fail("file truncated: expected " + std::to_string(element.count) + " " +
             plural(element.name) + ", got data for " + std::to_string(item));
      }
      if (is_vertex) {
        positions.insert(positions.end(), vertex, vertex + 3);
        if (has_colors)
          for (int k = 0; k < 3; ++k) colors.push_back(vertex[3 + k] * color_scale[k]);
        if (has_normals) normals.insert(normals.end(), vertex + 6, vertex + 9);
      }
    }
  }

  Mesh mesh;
  const Eigen::Index n = static_cast<Eigen::Index>(positions.size() / 3);
  using RowMajor3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  mesh.positions.resize(n, 3);
  advise_huge_pages(mesh.positions.data(), sizeof(double) * 3 * n);
  mesh.positions = Eigen::Map<RowMajor3d>(positions.data(), n, 3);
  if (has_colors) mesh.colors = Eigen::Map<RowMajor3d>(colors.data(), n, 3);
  if (has_normals) mesh.normals = Eigen::Map<RowMajor3d>(normals.data(), n, 3);
  mesh.triangles.resize(static_cast<Eigen::Index>(triangles.size() / 3), 3);
  advise_huge_pages(mesh.triangles.data(), sizeof(int) * triangles.size());
  mesh.triangles = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      triangles.data(), static_cast<Eigen::Index>(triangles.size() / 3), 3);
  return mesh;
}

std::string write_ply(const Mesh& mesh) {
  const bool colored = mesh.colors.rows() == mesh.vertex_count();
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment written by lapmesh\nelement vertex " +
      std::to_string(mesh.vertex_count()) +
      "\nproperty double x\nproperty double y\nproperty double z\n";
  if (colored) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "element face " + std::to_string(mesh.face_count()) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
  const size_t vertex_bytes = 24 + (colored ? 3 : 0);
  size_t pos = out.size();
  out.resize(pos + vertex_bytes * mesh.vertex_count() +
             13 * static_cast<size_t>(mesh.face_count()));
  auto put = [&](const auto& value) {
    static_assert(std::endian::native == std::endian::little,
                  "PLY writer assumes a little-endian host");
    std::memcpy(out.data() + pos, &value, sizeof value);
    pos += sizeof value;
  };
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    for (int k = 0; k < 3; ++k) put(mesh.positions(v, k));
    if (colored)
      for (int k = 0; k < 3; ++k)
        put(static_cast<uint8_t>(std::lround(std::clamp(mesh.colors(v, k), 0.0, 1.0) * 255.0)));
  }
  for (int f = 0; f < mesh.face_count(); ++f) {
    put(static_cast<uint8_t>(3));
    for (int k = 0; k < 3; ++k) put(static_cast<int32_t>(mesh.triangles(f, k)));
  }
  return out;
}

}  // namespace lapmesh::io
