#include "lapmesh/robust_laplacian.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lapmesh/error.h"
#include "laplacian_assembly.h"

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
  std::vector<Index> next, tail, twin, edge;  // per halfedge
  std::vector<Index> edge_halfedge;           // per edge: one of its two halfedges
  std::vector<double> length;                 // per edge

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

// Mean edge length over the input's distinct edges, and each front halfedge's edge id; edges are
// numbered in order of first use (face by face), and `first_halfedge` lists them in that order.
struct InputEdges {
  std::vector<Index> of_halfedge;     // 3m
  std::vector<Index> first_halfedge;  // per edge, its first front halfedge
  std::vector<Index> offsets, halfedges;  // per edge, its front halfedges (CSR, ascending)
};

InputEdges input_edges(const Eigen::MatrixX3i& triangles, int n) {
  const Index m = static_cast<Index>(triangles.rows());
  const size_t hcount = static_cast<size_t>(m) * 3;
  auto low = [&](Index h) {
    const Index f = h / 3, k = h % 3;
    return std::min(triangles(f, k), triangles(f, (k + 1) % 3));
  };
  auto high = [&](Index h) {
    const Index f = h / 3, k = h % 3;
    return std::max(triangles(f, k), triangles(f, (k + 1) % 3));
  };
  // Bucket the halfedges by their lower vertex (counting sort), then sort each short bucket by
  // the higher vertex: O(m) and no global sort.
  std::vector<Index> bucket_start(static_cast<size_t>(n) + 1, 0);
  for (size_t h = 0; h < hcount; ++h) ++bucket_start[static_cast<size_t>(low(Index(h))) + 1];
  for (int v = 0; v < n; ++v) bucket_start[v + 1] += bucket_start[v];
  std::vector<Index> sorted(hcount), cursor(bucket_start.begin(), bucket_start.end() - 1);
  for (size_t h = 0; h < hcount; ++h) sorted[static_cast<size_t>(cursor[low(Index(h))]++)] = Index(h);
#pragma omp parallel for schedule(static, 4096)
  for (int v = 0; v < n; ++v)
    std::sort(sorted.begin() + bucket_start[v], sorted.begin() + bucket_start[v + 1],
              [&](Index a, Index b) { return high(a) != high(b) ? high(a) < high(b) : a < b; });

  // A run of equal (low, high) is one edge; its first halfedge is the smallest in the run.
  std::vector<Index> run_of(hcount, -1);  // at a run's smallest halfedge: the run's start
  for (size_t i = 0; i < hcount;) {
    size_t j = i + 1;
    while (j < hcount && low(sorted[j]) == low(sorted[i]) && high(sorted[j]) == high(sorted[i])) ++j;
    run_of[static_cast<size_t>(sorted[i])] = Index(i);
    i = j;
  }
  InputEdges edges;
  edges.of_halfedge.assign(hcount, -1);
  edges.offsets.push_back(0);
  for (size_t h = 0; h < hcount; ++h) {
    if (run_of[h] < 0) continue;
    const Index e = static_cast<Index>(edges.first_halfedge.size());
    edges.first_halfedge.push_back(Index(h));
    size_t i = static_cast<size_t>(run_of[h]);
    const Index a = low(sorted[i]), b = high(sorted[i]);
    for (; i < hcount && low(sorted[i]) == a && high(sorted[i]) == b; ++i) {
      edges.of_halfedge[static_cast<size_t>(sorted[i])] = e;
      edges.halfedges.push_back(sorted[i]);
    }
    edges.offsets.push_back(static_cast<Index>(edges.halfedges.size()));
  }
  return edges;
}

// The front halfedges of one edge sorted by the angle of their face about the edge (descending,
// about the axis from the reference halfedge's tail to its tip), as geometry-central orders
// them; any consistent cyclic order gives the same gluing.
void sort_around_edge(std::vector<Index>& fan, Index reference, const Eigen::MatrixX3d& positions,
                      const Eigen::MatrixX3i& triangles) {
  auto vertex = [&](Index h, int offset) { return triangles(h / 3, (h % 3 + offset) % 3); };
  const Eigen::Vector3d tail = positions.row(vertex(reference, 0));
  const Eigen::Vector3d axis = (Eigen::Vector3d(positions.row(vertex(reference, 1))) - tail).normalized();
  Eigen::Vector3d test(1, 0, 0);
  if (std::abs(test.dot(axis)) > 0.9) test = Eigen::Vector3d(0, 1, 0);
  const Eigen::Vector3d x = test.cross(axis).normalized();
  const Eigen::Vector3d y = axis.cross(x).normalized();
  std::vector<std::pair<double, Index>> keyed;
  for (Index h : fan) {
    const Eigen::Vector3d out =
        (Eigen::Vector3d(positions.row(vertex(h, 2))) - tail).normalized();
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
  const InputEdges input = input_edges(triangles, static_cast<int>(positions.rows()));
  const size_t input_edge_count = input.first_halfedge.size();
  auto vertex = [&](Index h, int offset) { return triangles(h / 3, (h % 3 + offset) % 3); };

  std::vector<double> length(input_edge_count);
  double sum = 0.0;
  for (size_t e = 0; e < input_edge_count; ++e) {
    const Index h = input.first_halfedge[e];
    length[e] = (positions.row(vertex(h, 0)) - positions.row(vertex(h, 1))).norm();
    sum += length[e];
  }
  const double delta = input_edge_count ? mollify_factor * sum / double(input_edge_count) : 0.0;
  double epsilon = 0.0;
  for (Index h = 0; h < 3 * m; ++h) {
    const Index f = h / 3, k = h % 3;
    const double a = length[input.of_halfedge[h]];
    const double b = length[input.of_halfedge[3 * f + (k + 1) % 3]];
    const double c = length[input.of_halfedge[3 * f + (k + 2) % 3]];
    epsilon = std::max(epsilon, c - a - b + delta);
  }
  for (double& l : length) l += epsilon;
  *mollification = epsilon;

  // Front face f: halfedges 3f + k from corner k to k + 1. Back face m + f: corners (0, 2, 1),
  // so its halfedge 2 - k runs along front halfedge k, the other way.
  const size_t hcount = static_cast<size_t>(m) * 6;
  Triangulation t;
  t.next.resize(hcount);
  t.tail.resize(hcount);
  t.twin.assign(hcount, -1);
  t.edge.assign(hcount, -1);
  const Index back = 3 * m;
  auto other_sheet = [&](Index h) {
    return h < back ? back + 3 * (h / 3) + (2 - h % 3) : 3 * ((h - back) / 3) + (2 - h % 3);
  };
  for (Index f = 0; f < m; ++f)
    for (int k = 0; k < 3; ++k) {
      const Index h = 3 * f + k;
      t.next[static_cast<size_t>(h)] = 3 * f + (k + 1) % 3;
      t.tail[static_cast<size_t>(h)] = triangles(f, k);
      const Index b = back + 3 * f + k;
      t.next[static_cast<size_t>(b)] = back + 3 * f + (k + 1) % 3;
      static constexpr int kBackCorner[3] = {0, 2, 1};
      t.tail[static_cast<size_t>(b)] = triangles(f, kBackCorner[k]);
    }

  // Glue around each input edge: with the front halfedges h_0..h_{j-1} in cyclic order, the
  // copy of h_i running along the reference direction meets the copy of h_{i+1} running against
  // it. The input edge's own id goes to the last pair, new ids to the others (geometry-central's
  // numbering, which fixes the order the flips start in).
  t.length.resize(hcount / 2);
  t.edge_halfedge.resize(hcount / 2);
  Index next_edge = static_cast<Index>(input_edge_count);
  std::vector<Index> fan;
  for (size_t e = 0; e < input_edge_count; ++e) {
    fan.assign(input.halfedges.begin() + input.offsets[e],
               input.halfedges.begin() + input.offsets[e + 1]);
    const Index reference = input.first_halfedge[e];
    if (fan.size() > 2) sort_around_edge(fan, reference, positions, triangles);
    const Index ref_tail = vertex(reference, 0);
    auto along = [&](Index h) { return vertex(h, 0) == ref_tail ? h : other_sheet(h); };
    const size_t j = fan.size();
    for (size_t i = 0; i < j; ++i) {
      const Index a = along(fan[i]), b = other_sheet(along(fan[(i + 1) % j]));
      const Index id = i + 1 == j ? static_cast<Index>(e) : next_edge++;
      t.twin[static_cast<size_t>(a)] = b;
      t.twin[static_cast<size_t>(b)] = a;
      t.edge[static_cast<size_t>(a)] = t.edge[static_cast<size_t>(b)] = id;
      t.edge_halfedge[static_cast<size_t>(id)] = a;
      t.length[static_cast<size_t>(id)] = length[e];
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

  // Step 4: the faces of the final triangulation, each with its corners' weights and area.
  const size_t hcount = t.next.size();
  const Eigen::Index faces = static_cast<Eigen::Index>(hcount / 3);
  Eigen::MatrixX3i corners(faces, 3);
  Eigen::MatrixX3d weight(faces, 3);
  Eigen::VectorXd area(faces);
  std::vector<char> seen(hcount, 0);
  Eigen::Index f = 0;
  for (size_t h = 0; h < hcount; ++h) {
    if (seen[h]) continue;
    const Index h0 = static_cast<Index>(h), h1 = t.next[h0], h2 = t.next[h1];
    seen[h] = seen[static_cast<size_t>(h1)] = seen[static_cast<size_t>(h2)] = 1;
    const Index hs[3] = {h0, h1, h2};
    for (int k = 0; k < 3; ++k) {
      corners(f, k) = t.tail[hs[k]];
      // Corner k is opposite the halfedge from corner k + 1 to k + 2; halved for the cover.
      weight(f, k) = 0.5 * t.half_cot(hs[(k + 1) % 3]);
    }
    area[f] = t.area_of(h0);
    ++f;
  }
  result.laplacian = detail::assemble_laplacian(
      corners, n, [&](Eigen::Index face, int k) { return weight(face, k); }, false);
  result.mass = Eigen::VectorXd::Zero(n);
  for (Eigen::Index g = 0; g < faces; ++g)
    for (int k = 0; k < 3; ++k) result.mass[corners(g, k)] += area[g] / 6.0;  // a third, halved
  return result;
}

}  // namespace lapmesh
