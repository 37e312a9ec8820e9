#pragma once
// The factor's fill-reducing ordering by nested dissection on both cores: METIS's vertex
// separator of the whole graph computed once, the parts it leaves ordered by METIS's nested
// dissection at once on separate threads, the separator numbered last (docs/eigenbasis.md,
// "The ordering on both cores").
#include <vector>

namespace lapmesh {

// Levels of separators computed before the parts are ordered: 1 gives 2 parts, 2 gives 4.
constexpr int kSplitOrderingLevels = 1;

// The ordering of the symmetric matrix of order n whose lower triangle is the compressed
// columns (col_ptr, row) (entries on and above the diagonal are ignored): row k of the permuted
// matrix is row perm[k]. The parts are ordered on up to max_threads threads (0: OpenMP's
// maximum); the permutation depends on the matrix alone, never on the threads. Empty when
// CHOLMOD has no METIS or METIS fails (the caller orders otherwise).
std::vector<int> split_nested_dissection(int n, const int* col_ptr, const int* row,
                                         int levels = kSplitOrderingLevels, int max_threads = 0);

// Whether two METIS calls may run at once in this process: METIS draws its random numbers
// from the C library's rand(), one stream for the whole process, which lapmesh replaces by one
// per thread around its METIS calls (MetisRandomStream). False if the executable does not
// export that replacement (then the parts are ordered one after the other: the same
// permutation, later).
bool concurrent_metis_is_safe();

// Held on a thread around its METIS calls (through CHOLMOD): rand() and srand() on this thread
// use a stream of its own, so that METIS calls on other threads at the same time (the split
// ordering's other part, another job's factorisation) neither take its numbers nor change its
// result. Nests.
class MetisRandomStream {
 public:
  MetisRandomStream();
  ~MetisRandomStream();
  MetisRandomStream(const MetisRandomStream&) = delete;
  MetisRandomStream& operator=(const MetisRandomStream&) = delete;

 private:
  bool was_active_;
};

// METIS_NodeND points SIGABRT and SIGTERM at its own handler while it runs and puts back what
// it found through signal(), which drops the handler's flags (SA_RESTART) and adds SA_RESETHAND
// and SA_NODEFER; two calls at once can leave METIS's handler in place for good (the second
// saves the first's). Held around every ordering that may call METIS, on any thread: the
// process's own dispositions (the server's shutdown handler), as they were when the first
// guard was taken, are put back whole when the last one is released.
class MetisSignalGuard {
 public:
  MetisSignalGuard();
  ~MetisSignalGuard();
  MetisSignalGuard(const MetisSignalGuard&) = delete;
  MetisSignalGuard& operator=(const MetisSignalGuard&) = delete;
};

}  // namespace lapmesh
