// Service::upload: an upload parsed, welded, validated against the server's limits and stored.
// Every limit is checked on what is decoded, and as early as it can be: declared counts before
// the parse, vertices and faces after cleaning.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/io/format.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/report.h"
#include "requests/json_encode.h"
#include "requests/requests.h"
#include "server/api_error.h"
#include "server/cache_keys.h"
#include "server/held_bytes.h"
#include "server/net/client_watch.h"
#include "server/service.h"

namespace lapmesh::server {
namespace {

std::string compact_number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", value);
  return text;
}

[[noreturn]] void too_many_faces(std::uint64_t faces, int max_vertices) {
  throw ApiError(api_errors::too_large,
                 "the mesh has " + std::to_string(faces) + " faces; this server accepts at most " +
                     std::to_string(2 * static_cast<std::uint64_t>(max_vertices)) +
                     " (2 x --max-vertices " + std::to_string(max_vertices) + ")");
}

// An upload's peak memory while it is parsed, cleaned and checked, over the server's memory before
// it: measured 200-220 bytes a face above its body in every format (docs/http-api.md,
// "Reliability"), most of it the cleaning's and the report's tables.
constexpr std::uint64_t kBytesPerFace = 256;

// The fewest bytes a face takes where a format declares no count: an ASCII STL facet's keywords
// and three vertex lines, a glTF triangle's three one-byte indices. A Draco body's faces are not
// bounded by its size (it is compressed): those, and any more than the server accepts, count
// as the most it accepts.
std::uint64_t most_faces(std::size_t body, MeshFormat format, std::uint64_t max_faces) {
  switch (format) {
    case MeshFormat::stl:
      return std::min<std::uint64_t>(max_faces, body / 64);
    case MeshFormat::gltf:
    case MeshFormat::glb:
      return std::min<std::uint64_t>(max_faces, body / 3);
    default:
      return max_faces;
  }
}

// The working memory an upload reserves before it is parsed (Service::memory).
std::uint64_t upload_parse_bytes(std::string_view bytes, MeshFormat format,
                                 std::optional<std::uint64_t> declared_faces,
                                 std::uint64_t max_faces) {
  const std::uint64_t faces =
      declared_faces ? *declared_faces : most_faces(bytes.size(), format, max_faces);
  return bytes.size() + kBytesPerFace * faces;
}

// How long an upload waits for working memory before it is a 503 (with Retry-After).
constexpr auto kUploadMemoryPatience = std::chrono::seconds(10);

std::string megabytes(std::uint64_t bytes) { return std::to_string((bytes + (1 << 20) - 1) >> 20); }

}  // namespace

Service::Upload Service::upload(std::string_view bytes, std::string name, const WeldOptions& weld) {
  name = printable_utf8(name);  // a label: stored and answered as JSON text
  const std::string weld_name = requests::weld_text(weld);
  const std::string id = mesh_id(bytes, weld_name);
  if (auto stored = store_.find(id)) return {*stored, false};
  // Given back to the system once the request is over (serve.cpp's MemoryTrimmer), refused or
  // not: a refused upload's parse left hundreds of MB resident with an idle cache.
  struct Counted {
    std::atomic<std::uint64_t>& count;
    bool large;
    ~Counted() {
      if (large) ++count;
    }
  } counted{large_uploads_, bytes.size() >= kLargeUpload};
  Mesh raw;
  MeshFormat format;
  // A triangle mesh has about two faces per vertex: more than twice the vertex limit cannot be
  // one within it. Declared counts are checked before parsing, which costs many times the body
  // (a 225 MB binary STL of 4.5M triangles peaked at 1.9 GB before its 413).
  const std::uint64_t max_faces = 2 * static_cast<std::uint64_t>(options_.max_vertices);
  std::optional<MemoryBudget::Reservation> reserved;
  try {
    format = detect_format(bytes, name);
    const auto declared = declared_face_count(bytes, format);
    if (declared && *declared > max_faces) too_many_faces(*declared, options_.max_vertices);
    // Before cleaning a mesh may hold every corner apart (a flat-shaded export: three vertices a
    // triangle), so up to 3 x max_faces vertices can still weld to one within the limit.
    if (const auto vertices = declared_vertex_count(bytes, format);
        vertices && *vertices > 3 * max_faces)
      throw ApiError(
          api_errors::too_large,
          "the file's scene declares " + std::to_string(*vertices) +
              " vertices (each node naming a mesh adds a copy of it); this server reads at most " +
              std::to_string(3 * max_faces) + " before cleaning (6 x --max-vertices " +
              std::to_string(options_.max_vertices) + ")");
    // Its parse's peak is reserved before the parse, beside the running jobs and the other
    // uploads being parsed: as many uploads parse at once as that memory allows. A small one
    // takes it from its own allowance (kSmallUploadBytes), never behind the jobs.
    const std::uint64_t need = upload_parse_bytes(bytes, format, declared, max_faces);
    const bool small = need <= kSmallUploadBytes;
    if (!small && need > options_.job_memory_bytes)
      throw ApiError(api_errors::too_large,
                     "parsing this upload needs about " + megabytes(need) +
                         " MB of working memory; this server has " +
                         megabytes(options_.job_memory_bytes) +
                         " MB for jobs and uploads together (--job-memory-mb)");
    {
      const auto deadline = std::chrono::steady_clock::now() + kUploadMemoryPatience;
      const WorkSlotYield yield;  // waiting, it keeps no work slot from other requests
      reserved = (small ? small_upload_memory_ : memory_)
                     .reserve(MemoryBudget::Use::upload, need,
                              [&deadline] { return std::chrono::steady_clock::now() < deadline; });
    }
    if (!reserved)
      throw ApiError(api_errors::busy,
                     "the server is busy: the memory to parse this upload (about " +
                         megabytes(need) +
                         " MB) did not come free in time beside the running jobs and uploads");
    raw = read_mesh(bytes, name);
  } catch (const InputError& e) {
    throw ApiError(api_errors::invalid_mesh, e.what());
  }
  if (static_cast<std::uint64_t>(raw.triangles.rows()) > max_faces)
    too_many_faces(raw.triangles.rows(), options_.max_vertices);
  CleaningStats stats;
  auto cleaned = std::make_shared<Mesh>(clean_mesh(raw, &stats, weld));
  raw = Mesh{};  // the parsed copy is not needed past cleaning: large uploads peak lower
  if (cleaned->vertex_count() > options_.max_vertices)
    throw ApiError(api_errors::too_large,
                   "the mesh has " + std::to_string(cleaned->vertex_count()) +
                       " vertices; this server accepts at most " +
                       std::to_string(options_.max_vertices) + " (--max-vertices)");
  // Faces out of proportion to the vertices (10^7 copies of one triangle) are repeats, not a
  // surface: refused rather than stored at gigabytes.
  if (cleaned->triangles.rows() > 8 * cleaned->vertex_count() + 1024)
    throw ApiError(api_errors::invalid_mesh,
                   "the mesh has " + std::to_string(cleaned->triangles.rows()) + " faces on " +
                       std::to_string(cleaned->vertex_count()) +
                       " vertices: more than 8 per vertex (a surface has about 2), so most repeat "
                       "others");
  // Operators, spectra and filters square coordinates and divide by areas: far beyond any real
  // scale, or without one triangle of non-zero area, they fail long after the upload (NaN
  // answers, "k must be between 1 and -1").
  for (int v = 0; v < cleaned->vertex_count(); ++v)
    if (cleaned->positions.row(v).cwiseAbs().maxCoeff() > kMaxCoordinate)
      throw ApiError(api_errors::invalid_mesh,
                     "vertex " + std::to_string(v) + " has a coordinate beyond ±1e15 (" +
                         compact_number(cleaned->positions.row(v).cwiseAbs().maxCoeff()) +
                         "); scale the mesh down");
  const MeshReport report = mesh_report(*cleaned, stats);
  if (report.faces == report.degenerate_faces)
    throw ApiError(api_errors::invalid_mesh,
                   "the mesh has no usable triangle: none of its " + std::to_string(report.faces) +
                       " faces has a non-zero area (and " +
                       std::to_string(stats.removed_repeated_index_faces) +
                       " were dropped for repeating a vertex)");
  // The API names formats by extension; the stored one also decides how the bytes are read back
  // (an OBJ that only its ".obj" name told apart from other text must stay readable).
  StoredMesh meta{id, name, extension(format), bytes.size(), report};
  meta.weld = weld_name;
  auto [stored, created] = store_.put(meta, bytes);
  cache_.put<Mesh>(keys::mesh(id), cleaned, mesh_bytes(*cleaned));
  return {std::move(stored), created};
}

}  // namespace lapmesh::server
