#pragma once
// Process-wide settings lapmesh's solvers run fastest with. They change state that belongs to
// the whole program (the BLAS's threads, SuiteSparse's allocator), so core never makes them on
// its own: a program that wants them calls tune_process() once, first thing in main, before it
// starts threads. With it, results are the same bits on any number of OpenMP threads
// (docs/eigenbasis.md#determinism); without it OpenBLAS splits CHOLMOD's factorisation by its own
// thread count, which may change the last bits, and runs slower (docs/performance.md).
namespace lapmesh {

struct ProcessTuning {
  // OpenBLAS (when it is the BLAS) on one thread, its worker threads stopped. lapmesh splits
  // its dense products over OpenMP threads itself; OpenBLAS's own split of these tall-skinny
  // shapes is slower, and its idle workers spin in sched_yield, taking cores from the OpenMP
  // threads of the sparse solves. Other BLAS libraries are left alone.
  bool single_threaded_blas = true;
  // SuiteSparse's malloc/calloc replaced by ones that advise transparent huge pages under
  // large blocks (CHOLMOD's factors and workspaces); blocks are still freed with free().
  bool huge_page_allocator = true;
};

// Applies `tuning`. Idempotent; each setting is applied at most once per process.
void tune_process(const ProcessTuning& tuning = {});

}  // namespace lapmesh
