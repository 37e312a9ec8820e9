#include "lapmesh/clean.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <utility>
#include <vector>

#include "lapmesh/error.h"
#include "platform/memory.h"

namespace lapmesh {
namespace {

uint64_t bits(double value) {
  value += 0.0;  // -0 becomes +0
  uint64_t out;
  std::memcpy(&out, &value, sizeof out);
  return out;
}

uint64_t mix(uint64_t h) {  // the splitmix64 finaliser
  h ^= h >> 30;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 27;
  h *= 0x94D049BB133111EBull;
  return h ^ (h >> 31);
}

std::vector<char> used_vertices(const Mesh& mesh) {
  std::vector<char> used(mesh.vertex_count(), 0);
  char* mark = used.data();
  const int* corner = mesh.triangles.data();  // one pass over the corners, in memory order
  const Eigen::Index corners = mesh.triangles.size();
  Eigen::Index i = 0;
  // Four ids loaded before their four stores: a char store may alias the ids, so a plain loop
  // keeps each load behind the previous store.
  for (; i + 4 <= corners; i += 4) {
    const int a = corner[i], b = corner[i + 1], c = corner[i + 2], d = corner[i + 3];
    mark[a] = mark[b] = mark[c] = mark[d] = 1;
  }
  for (; i < corners; ++i) mark[corner[i]] = 1;
  return used;
}

// The coordinates' bits rotated apart and folded into one word (where coordinates vary only in
// their top bits, small integers or a grid, the three ranges land on different bits and stay
// distinct), times 2^64 / golden ratio: Fibonacci hashing, whose top bits (the table slot, then
// the tag) depend on every bit of the word, at one multiplication a vertex. Collisions cost a
// probe, never a wrong weld: positions are compared.
inline uint64_t position_hash(const double* x, const double* y, const double* z, Eigen::Index v) {
  return (bits(x[v]) ^ std::rotl(bits(y[v]), 21) ^ std::rotl(bits(z[v]), 42)) *
         0x9E3779B97F4A7C15ull;
}

// Open addressing on a power-of-two table, at most half full: about one probe per vertex. A slot
// is 32 bits, vertex + 1 in its low bits (0: empty) and the top of the position's hash in the
// bits the vertex ids leave free (16 for a mesh of 50k vertices, 10 for 4M), so positions are
// compared only when those agree (a weld, or one probe in 2^(free bits)); one slot per 4 bytes
// keeps a small mesh's table in the core's cache. std::unordered_map's node per entry would cost
// several times the reading of a binary mesh. The table holds distinct positions only: it is
// sized for a surface's (about half its triangle count, at most its vertices) and doubles if
// there are more, so a split mesh (each position repeated ~6 times) gets a table a sixth the
// size of one per vertex; it is allocated once, on huge pages when large.
// Only vertices a face uses take part, but which those are is looked up (used_vertices, a pass
// over every corner) only when a first repeated position is met: with no repeated position among
// all vertices every target is the vertex itself whoever uses it, which is what an indexed mesh
// (a glTF with shared vertices) comes to. `used` is empty until then, or given by the caller.
// If the vertices already in the table were all used, the pass goes on as if it had known;
// otherwise it starts again without the unused ones.
void weld_exact(const Mesh& mesh, std::vector<char> used, Eigen::VectorXi& target) {
  const Eigen::Index n = mesh.positions.rows();
  const double *x = mesh.positions.col(0).data(), *y = mesh.positions.col(1).data(),
               *z = mesh.positions.col(2).data();
  const size_t surface = static_cast<size_t>(mesh.face_count()) / 2 + 16;
  size_t size = std::bit_ceil(2 * std::min(static_cast<size_t>(n), surface) + 16), mask = size - 1;
  int size_bits = std::countr_zero(size);
  const int id_bits = std::bit_width(static_cast<uint32_t>(n));  // n <= INT_MAX: at most 31
  const uint32_t tag_mask = ~((uint32_t{1} << id_bits) - 1);
  // Fibonacci hashing: the slot is the product's top bits, the tag the 32 bits below them.
  auto slot_of = [&](uint64_t h) { return static_cast<size_t>(h >> (64 - size_bits)); };
  auto tag_of = [&](uint64_t h) {
    return static_cast<uint32_t>((h << size_bits) >> 32) & tag_mask;
  };
  ScratchVector<uint32_t> table;
  table.assign(size, 0);
  size_t filled = 0;
  // Doubles the table: each slot's hash is recomputed from its vertex's position.
  auto grow = [&] {
    ScratchVector<uint32_t> bigger;
    bigger.assign(2 * size, 0);
    size *= 2;
    mask = size - 1;
    ++size_bits;
    for (const uint32_t slot : table) {
      if (slot == 0) continue;
      const uint32_t id = slot & ~tag_mask;
      const uint64_t h = position_hash(x, y, z, id - 1);
      size_t i = slot_of(h);
      while (bigger[i] != 0) i = (i + 1) & mask;
      bigger[i] = tag_of(h) | id;
    }
    table.swap(bigger);
  };
  // The table is larger than the cache for large meshes: a vertex's slot is fetched a few
  // vertices ahead, so the misses overlap instead of following one another; each hash is
  // computed once, when its slot is fetched.
  constexpr Eigen::Index kAhead = 32;
  uint64_t ahead[kAhead];
  auto start = [&] {
    for (Eigen::Index v = 0; v < std::min(n, kAhead); ++v) ahead[v] = position_hash(x, y, z, v);
  };
  start();
  for (Eigen::Index v = 0; v < n; ++v) {
    const uint64_t h = ahead[v % kAhead];
    if (v + kAhead < n) {
      const uint64_t next = position_hash(x, y, z, v + kAhead);
      ahead[v % kAhead] = next;
      __builtin_prefetch(&table[slot_of(next)]);
    }
    if (!used.empty() && !used[v]) continue;
    const uint64_t bx = bits(x[v]), by = bits(y[v]), bz = bits(z[v]);
    const uint32_t tag = tag_of(h);
    for (size_t i = slot_of(h);; i = (i + 1) & mask) {
      const uint32_t slot = table[i];
      if (slot == 0) {
        table[i] = tag | static_cast<uint32_t>(v + 1);
        if (2 * ++filled > size) grow();
        break;
      }
      const auto u = static_cast<int32_t>((slot & ~tag_mask) - 1);
      if ((slot & tag_mask) == tag && bits(x[u]) == bx && bits(y[u]) == by && bits(z[u]) == bz) {
        if (used.empty()) {  // the first repeated position
          used = used_vertices(mesh);
          if (std::find(used.begin(), used.begin() + v, char{0}) != used.begin() + v) {
            std::fill(table.begin(), table.end(), 0);
            filled = 0;
            start();
            v = -1;
            break;
          }
          if (!used[v]) break;
        }
        target[v] = u;
        break;
      }
    }
  }
}

int find(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// A grid hash: cells are runs of the vertices sorted by cell, and a hash of cell -> run finds a
// point's neighbouring cells.
void weld_near(const Mesh& mesh, const std::vector<char>& used, double relative,
               Eigen::VectorXi& target) {
  const int n = mesh.vertex_count();
  std::vector<int> vertices;
  for (int v = 0; v < n; ++v)
    if (used[v]) vertices.push_back(v);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (int v : vertices) {
    lo = lo.cwiseMin(mesh.positions.row(v).transpose());
    hi = hi.cwiseMax(mesh.positions.row(v).transpose());
  }
  const double tolerance = relative * (hi - lo).norm();
  if (!(tolerance > 0)) {  // a single point, or no extent at all: only exact duplicates merge
    weld_exact(mesh, used, target);
    return;
  }
  // Cells twice the tolerance wide: along each axis a point within the tolerance of p lies in
  // p's cell or in the neighbour on the side of the cell p is nearer to, so 8 cells are probed
  // rather than 27.
  const double width = 2 * tolerance;
  using Cell = std::array<int64_t, 3>;
  auto cell_of = [&](int v) {
    Cell c;
    for (int k = 0; k < 3; ++k)
      c[k] = static_cast<int64_t>(std::floor((mesh.positions(v, k) - lo[k]) / width));
    return c;
  };
  auto near_side = [&](int v, int k, const Cell& c) -> int64_t {
    return (mesh.positions(v, k) - lo[k]) / width - static_cast<double>(c[k]) < 0.5 ? -1 : 1;
  };
  auto cell_hash = [](const Cell& c) {
    return mix(static_cast<uint64_t>(c[0]) ^
               mix(static_cast<uint64_t>(c[1]) ^ mix(static_cast<uint64_t>(c[2]))));
  };
  std::vector<Cell> cells(n);
  for (int v : vertices) cells[v] = cell_of(v);
  std::sort(vertices.begin(), vertices.end(),
            [&](int a, int b) { return cells[a] != cells[b] ? cells[a] < cells[b] : a < b; });
  // Run starts in an open-addressing table keyed by cell.
  const size_t size = std::bit_ceil(2 * vertices.size() + 16), mask = size - 1;
  std::vector<int> run_table(size, -1);  // index into `vertices` of a run's first vertex
  for (size_t i = 0; i < vertices.size(); ++i) {
    if (i > 0 && cells[vertices[i]] == cells[vertices[i - 1]]) continue;
    size_t slot = cell_hash(cells[vertices[i]]) & mask;
    while (run_table[slot] >= 0) slot = (slot + 1) & mask;
    run_table[slot] = static_cast<int>(i);
  }
  auto run_of = [&](const Cell& c) -> int {
    for (size_t slot = cell_hash(c) & mask; run_table[slot] >= 0; slot = (slot + 1) & mask)
      if (cells[vertices[run_table[slot]]] == c) return run_table[slot];
    return -1;
  };
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  const double squared = tolerance * tolerance;
  for (int v : vertices) {
    const Cell c = cells[v];
    const Cell side{near_side(v, 0, c), near_side(v, 1, c), near_side(v, 2, c)};
    for (int dx = 0; dx <= 1; ++dx)
      for (int dy = 0; dy <= 1; ++dy)
        for (int dz = 0; dz <= 1; ++dz) {
          const Cell neighbour{c[0] + dx * side[0], c[1] + dy * side[1], c[2] + dz * side[2]};
          int i = run_of(neighbour);
          if (i < 0) continue;
          for (; i < static_cast<int>(vertices.size()) && cells[vertices[i]] == neighbour; ++i) {
            const int u = vertices[i];
            if (u >= v || (mesh.positions.row(u) - mesh.positions.row(v)).squaredNorm() > squared)
              continue;
            const int a = find(parent, u), b = find(parent, v);
            parent[std::max(a, b)] = std::min(a, b);  // the lowest id stays the root
          }
        }
  }
  for (int v = 0; v < n; ++v) target[v] = find(parent, v);
}

}  // namespace

Eigen::VectorXi weld_targets(const Mesh& mesh, const WeldOptions& weld) {
  const int n = mesh.vertex_count();
  Eigen::VectorXi target = Eigen::VectorXi::LinSpaced(n, 0, n - 1);
  if (weld.mode == WeldOptions::Mode::tolerance && !(weld.tolerance >= 0))
    throw ParameterError("the weld tolerance must be a number >= 0");
  if (weld.mode == WeldOptions::Mode::off || n == 0) return target;
  if (weld.mode == WeldOptions::Mode::exact || weld.tolerance == 0)
    weld_exact(mesh, {}, target);
  else
    weld_near(mesh, used_vertices(mesh), weld.tolerance, target);
  return target;
}

namespace {

// What cleaning keeps: each input vertex's weld target, the faces without a repeated vertex id
// (in order) and each input vertex's cleaned id (-1: unused), `next` of them.
struct Kept {
  Eigen::VectorXi target;
  ScratchVector<int> faces, new_id;
  int next = 0, welded = 0;
};

Kept kept_of(const Mesh& mesh, CleaningStats* stats, const WeldOptions& weld) {
  const int n = mesh.vertex_count();
  Kept kept;
  kept.target = weld_targets(mesh, weld);
  const Eigen::VectorXi& target = kept.target;
  // Large arrays on huge pages (platform/memory.h): on a mesh of a million faces their small
  // pages' first touches cost more than the loops over them.
  kept.faces.reserve(mesh.face_count());
  ScratchVector<char> used;
  used.assign(n, 0);
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int a = target[mesh.triangles(f, 0)], b = target[mesh.triangles(f, 1)],
              c = target[mesh.triangles(f, 2)];
    if (a == b || b == c || a == c) continue;
    kept.faces.push_back(f);
    used[a] = used[b] = used[c] = 1;
  }
  kept.new_id.assign(n, -1);
  for (int v = 0; v < n; ++v) {
    if (used[v]) kept.new_id[v] = kept.next++;
    if (target[v] != v) ++kept.welded;
  }
  if (stats) {
    stats->welded_vertices = kept.welded;
    stats->removed_unreferenced_vertices = n - kept.welded - kept.next;
    stats->removed_repeated_index_faces = mesh.face_count() - static_cast<int>(kept.faces.size());
  }
  return kept;
}

// The kept vertices' positions, colours and normals (colours and normals only where the input has
// one a vertex), in input order, column by column.
void copy_vertices(const Mesh& mesh, const Kept& kept, Mesh& out) {
  const int n = mesh.vertex_count();
  const ScratchVector<int>& new_id = kept.new_id;
  out.positions.resize(kept.next, 3);
  if (mesh.colors.rows() == n) out.colors.resize(kept.next, 3);
  if (mesh.normals.rows() == n) out.normals.resize(kept.next, 3);
  for (Eigen::MatrixX3d* m : {&out.positions, &out.colors, &out.normals})
    advise_huge_pages(m->data(), sizeof(double) * m->size());
  const std::pair<const Eigen::MatrixX3d*, Eigen::MatrixX3d*> arrays[] = {
      {&mesh.positions, &out.positions},
      {&mesh.colors, &out.colors},
      {&mesh.normals, &out.normals}};
  for (const auto& [from, to] : arrays) {
    if (to->rows() == 0) continue;
    for (int k = 0; k < 3; ++k) {
      const double* source = from->col(k).data();
      double* target = to->col(k).data();
      for (int v = 0; v < n; ++v)
        if (new_id[v] >= 0) target[new_id[v]] = source[v];
    }
  }
}

// The kept faces in cleaned vertex ids, into `out` (which may be `faces` itself when every face is
// kept: each corner is read before it is written).
void copy_faces(const Eigen::MatrixX3i& faces, const Kept& kept, Eigen::MatrixX3i& out) {
  const Eigen::VectorXi& target = kept.target;
  const ScratchVector<int>& new_id = kept.new_id;
  const auto count = static_cast<Eigen::Index>(kept.faces.size());
  if (&out != &faces) {
    out.resize(count, 3);
    advise_huge_pages(out.data(), sizeof(int) * out.size());
  }
  for (int k = 0; k < 3; ++k) {
    const int* from = faces.col(k).data();
    int* to = out.col(k).data();
    for (Eigen::Index i = 0; i < count; ++i) to[i] = new_id[target[from[kept.faces[i]]]];
  }
}

void set_input_vertex_ids(const Kept& kept, Mesh& out) {
  const auto n = static_cast<int>(kept.new_id.size());
  out.input_vertex_ids.resize(n);
  advise_huge_pages(out.input_vertex_ids.data(), sizeof(int) * n);
  for (int v = 0; v < n; ++v) out.input_vertex_ids[v] = kept.new_id[kept.target[v]];
}

}  // namespace

Mesh clean_mesh(const Mesh& mesh, CleaningStats* stats, const WeldOptions& weld) {
  const Kept kept = kept_of(mesh, stats, weld);
  Mesh out;
  copy_vertices(mesh, kept, out);
  copy_faces(mesh.triangles, kept, out.triangles);
  set_input_vertex_ids(kept, out);
  out.layout = mesh.layout;
  return out;
}

Mesh clean_mesh(Mesh&& mesh, CleaningStats* stats, const WeldOptions& weld) {
  const Kept kept = kept_of(mesh, stats, weld);
  const int n = mesh.vertex_count();
  // What the copy would be, taken from the mesh where it is the input's: the vertex arrays when
  // every vertex stays where it is, the faces (renumbered in place) when every face is kept.
  const bool same_vertices = kept.welded == 0 && kept.next == n;
  const bool every_face = kept.faces.size() == static_cast<std::size_t>(mesh.face_count());
  Mesh out;
  if (same_vertices) {
    out.positions = std::move(mesh.positions);
    if (mesh.colors.rows() == n) out.colors = std::move(mesh.colors);
    if (mesh.normals.rows() == n) out.normals = std::move(mesh.normals);
  } else {
    copy_vertices(mesh, kept, out);
  }
  if (every_face) {
    if (!same_vertices) copy_faces(mesh.triangles, kept, mesh.triangles);
    out.triangles = std::move(mesh.triangles);
  } else {
    copy_faces(mesh.triangles, kept, out.triangles);
  }
  set_input_vertex_ids(kept, out);
  out.layout = std::move(mesh.layout);
  return out;
}

}  // namespace lapmesh
