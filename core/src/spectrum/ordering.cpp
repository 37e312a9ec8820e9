#include "spectrum/ordering.h"

#include <dlfcn.h>
#include <signal.h>
#include <stdlib.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>

#include <omp.h>

#include <cholmod.h>

namespace lapmesh {
namespace {

// METIS 5.1 (Debian's libmetis5, under CHOLMOD) seeds and draws its random numbers with the C
// library's srand() / rand(): one stream for the whole process, so two METIS calls at once
// would take each other's numbers and their results would depend on the timing. Every METIS
// call seeds it first (SetupCtrl: srand(4321)), so one call alone is fixed by its input. The
// definitions of rand and srand below, in the executable, take precedence over the C library's
// for every shared library (libmetis calls them through its PLT): on a thread inside a
// MetisRandomStream they use that thread's own stream, the same generator as the C library's
// (random_r on a TYPE_3 state of 128 bytes, as random() keeps), elsewhere they are the C
// library's rand and srand (which are random and srandom), unchanged for every other caller.
struct RandomStream {
  bool active = false;
  random_data data{};
  char state[128] = {};
};
thread_local RandomStream random_stream;

// The process's SIGABRT and SIGTERM dispositions while any MetisSignalGuard is held.
std::mutex signal_mutex;
int signal_holders = 0;
struct sigaction saved_abort {};
struct sigaction saved_terminate {};

}  // namespace
}  // namespace lapmesh

extern "C" int rand() noexcept {
  auto& stream = lapmesh::random_stream;
  if (!stream.active) return static_cast<int>(random());
  std::int32_t value = 0;
  random_r(&stream.data, &value);
  return value;
}

extern "C" void srand(unsigned seed) noexcept {
  auto& stream = lapmesh::random_stream;
  if (!stream.active) {
    srandom(seed);
    return;
  }
  srandom_r(seed, &stream.data);
}

// These very definitions, by names no other object can take over (in a shared library, &rand
// is whatever rand the process binds first: the C library's, if this library came later).
extern "C" int lapmesh_own_rand() noexcept __attribute__((alias("rand"), visibility("hidden")));
extern "C" void lapmesh_own_srand(unsigned) noexcept
    __attribute__((alias("srand"), visibility("hidden")));

namespace lapmesh {

MetisRandomStream::MetisRandomStream() : was_active_(random_stream.active) {
  random_stream.data = random_data{};
  initstate_r(1, random_stream.state, sizeof random_stream.state, &random_stream.data);
  random_stream.active = true;
}

MetisRandomStream::~MetisRandomStream() { random_stream.active = was_active_; }

MetisSignalGuard::MetisSignalGuard() {
  const std::lock_guard lock(signal_mutex);
  if (signal_holders++ > 0) return;
  sigaction(SIGABRT, nullptr, &saved_abort);
  sigaction(SIGTERM, nullptr, &saved_terminate);
}

MetisSignalGuard::~MetisSignalGuard() {
  const std::lock_guard lock(signal_mutex);
  if (--signal_holders > 0) return;
  sigaction(SIGABRT, &saved_abort, nullptr);
  sigaction(SIGTERM, &saved_terminate, nullptr);
}

bool concurrent_metis_is_safe() {
  // libmetis binds rand and srand by the global lookup, as dlsym(RTLD_DEFAULT) does: in an
  // executable that finds these definitions; in a library loaded later (the Python module) the C
  // library's, and then every METIS call shares its stream.
  static const bool safe =
      dlsym(RTLD_DEFAULT, "rand") == reinterpret_cast<void*>(&lapmesh_own_rand) &&
      dlsym(RTLD_DEFAULT, "srand") == reinterpret_cast<void*>(&lapmesh_own_srand);
  return safe;
}

namespace {

struct Common {
  cholmod_common common;
  Common() {
    cholmod_start(&common);
    common.print = 0;
  }
  ~Common() { cholmod_finish(&common); }
  Common(const Common&) = delete;
  Common& operator=(const Common&) = delete;
};

// An undirected graph on some of the matrix's rows: both directions of every edge, no loops,
// each vertex's neighbours ascending. ids[v] is local vertex v's row of the matrix.
struct Graph {
  std::vector<int> xadj{0}, adj, ids;
  int size() const { return static_cast<int>(ids.size()); }
};

// A separator tree node: a part, either ordered as a whole (a leaf) or split by `separator`
// into two children.
struct Node {
  Graph graph;
  std::vector<int> separator;  // rows, ascending
  std::unique_ptr<Node> left, right;
  std::vector<int> order;  // a leaf's rows in elimination order
};

cholmod_sparse pattern_view(const Graph& g, int stype) {
  cholmod_sparse view{};
  view.nrow = view.ncol = static_cast<size_t>(g.size());
  view.nzmax = g.adj.size();
  view.p = const_cast<int*>(g.xadj.data());
  view.i = const_cast<int*>(g.adj.data());
  view.stype = stype;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_PATTERN;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;
  return view;
}

// The subgraph of g induced by the vertices v with part[v] == which.
Graph induced(const Graph& g, const std::vector<int>& part, int which) {
  std::vector<int> local(static_cast<size_t>(g.size()), -1);
  Graph sub;
  for (int v = 0; v < g.size(); ++v)
    if (part[v] == which) {
      local[v] = sub.size();
      sub.ids.push_back(g.ids[v]);
    }
  sub.xadj.reserve(sub.ids.size() + 1);
  for (int v = 0; v < g.size(); ++v) {
    if (part[v] != which) continue;
    for (int e = g.xadj[v]; e < g.xadj[v + 1]; ++e)
      if (local[g.adj[e]] >= 0) sub.adj.push_back(local[g.adj[e]]);
    sub.xadj.push_back(static_cast<int>(sub.adj.size()));
  }
  return sub;
}

// Splits node's graph by METIS's vertex separator into two children. False if METIS failed;
// a graph METIS cannot split (its parts would be empty) stays a leaf.
bool bisect(Node& node) {
  const Graph& g = node.graph;
  if (g.size() < 2 || g.adj.empty()) return true;
  Common common;
  std::vector<int> part(static_cast<size_t>(g.size()));
  cholmod_sparse view = pattern_view(g, 0);
  {
    MetisRandomStream stream;
    if (cholmod_metis_bisector(&view, nullptr, nullptr, part.data(), &common.common) < 0)
      return false;
  }
  if (std::none_of(part.begin(), part.end(), [](int p) { return p == 0; }) ||
      std::none_of(part.begin(), part.end(), [](int p) { return p == 1; }))
    return true;
  for (int v = 0; v < g.size(); ++v)
    if (part[v] == 2) node.separator.push_back(g.ids[v]);
  node.left = std::make_unique<Node>();
  node.left->graph = induced(g, part, 0);
  node.right = std::make_unique<Node>();
  node.right->graph = induced(g, part, 1);
  node.graph = Graph{};  // its children hold what is still needed
  return true;
}

// Orders a leaf by METIS_NodeND (through CHOLMOD, which also guards METIS's memory). False if
// it failed.
bool order_leaf(Node& node) {
  const Graph& g = node.graph;
  std::vector<int> perm(static_cast<size_t>(g.size()));
  if (g.size() > 0) {
    Common common;
    // stype -1: CHOLMOD reads the lower triangle and builds METIS's graph from it.
    cholmod_sparse view = pattern_view(g, -1);
    MetisRandomStream stream;
    if (!cholmod_metis(&view, nullptr, 0, /*postorder=*/0, perm.data(), &common.common))
      return false;
  }
  node.order.resize(perm.size());
  for (size_t k = 0; k < perm.size(); ++k) node.order[k] = g.ids[static_cast<size_t>(perm[k])];
  node.graph = Graph{};
  return true;
}

// Runs task(i) for i < count on up to `threads` threads; false if any task returned false.
template <class Task>
bool run_all(int count, int threads, Task&& task) {
  std::atomic<bool> ok{true};
#pragma omp parallel for num_threads(std::max(1, std::min(threads, count))) schedule(dynamic, 1)
  for (int i = 0; i < count; ++i) {
    try {
      if (!task(i)) ok = false;
    } catch (...) {  // out of memory: no exception may leave the parallel region
      ok = false;
    }
  }
  return ok;
}

void emit(const Node& node, std::vector<int>& perm) {
  if (!node.left) {
    perm.insert(perm.end(), node.order.begin(), node.order.end());
    return;
  }
  emit(*node.left, perm);
  emit(*node.right, perm);
  perm.insert(perm.end(), node.separator.begin(), node.separator.end());
}

}  // namespace

std::vector<int> split_nested_dissection(int n, const int* col_ptr, const int* row, int levels,
                                         int max_threads) {
  int threads = max_threads > 0 ? max_threads : omp_get_max_threads();
  if (!concurrent_metis_is_safe()) threads = 1;
  const MetisSignalGuard signals;

  // The whole graph from the lower triangle: each vertex's neighbours below the diagonal come
  // from the columns before it (ascending), then those in its own column (ascending).
  auto root = std::make_unique<Node>();
  Graph& g = root->graph;
  g.ids.resize(static_cast<size_t>(n));
  for (int v = 0; v < n; ++v) g.ids[v] = v;
  g.xadj.assign(static_cast<size_t>(n) + 1, 0);
  for (int j = 0; j < n; ++j)
    for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e)
      if (row[e] > j) {
        ++g.xadj[row[e] + 1];
        ++g.xadj[j + 1];
      }
  for (int v = 0; v < n; ++v) g.xadj[v + 1] += g.xadj[v];
  g.adj.resize(static_cast<size_t>(g.xadj[n]));
  std::vector<int> next(g.xadj.begin(), g.xadj.end() - 1);
  for (int j = 0; j < n; ++j)
    for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e)
      if (row[e] > j) g.adj[next[row[e]]++] = j;
  for (int j = 0; j < n; ++j)
    for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e)
      if (row[e] > j) g.adj[next[j]++] = row[e];
  next = {};

  // Each level's parts are split at once, then every leaf is ordered at once.
  std::vector<Node*> frontier{root.get()};
  for (int level = 0; level < levels; ++level) {
    if (!run_all(static_cast<int>(frontier.size()), threads,
                 [&](int i) { return bisect(*frontier[static_cast<size_t>(i)]); }))
      return {};
    std::vector<Node*> children;
    for (Node* node : frontier)
      if (node->left) {
        children.push_back(node->left.get());
        children.push_back(node->right.get());
      }
    if (children.empty()) break;
    frontier = std::move(children);
  }
  std::vector<Node*> leaves;
  const auto collect = [&](auto&& self, Node& node) -> void {
    if (!node.left) {
      leaves.push_back(&node);
      return;
    }
    self(self, *node.left);
    self(self, *node.right);
  };
  collect(collect, *root);
  // The largest first, so that two threads finish close together.
  std::vector<Node*> by_size = leaves;
  std::stable_sort(by_size.begin(), by_size.end(),
                   [](const Node* a, const Node* b) { return a->graph.size() > b->graph.size(); });
  if (!run_all(static_cast<int>(by_size.size()), threads,
               [&](int i) { return order_leaf(*by_size[static_cast<size_t>(i)]); }))
    return {};

  std::vector<int> perm;
  perm.reserve(static_cast<size_t>(n));
  emit(*root, perm);
  return perm;
}

}  // namespace lapmesh
