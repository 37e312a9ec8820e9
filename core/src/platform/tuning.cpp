#include "lapmesh/tuning.h"

#include <dlfcn.h>

#include <mutex>

#include <SuiteSparse_config.h>

#include "platform/memory.h"

namespace lapmesh {
namespace {

void use_single_threaded_blas() {
  using SetThreads = void (*)(int);
  using Shutdown = int (*)();
  // Looked up rather than linked: the BLAS may be any implementation (Debian's alternatives).
  if (auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    set(1);
  // The pthreads build starts its workers when it is loaded, and they spin before they sleep:
  // on a small machine that is a core taken from every short run. One thread needs no workers.
  if (auto shutdown = reinterpret_cast<Shutdown>(dlsym(RTLD_DEFAULT, "blas_thread_shutdown_")))
    shutdown();
}

void use_huge_page_allocator() {
#if SUITESPARSE_MAIN_VERSION >= 7
  SuiteSparse_config_malloc_func_set(huge_page_malloc);
  SuiteSparse_config_calloc_func_set(huge_page_calloc);
#else
  SuiteSparse_config.malloc_func = huge_page_malloc;
  SuiteSparse_config.calloc_func = huge_page_calloc;
#endif
}

}  // namespace

void tune_process(const ProcessTuning& tuning) {
  static std::once_flag blas_once, allocator_once;
  if (tuning.single_threaded_blas) std::call_once(blas_once, use_single_threaded_blas);
  if (tuning.huge_page_allocator) std::call_once(allocator_once, use_huge_page_allocator);
}

}  // namespace lapmesh
