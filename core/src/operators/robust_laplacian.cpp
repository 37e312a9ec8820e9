#include "lapmesh/robust_laplacian.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lapmesh/error.h"
#include "operators/laplacian_assembly.h"
#include "platform/memory.h"

// The intrinsic triangulation is a halfedge structure over edge lengths only (positions are
// read once, for the lengths and for ordering faces around non-manifold edges). Halfedges of
// the cover: 3 per face, 2m faces (front f = the input face, back m + f = its reversed copy).
// After flips a face may have repeated vertices and two vertices may be joined by several
// edges, or a vertex to itself: the structure needs none of the embedding's properties.

namespace lapmesh {
namespace {

using Index = std::int32_t;

constexpr double kFlipTolerance = 1e-6;  // geometry-central's default Delaunay tolerance
// The flips are bounded by this many per cover edge: the Delaunay flip algorithm terminates, and
// real meshes need well under one flip per edge; the bound only turns a bug into an error.
constexpr std::int64_t kMaxFlipsPerEdge = 100;

// Heron's formula in the numerically stable ordering (a >= b >= c), clamped at zero.
double triangle_area(double a, double b, double c) {
  if (a < b) std::swap(a, b);
  if (b < c) std::swap(b, c);
  if (a < b) std::swap(a, b);
  const double product = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
  return product > 0 ? 0.25 * std::sqrt(product) : 0.0;
}

struct Triangulation {
  ScratchVector<Index> next, tail, twin, edge;  // per halfedge
  ScratchVector<Index> edge_halfedge;           // per edge: one of its two halfedges
  ScratchVector<double> length;                 // per edge

  double len(Index h) const { return length[static_cast<size_t>(edge[h])]; }
  double area_of(Index h) const {
    const Index h1 = next[h], h2 = next[h1];
    return triangle_area(len(h), len(h1), len(h2));
  }
  // Half the cotangent of the angle opposite halfedge h, in h's face.
  double half_cot(Index h) const {
    const Index h1 = next[h], h2 = next[h1];
    const double a = len(h), b = len(h1), c = len(h2);
    return (b * b + c * c - a * a) / (8.0 * triangle_area(a, b, c));
  }
  double cotan_weight(Index e) const {
    const Index h = edge_halfedge[static_cast<size_t>(e)];
    return half_cot(h) + half_cot(twin[h]);
  }
};

// The input's distinct edges, numbered in order of first use (face by face): each front
// halfedge's edge, and each edge's front halfedges (a run of `sorted`).
struct InputEdges {
  ScratchVector<Index> of_halfedge;  // 3m
  ScratchVector<Index> sorted;       // the front halfedges, each edge's together, ascending
  std::vector<Index> run_start;      // per run (in `sorted` order), its start; one past the end
  std::vector<Index> edge_run;       // per edge, its run
  Index count() const { return static_cast<Index>(edge_run.size()); }
  const Index* begin(Index e) const { return sorted.data() + run_start[edge_run[e]]; }
  const Index* end(Index e) const { return sorted.data() + run_start[edge_run[e] + 1]; }
};

InputEdges input_edges(const ScratchVector<Index>& tail, const ScratchVector<Index>& next,
                       Index front_halfedges, int n) {
  const size_t hcount = static_cast<size_t>(front_halfedges);
  ScratchVector<Index> low(hcount), high(hcount);
#pragma omp parallel for schedule(static, 16384)
  for (Index h = 0; h < front_halfedges; ++h) {
    const Index a = tail[h], b = tail[next[h]];
    low[h] = std::min(a, b);
    high[h] = std::max(a, b);
  }
  // Bucket the halfedges by their lower vertex (counting sort), then sort each short bucket by
  // the higher vertex: O(m) and no global sort.
  std::vector<Index> bucket(static_cast<size_t>(n) + 1, 0);
  for (size_t h = 0; h < hcount; ++h) ++bucket[static_cast<size_t>(low[h]) + 1];
  for (int v = 0; v < n; ++v) bucket[v + 1] += bucket[v];
  InputEdges edges;
  edges.sorted.resize(hcount);
  {
    std::vector<Index> cursor(bucket.begin(), bucket.end() - 1);
    for (size_t h = 0; h < hcount; ++h) edges.sorted[cursor[low[h]]++] = Index(h);
  }
#pragma omp parallel for schedule(static, 4096)
  for (int v = 0; v < n; ++v)
    std::sort(edges.sorted.begin() + bucket[v], edges.sorted.begin() + bucket[v + 1],
              [&](Index a, Index b) { return high[a] != high[b] ? high[a] < high[b] : a < b; });

  // A run of equal (low, high) is one edge; its smallest halfedge comes first in the run, so
  // numbering runs by their first halfedge numbers edges in order of first use.
  ScratchVector<Index> run_at;
  run_at.assign(hcount, -1);  // at a run's first halfedge: the run's index
  for (size_t i = 0; i < hcount; ++i) {
    const Index h = edges.sorted[i];
    if (i == 0 || low[h] != low[edges.sorted[i - 1]] || high[h] != high[edges.sorted[i - 1]]) {
      run_at[h] = static_cast<Index>(edges.run_start.size());
      edges.run_start.push_back(Index(i));
    }
  }
  const Index runs = static_cast<Index>(edges.run_start.size());
  edges.run_start.push_back(static_cast<Index>(hcount));
  std::vector<Index> run_edge(static_cast<size_t>(runs));
  edges.edge_run.reserve(static_cast<size_t>(runs));
  for (size_t h = 0; h < hcount; ++h)
    if (run_at[h] >= 0) {
      run_edge[run_at[h]] = static_cast<Index>(edges.edge_run.size());
      edges.edge_run.push_back(run_at[h]);
    }
  edges.of_halfedge.resize(hcount);
#pragma omp parallel for schedule(static, 4096)
  for (Index r = 0; r < runs; ++r)
    for (Index i = edges.run_start[r]; i < edges.run_start[r + 1]; ++i)
      edges.of_halfedge[edges.sorted[i]] = run_edge[r];
  return edges;
}

// The front halfedges of one edge sorted by the angle of their face about the edge (descending,
// about the axis from the reference halfedge's tail to its tip), as geometry-central orders
// them; any consistent cyclic order gives the same gluing.
void sort_around_edge(std::vector<Index>& fan, Index reference, const Triangulation& t,
                      const Eigen::MatrixX3d& positions) {
  auto at = [&](Index v) { return Eigen::Vector3d(positions.row(v)); };
  const Eigen::Vector3d tail = at(t.tail[reference]);
  const Eigen::Vector3d axis = (at(t.tail[t.next[reference]]) - tail).normalized();
  Eigen::Vector3d test(1, 0, 0);
  if (std::abs(test.dot(axis)) > 0.9) test = Eigen::Vector3d(0, 1, 0);
  const Eigen::Vector3d x = test.cross(axis).normalized();
  const Eigen::Vector3d y = axis.cross(x).normalized();
  std::vector<std::pair<double, Index>> keyed;
  for (Index h : fan) {
    const Eigen::Vector3d out = (at(t.tail[t.next[t.next[h]]]) - tail).normalized();
    keyed.emplace_back(std::atan2(y.dot(out), x.dot(out)), h);
  }
  std::stable_sort(keyed.begin(), keyed.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (size_t i = 0; i < fan.size(); ++i) fan[i] = keyed[i].second;
}

// Steps 1 and 2: mollified lengths on the tufted cover.
Triangulation tufted_cover(const Eigen::MatrixX3d& positions, const Eigen::MatrixX3i& triangles,
                           double mollify_factor, double* mollification) {
  const Index m = static_cast<Index>(triangles.rows());
  // Front face f: halfedges 3f + k from corner k to k + 1. Back face m + f: corners (0, 2, 1),
  // so its halfedge 2 - k runs along front halfedge k, the other way.
  const Index back = 3 * m;
  const size_t hcount = static_cast<size_t>(m) * 6;
  Triangulation t;
  t.next.resize(hcount);
  t.tail.resize(hcount);
  t.twin.resize(hcount);
  t.edge.resize(hcount);
#pragma omp parallel for schedule(static, 16384)
  for (Index f = 0; f < m; ++f) {
    static constexpr int kBackCorner[3] = {0, 2, 1};
    for (int k = 0; k < 3; ++k) {
      t.next[3 * f + k] = 3 * f + (k + 1) % 3;
      t.tail[3 * f + k] = triangles(f, k);
      t.next[back + 3 * f + k] = back + 3 * f + (k + 1) % 3;
      t.tail[back + 3 * f + k] = triangles(f, kBackCorner[k]);
    }
  }
  auto other_sheet = [&](Index h) {
    return h < back ? back + 3 * (h / 3) + (2 - h % 3) : 3 * ((h - back) / 3) + (2 - h % 3);
  };

  const InputEdges input = input_edges(t.tail, t.next, back, static_cast<int>(positions.rows()));
  const Index input_edge_count = input.count();
  ScratchVector<double> length(static_cast<size_t>(input_edge_count));
#pragma omp parallel for schedule(static, 16384)
  for (Index e = 0; e < input_edge_count; ++e) {
    const Index h = *input.begin(e);
    length[e] = (positions.row(t.tail[h]) - positions.row(t.tail[t.next[h]])).norm();
  }
  // Summed in edge order on one thread: a reduction over the threads would round differently
  // for each thread count, and delta scales every weight.
  double sum = 0.0;
  for (Index e = 0; e < input_edge_count; ++e) sum += length[e];
  const double delta = input_edge_count ? mollify_factor * sum / double(input_edge_count) : 0.0;
  double epsilon = 0.0;
#pragma omp parallel for schedule(static, 16384) reduction(max : epsilon)
  for (Index h = 0; h < back; ++h) {
    const Index h1 = t.next[h], h2 = t.next[h1];
    const double a = length[input.of_halfedge[h]], b = length[input.of_halfedge[h1]],
                 c = length[input.of_halfedge[h2]];
    epsilon = std::max(epsilon, c - a - b + delta);
  }
  for (double& l : length) l += epsilon;
  *mollification = epsilon;

  // Glue around each input edge: with the front halfedges h_0..h_{j-1} in cyclic order, the
  // copy of h_i running along the reference direction meets the copy of h_{i+1} running against
  // it. The input edge's own id goes to the last pair, new ids to the others (geometry-central's
  // numbering, which fixes the order the flips start in).
  t.length.resize(hcount / 2);
  t.edge_halfedge.resize(hcount / 2);
  Index next_edge = input_edge_count;
  std::vector<Index> fan;
  for (Index e = 0; e < input_edge_count; ++e) {
    const Index reference = *input.begin(e);  // the edge's first halfedge
    fan.assign(input.begin(e), input.end(e));
    if (fan.size() > 2) sort_around_edge(fan, reference, t, positions);
    const Index ref_tail = t.tail[reference];
    auto along = [&](Index h) { return t.tail[h] == ref_tail ? h : other_sheet(h); };
    const size_t j = fan.size();
    for (size_t i = 0; i < j; ++i) {
      const Index a = along(fan[i]), b = other_sheet(along(fan[(i + 1) % j]));
      const Index id = i + 1 == j ? e : next_edge++;
      t.twin[a] = b;
      t.twin[b] = a;
      t.edge[a] = t.edge[b] = id;
      t.edge_halfedge[id] = a;
      t.length[id] = length[e];
    }
  }
  return t;
}

// Step 3. Returns the number of flips.
int flip_to_delaunay(Triangulation& t) {
  const size_t edge_count = t.length.size();
  std::deque<Index> queue;
  std::vector<char> queued(edge_count, 1);
  for (size_t e = 0; e < edge_count; ++e) queue.push_back(static_cast<Index>(e));
  const std::int64_t max_flips = kMaxFlipsPerEdge * static_cast<std::int64_t>(edge_count) + 1000;
  std::int64_t flips = 0;
  while (!queue.empty()) {
    const Index e = queue.front();
    queue.pop_front();
    queued[static_cast<size_t>(e)] = 0;
    if (!(t.cotan_weight(e) < -kFlipTolerance)) continue;

    const Index a1 = t.edge_halfedge[static_cast<size_t>(e)], a2 = t.next[a1], a3 = t.next[a2];
    const Index b1 = t.twin[a1], b2 = t.next[b1], b3 = t.next[b2];
    if (a2 == b1 || b2 == a1) continue;  // an endpoint of degree one: no flip exists
    // The quad laid out with a1 from (0, 0) to (l, 0), a1's face above and b1's below.
    const double l = t.len(a1);
    const double ac = t.len(a3), bc = t.len(a2), ad = t.len(b2), bd = t.len(b3);
    const double xc = (l * l + ac * ac - bc * bc) / (2 * l), yc = 2 * t.area_of(a1) / l;
    const double xd = (l * l + ad * ad - bd * bd) / (2 * l), yd = -2 * t.area_of(b1) / l;
    const double flipped = std::hypot(xc - xd, yc - yd);
    if (!std::isfinite(flipped)) continue;
    if (++flips > max_flips)
      throw SolverError("robust Laplacian: the intrinsic Delaunay flips did not finish after " +
                        std::to_string(max_flips) + " flips");

    // a1 becomes c -> d in face (a1, b3, a2); b1 becomes d -> c in face (b1, a3, b2).
    const Index c = t.tail[a3], d = t.tail[b3];
    t.tail[a1] = c;
    t.tail[b1] = d;
    t.next[a1] = b3;
    t.next[b3] = a2;
    t.next[a2] = a1;
    t.next[b1] = a3;
    t.next[a3] = b2;
    t.next[b2] = b1;
    t.length[static_cast<size_t>(e)] = flipped;
    for (Index h : {b3, a2, a3, b2}) {
      const Index neighbour = t.edge[h];
      if (!queued[static_cast<size_t>(neighbour)]) {
        queued[static_cast<size_t>(neighbour)] = 1;
        queue.push_back(neighbour);
      }
    }
  }
  return static_cast<int>(flips);
}

}  // namespace

RobustLaplacian robust_laplacian(const Eigen::MatrixX3d& positions,
                                 const Eigen::MatrixX3i& triangles, double mollify_factor) {
  if (!(mollify_factor > 0) || !std::isfinite(mollify_factor))
    throw ParameterError("robust Laplacian: the mollification factor must be positive");
  const int n = static_cast<int>(positions.rows());
  RobustLaplacian result;
  Triangulation t = tufted_cover(positions, triangles, mollify_factor, &result.mollification);
  result.flips = flip_to_delaunay(t);

  // Step 4: each edge's weight (its two halfedges' half-cotangents), and each face's area a
  // third to each corner, both halved for the cover (each face is reached from its three
  // halfedges: a sixth of its area from each, to the halfedge's tail).
  const Index edge_count = static_cast<Index>(t.length.size());
  ScratchVector<detail::WeightedEdge> edges(static_cast<size_t>(edge_count));
#pragma omp parallel for schedule(static, 16384)
  for (Index e = 0; e < edge_count; ++e) {
    const Index h = t.edge_halfedge[e];
    edges[e] = {t.tail[h], t.tail[t.twin[h]], 0.5 * t.cotan_weight(e)};
  }
  result.laplacian = detail::assemble_edges(
      edge_count, n, [&](Eigen::Index e) { return edges[static_cast<size_t>(e)]; }, false);
  result.mass = Eigen::VectorXd::Zero(n);
  const Index hcount = static_cast<Index>(t.next.size());
  for (Index h = 0; h < hcount; ++h) result.mass[t.tail[h]] += t.area_of(h) / 6.0;
  return result;
}

}  // namespace lapmesh
