// Wavefront OBJ: v (with an optional colour), vt and f statements; the others are skipped. A
// large file is split at line boundaries into chunks parsed on every core, then stitched.
#include <errno.h>
#include <omp.h>
#include <string.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "io/formats_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/io/layout.h"
#include "platform/memory.h"

namespace lapmesh::io {
namespace {

// Token separators within a line, as OBJ writers use them ('\r' for CRLF files).
bool is_separator(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// What one run of whole lines gives on its own. A chunk does not know how many vertices and vt
// lines come before it, so indices are kept as far as it can resolve them: positive ones are
// absolute, negative ones count from the chunk's first vertex (their slots are listed, and
// stitching adds the vertices before the chunk), and the fewest vertices / vt lines that must
// come before the chunk for every index to have been in range are recorded.
struct Chunk {
  ScratchVector<double> positions, colors, texcoords;  // colors: none until one appears
  ScratchVector<int> triangles;
  ScratchVector<int> corner_texcoords;  // kept once a corner has a vt index (-1 where absent)
  bool any_color = false, any_corner_texcoord = false;
  std::vector<std::size_t> relative_vertices, relative_texcoords;  // slots of the above
  long long vertices_needed = 0, texcoords_needed = 0;
};

// Parses the lines of `text`. `first` says the chunk starts the file: nothing comes before it,
// so an index out of range is reported at once, and line numbers are the file's. (A later
// chunk's problems are reported by parsing the whole file again: see read_obj.)
class ChunkParser {
 public:
  // `bytes`: the chunk's length, whose lines lines() is then given in one or more pieces.
  ChunkParser(std::size_t bytes, bool first) : first_(first) {
    // Room for as many coordinates and corners as the chunk has bytes, reserved before the
    // first line: typical lines need about half of it, and reserved pages cost nothing until
    // written (huge pages, platform/memory.h), where growing from empty would copy each array
    // through every smaller size, the smallest in small pages, each a first touch.
    out_.positions.reserve(bytes / sizeof(double));
    out_.triangles.reserve(bytes / sizeof(int));
  }

  // The chunk's lines in one piece.
  Chunk parse(std::string_view text) {
    lines(text);
    return take();
  }

  // The next whole lines of the chunk (the last without its newline only at the chunk's end).
  void lines(std::string_view text) {
    const char* p = text.data();
    const char* const end = p + text.size();
    while (p < end) {
      ++line_;
      const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
      if (!eol) eol = end;
      line_end_ = eol;
      while (p < eol && is_separator(*p)) ++p;
      const char* keyword = p;
      while (p < eol && !is_separator(*p)) ++p;
      const std::string_view word(keyword, p - keyword);
      if (word == "v")
        vertex(p);
      else if (word == "vt")
        texcoord(p);
      else if (word == "f")
        face(p);
      // Other statements (vn, g, o, s, usemtl, mtllib, comments) carry nothing we use: normals
      // of results are recomputed by whoever draws them.
      if (eol == end) break;
      p = eol + 1;
    }
  }

  Chunk take() { return std::move(out_); }

 private:
  [[noreturn]] void fail(const std::string& message) const {
    throw InputError("OBJ line " + std::to_string(line_) + ": " + message);
  }

  const char* skip(const char* p) const {
    while (p < line_end_ && is_separator(*p)) ++p;
    return p;
  }
  const char* token_end(const char* p) const {
    while (p < line_end_ && !is_separator(*p)) ++p;
    return p;
  }
  bool ends_token(const char* p) const { return p == line_end_ || is_separator(*p); }

  // The number that is the whole next token.
  double number(const char*& p, const char* what) {
    p = skip(p);
    double value = 0.0;
    auto [stop, ec] = std::from_chars(p, line_end_, value);
    if (stop == p || ec != std::errc() || !ends_token(stop))
      fail(std::string("expected a number for ") + what + ", found '" +
           std::string(p, token_end(p)) + "'");
    p = stop;
    return value;
  }

  void vertex(const char* p) {
    for (const char* axis : {"x", "y", "z"}) out_.positions.push_back(number(p, axis));
    // Optional per-vertex colour "v x y z r g b" (a common extension); colours are kept only
    // once one appears (white before it).
    p = skip(p);
    if (p < line_end_) {
      if (!out_.any_color) out_.colors.assign(out_.positions.size() - 3, 1.0);
      out_.any_color = true;
      for (const char* channel : {"red", "green", "blue"})
        out_.colors.push_back(number(p, channel));
    } else if (out_.any_color) {
      out_.colors.insert(out_.colors.end(), {1.0, 1.0, 1.0});
    }
  }

  void texcoord(const char* p) {
    out_.texcoords.push_back(number(p, "u"));
    p = skip(p);
    double value = 0.0;
    if (p < line_end_) {
      auto [stop, ec] = std::from_chars(p, line_end_, value);
      if (stop == p || ec != std::errc() || !ends_token(stop))
        fail("expected a number for v, found '" + std::string(p, token_end(p)) + "'");
    }
    out_.texcoords.push_back(value);
  }

  // An OBJ index (1-based, or negative: back from the last one read so far) among `count` read
  // so far in this chunk: the value to store, with `relative` set when it counts from the
  // chunk's start; `needed` grows to what the lines before the chunk must hold. False when it is
  // out of range for a chunk that starts the file.
  bool resolve(long long index, long long count, long long& needed, int& value, bool& relative) {
    if (index == 0) return false;
    relative = index < 0;
    const long long resolved = relative ? count + index : index - 1;  // no overflow: count >= 0
    value = static_cast<int>(resolved);
    // Before the chunk there must be more than index - 1 - count (positive) or at least
    // -resolved (negative) vertices; saturated for the most negative long long.
    const long long before = !relative ? index - count
                                       : (resolved == std::numeric_limits<long long>::min()
                                              ? std::numeric_limits<long long>::max()
                                              : -resolved);
    needed = std::max(needed, before);
    return !first_ || needed <= 0;
  }

  void face(const char* p) {
    polygon_.clear();
    bool any_texcoord = false;
    const long long vertex_count = static_cast<long long>(out_.positions.size() / 3);
    const long long texcoord_count = static_cast<long long>(out_.texcoords.size() / 2);
    for (p = skip(p); p < line_end_; p = skip(p)) {
      // v, v/vt, v//vn or v/vt/vn.
      const char* token = p;
      long long index = 0;
      auto [stop, ec] = std::from_chars(p, line_end_, index);
      if (stop == p || ec != std::errc() || !(ends_token(stop) || *stop == '/'))
        fail("malformed face index '" + std::string(token, token_end(token)) + "'");
      Corner corner;
      if (!resolve(index, vertex_count, out_.vertices_needed, corner.vertex, corner.relative))
        fail("face index " + std::to_string(index) + " out of range (" +
             std::to_string(vertex_count) + " vertices)");
      p = stop;
      if (p < line_end_ && *p == '/') {
        const char* vt = ++p;
        if (p < line_end_ && *p != '/' && !is_separator(*p)) {
          long long value = 0;
          auto [vt_stop, vt_ec] = std::from_chars(p, line_end_, value);
          if (vt_stop == p || vt_ec != std::errc() || !(ends_token(vt_stop) || *vt_stop == '/') ||
              !resolve(value, texcoord_count, out_.texcoords_needed, corner.texcoord,
                       corner.texcoord_relative)) {
            const char* vt_end = vt;
            while (vt_end < line_end_ && *vt_end != '/' && !is_separator(*vt_end)) ++vt_end;
            fail("texture coordinate index '" + std::string(vt, vt_end) + "' out of range (" +
                 std::to_string(texcoord_count) + " vt lines)");
          }
          any_texcoord = true;
        }
        p = token_end(p);  // the normal index, if any, is not used
      }
      polygon_.push_back(corner);
    }
    if (polygon_.size() < 3)
      fail("a face needs at least 3 vertices, found " + std::to_string(polygon_.size()));
    if (any_texcoord && !out_.any_corner_texcoord) {
      out_.corner_texcoords.assign(out_.triangles.size(), -1);
      out_.any_corner_texcoord = true;
    }
    const bool texcoords = out_.any_corner_texcoord;
    for (std::size_t k = 1; k + 1 < polygon_.size(); ++k)
      for (const Corner& c : {polygon_[0], polygon_[k], polygon_[k + 1]}) {
        if (c.relative) out_.relative_vertices.push_back(out_.triangles.size());
        out_.triangles.push_back(c.vertex);
        if (!texcoords) continue;
        if (c.texcoord_relative) out_.relative_texcoords.push_back(out_.corner_texcoords.size());
        out_.corner_texcoords.push_back(c.texcoord);
      }
  }

  struct Corner {
    int vertex = 0;
    int texcoord = -1;
    bool relative = false;
    bool texcoord_relative = false;
  };

  bool first_;
  std::size_t line_ = 0;
  const char* line_end_ = nullptr;
  Chunk out_;
  std::vector<Corner> polygon_;
};

// Offsets that split `bytes` into `count` runs of whole lines of about equal size.
std::vector<std::size_t> chunk_starts(std::string_view bytes, int count) {
  std::vector<std::size_t> starts{0};
  for (int i = 1; i < count; ++i) {
    std::size_t at = std::max(starts.back(), bytes.size() * i / count);
    const std::size_t newline = bytes.find('\n', at == 0 ? 0 : at - 1);
    at = newline == std::string_view::npos ? bytes.size() : newline + 1;
    starts.push_back(at);
  }
  starts.push_back(bytes.size());
  return starts;
}

// Below this a file is parsed on one thread: starting threads would cost more than they save.
constexpr std::size_t kBytesPerChunk = std::size_t{1} << 20;

}  // namespace

std::uint64_t obj_declared_triangles(std::string_view bytes) {
  std::uint64_t triangles = 0;
  const char* p = bytes.data();
  const char* const end = p + bytes.size();
  while (p < end) {
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
    if (!eol) eol = end;
    while (p < eol && is_separator(*p)) ++p;
    // The keyword as ChunkParser reads it: "f" then a separator or the line's end.
    if (p < eol && *p == 'f' && (p + 1 == eol || is_separator(p[1]))) {
      std::uint64_t corners = 0;
      for (++p; p < eol; ++p)
        if (!is_separator(*p) && is_separator(p[-1])) ++corners;
      if (corners >= 3) triangles += corners - 2;
    }
    p = eol + 1;
  }
  return triangles;
}

namespace {

// The chunks as one mesh, each chunk's arrays freed once copied. Nothing (the chunks left as they
// are) when one failed with an InputError or has indices that reach past the vertices or vt
// lines before it: those are reported by parsing the whole file on one thread. Other errors
// (out of memory) are thrown.
std::optional<Mesh> stitch(std::vector<Chunk>& parts,
                           const std::vector<std::exception_ptr>& errors) {
  const int chunks = static_cast<int>(parts.size());
  // Where each chunk's vertices, vt lines and triangles go among all of them.
  std::vector<long long> vertex_at(chunks + 1, 0), texcoord_at(chunks + 1, 0),
      triangle_at(chunks + 1, 0);
  bool stitchable = true, any_color = false;
  for (int c = 0; c < chunks; ++c) {
    if (errors[c]) {
      // Not an InputError (out of memory): nothing to report by line.
      try {
        std::rethrow_exception(errors[c]);
      } catch (const InputError&) {
      }
      stitchable = false;
      break;
    }
    const Chunk& part = parts[c];
    if (part.vertices_needed > vertex_at[c] || part.texcoords_needed > texcoord_at[c])
      stitchable = false;
    vertex_at[c + 1] = vertex_at[c] + static_cast<long long>(part.positions.size() / 3);
    texcoord_at[c + 1] = texcoord_at[c] + static_cast<long long>(part.texcoords.size() / 2);
    triangle_at[c + 1] = triangle_at[c] + static_cast<long long>(part.triangles.size() / 3);
    any_color |= part.any_color;
  }
  if (!stitchable) return std::nullopt;
  if (vertex_at[chunks] > std::numeric_limits<int>::max() ||
      texcoord_at[chunks] > std::numeric_limits<int>::max())
    throw InputError("OBJ: too many vertices (" + std::to_string(vertex_at[chunks]) + ")");

  Mesh mesh;
  const Eigen::Index n = vertex_at[chunks], m = triangle_at[chunks];
  mesh.positions.resize(n, 3);
  mesh.triangles.resize(m, 3);
  if (any_color) mesh.colors.resize(n, 3);
  advise_huge_pages(mesh.positions.data(), sizeof(double) * 3 * n);
  advise_huge_pages(mesh.triangles.data(), sizeof(int) * 3 * m);
  advise_huge_pages(mesh.colors.data(), sizeof(double) * mesh.colors.size());
  const bool layout = texcoord_at[chunks] > 0;
  Eigen::MatrixX2d texcoords(layout ? texcoord_at[chunks] : 0, 2);
  Eigen::MatrixX3i corner_texcoords(layout ? m : 0, 3);
#pragma omp parallel for schedule(static, 1) num_threads(chunks) if (chunks > 1)
  for (int c = 0; c < chunks; ++c) {
    Chunk& part = parts[c];
    for (std::size_t slot : part.relative_vertices) part.triangles[slot] += vertex_at[c];
    for (std::size_t slot : part.relative_texcoords) part.corner_texcoords[slot] += texcoord_at[c];
    using Rows3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
    using Rows3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
    const Eigen::Index rows = vertex_at[c + 1] - vertex_at[c];
    const Eigen::Index faces = triangle_at[c + 1] - triangle_at[c];
    mesh.positions.middleRows(vertex_at[c], rows) =
        Eigen::Map<Rows3d>(part.positions.data(), rows, 3);
    mesh.triangles.middleRows(triangle_at[c], faces) =
        Eigen::Map<Rows3i>(part.triangles.data(), faces, 3);
    if (any_color) {
      if (!part.any_color)
        mesh.colors.middleRows(vertex_at[c], rows).setOnes();
      else
        mesh.colors.middleRows(vertex_at[c], rows) =
            Eigen::Map<Rows3d>(part.colors.data(), rows, 3);
    }
    if (layout) {
      const Eigen::Index vt = texcoord_at[c + 1] - texcoord_at[c];
      texcoords.middleRows(texcoord_at[c], vt) =
          Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(
              part.texcoords.data(), vt, 2);
      if (!part.any_corner_texcoord)
        corner_texcoords.middleRows(triangle_at[c], faces).setConstant(-1);
      else
        corner_texcoords.middleRows(triangle_at[c], faces) =
            Eigen::Map<Rows3i>(part.corner_texcoords.data(), faces, 3);
    }
    part = Chunk();  // its memory back before the next chunk's copy
  }
  if (layout) {
    auto source = std::make_shared<SourceLayout>();
    source->vertex_count = mesh.vertex_count();
    source->texcoords = std::move(texcoords);
    source->corners = mesh.triangles;
    source->corner_texcoords = std::move(corner_texcoords);
    mesh.layout = std::move(source);
  }
  return std::optional<Mesh>(std::move(mesh));
}

// Where the line that holds byte `at - 1` of the file ends (the file's size if it does not): the
// file's counterpart of chunk_starts' search. Nothing when the file cannot be read there.
std::optional<std::size_t> next_line_start(int fd, std::size_t size, std::size_t at) {
  char probe[4096];
  for (std::size_t from = at == 0 ? 0 : at - 1; from < size;) {
    const ssize_t got =
        ::pread(fd, probe, std::min(sizeof probe, size - from), static_cast<off_t>(from));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return std::nullopt;
    if (const void* newline = std::memchr(probe, '\n', static_cast<std::size_t>(got)))
      return from + static_cast<std::size_t>(static_cast<const char*>(newline) - probe) + 1;
    from += static_cast<std::size_t>(got);
  }
  return size;
}

// Parses bytes [begin, end) of the file (whole lines) through a buffer of `window` bytes, grown
// only for a line longer than it. False when the file ends or fails before `end`.
bool parse_file_lines(int fd, std::size_t begin, std::size_t end, std::size_t window,
                      ChunkParser& parser) {
  std::size_t capacity = std::max<std::size_t>(window, 1);
  std::unique_ptr<char, FileBuffer::Free> buffer(static_cast<char*>(whole_huge_pages(capacity)));
  if (!buffer) throw std::bad_alloc();
  std::size_t have = 0;
  for (std::size_t at = begin; at < end || have > 0;) {
    if (at < end) {
      if (have == capacity) {  // a line longer than the buffer
        std::unique_ptr<char, FileBuffer::Free> larger(
            static_cast<char*>(whole_huge_pages(2 * capacity)));
        if (!larger) throw std::bad_alloc();
        std::memcpy(larger.get(), buffer.get(), have);
        buffer = std::move(larger);
        capacity *= 2;
      }
      const ssize_t got = ::pread(fd, buffer.get() + have, std::min(capacity - have, end - at),
                                  static_cast<off_t>(at));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) return false;
      have += static_cast<std::size_t>(got);
      at += static_cast<std::size_t>(got);
    }
    std::size_t whole = have;  // all of it at the run's end, else up to its last newline
    if (at < end) {
      const void* last = ::memrchr(buffer.get(), '\n', have);
      if (!last) continue;
      whole = static_cast<std::size_t>(static_cast<const char*>(last) - buffer.get()) + 1;
    }
    parser.lines(std::string_view(buffer.get(), whole));
    std::memmove(buffer.get(), buffer.get() + whole, have - whole);
    have -= whole;
  }
  return true;
}

// A file of this size is parsed in chunks of about this many bytes or more, one per thread.
int chunk_count(std::size_t bytes, int chunks) {
  if (chunks > 0) return chunks;
  return static_cast<int>(std::clamp<std::size_t>(bytes / kBytesPerChunk, 1,
                                                  static_cast<std::size_t>(omp_get_max_threads())));
}

}  // namespace

Mesh read_obj(std::string_view bytes, int chunks) {
  chunks = chunk_count(bytes.size(), chunks);
  const std::vector<std::size_t> starts = chunk_starts(bytes, chunks);
  std::vector<Chunk> parts(chunks);
  std::vector<std::exception_ptr> errors(chunks);
#pragma omp parallel for schedule(static, 1) num_threads(chunks) if (chunks > 1)
  for (int c = 0; c < chunks; ++c) {
    try {
      const std::string_view text = bytes.substr(starts[c], starts[c + 1] - starts[c]);
      parts[c] = ChunkParser(text.size(), c == 0).parse(text);
    } catch (...) {
      errors[c] = std::current_exception();
    }
  }
  if (std::optional<Mesh> mesh = stitch(parts, errors)) return std::move(*mesh);
  // A chunk after the first that failed, or whose indices reach past the vertices before it:
  // the whole file again on one thread, which reports the file's first problem with its line.
  if (errors[0]) std::rethrow_exception(errors[0]);
  return read_obj(bytes, 1);
}

std::optional<Mesh> read_obj_file(int fd, std::size_t size, int chunks, std::size_t window) {
  chunks = chunk_count(size, chunks);
  std::vector<std::size_t> starts{0};
  for (int i = 1; i < chunks; ++i) {
    const std::optional<std::size_t> at = next_line_start(
        fd, size, std::max(starts.back(), size * static_cast<std::size_t>(i) / chunks));
    if (!at) return std::nullopt;
    starts.push_back(*at);
  }
  starts.push_back(size);
  std::vector<Chunk> parts(chunks);
  std::vector<std::exception_ptr> errors(chunks);
  std::vector<char> read(chunks, 1);
#pragma omp parallel for schedule(static, 1) num_threads(chunks) if (chunks > 1)
  for (int c = 0; c < chunks; ++c) {
    try {
      ChunkParser parser(starts[c + 1] - starts[c], c == 0);
      read[c] = parse_file_lines(fd, starts[c], starts[c + 1], window, parser);
      parts[c] = parser.take();
    } catch (...) {
      errors[c] = std::current_exception();
    }
  }
  if (std::find(read.begin(), read.end(), 0) != read.end()) return std::nullopt;
  return stitch(parts, errors);
}

std::string write_obj(const Mesh& mesh) {
  std::string out;
  out.reserve(static_cast<size_t>(mesh.vertex_count()) * 64 + mesh.face_count() * 24);
  char buffer[160];
  const bool colored = mesh.colors.rows() == mesh.vertex_count();
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    int len = colored
                  ? std::snprintf(buffer, sizeof buffer, "v %.17g %.17g %.17g %.9g %.9g %.9g\n",
                                  mesh.positions(v, 0), mesh.positions(v, 1), mesh.positions(v, 2),
                                  mesh.colors(v, 0), mesh.colors(v, 1), mesh.colors(v, 2))
                  : std::snprintf(buffer, sizeof buffer, "v %.17g %.17g %.17g\n",
                                  mesh.positions(v, 0), mesh.positions(v, 1), mesh.positions(v, 2));
    out.append(buffer, static_cast<size_t>(len));
  }
  // An OBJ layout as read; a glTF layout's TEXCOORD_0 as vt (gltf_layout_as_obj).
  Eigen::VectorXi ids = mesh.layout ? layout_vertex_ids(mesh) : Eigen::VectorXi();
  SourceLayout from_gltf;
  const SourceLayout* layout = mesh.layout.get();
  if (ids.size() > 0 && !layout->glb.empty()) layout = &(from_gltf = gltf_layout_as_obj(*layout));
  if (ids.size() > 0 && layout->texcoords.rows() == 0) ids.resize(0);
  if (ids.size() == 0) {
    for (int f = 0; f < mesh.face_count(); ++f) {
      int len = std::snprintf(buffer, sizeof buffer, "f %d %d %d\n", mesh.triangles(f, 0) + 1,
                              mesh.triangles(f, 1) + 1, mesh.triangles(f, 2) + 1);
      out.append(buffer, static_cast<size_t>(len));
    }
    return out;
  }
  // The input's vt and its faces' corners, on the mesh's vertices: a face that welding or
  // cleaning collapsed is left out, as the mesh leaves it out.
  for (Eigen::Index t = 0; t < layout->texcoords.rows(); ++t) {
    int len = std::snprintf(buffer, sizeof buffer, "vt %.17g %.17g\n", layout->texcoords(t, 0),
                            layout->texcoords(t, 1));
    out.append(buffer, static_cast<size_t>(len));
  }
  for (Eigen::Index f = 0; f < layout->corners.rows(); ++f) {
    int v[3];
    for (int k = 0; k < 3; ++k) v[k] = ids[layout->corners(f, k)];
    if (v[0] < 0 || v[1] < 0 || v[2] < 0 || v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) continue;
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const int t = layout->corner_texcoords(f, k);
      int len = t >= 0 ? std::snprintf(buffer, sizeof buffer, " %d/%d", v[k] + 1, t + 1)
                       : std::snprintf(buffer, sizeof buffer, " %d", v[k] + 1);
      out.append(buffer, static_cast<size_t>(len));
    }
    out += '\n';
  }
  return out;
}

}  // namespace lapmesh::io
