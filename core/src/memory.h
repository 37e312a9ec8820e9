#pragma once
// Memory for large, long-lived buffers.
#include <cstddef>

#include <Eigen/Core>

namespace lapmesh {

// Asks for transparent huge pages under a large, not yet touched buffer (madvise MADV_HUGEPAGE):
// on the VMs lapmesh runs on, the first touch of each 4 KiB page is a hypervisor round trip,
// many times the cost of writing the page, and a 2 MiB page costs one such trip instead of 512
// (the measurements are in docs/performance.md). Contents are unchanged; advice only, ignored
// for buffers under 4 MiB.
void advise_huge_pages(void* data, std::size_t bytes);
inline void advise_huge_pages(Eigen::MatrixXd& matrix) {
  advise_huge_pages(matrix.data(), static_cast<std::size_t>(matrix.size()) * sizeof(double));
}

// malloc and calloc with the advice above, for libraries that take allocator hooks (CHOLMOD);
// the blocks are freed and reallocated with the C library's free and realloc.
void* huge_page_malloc(std::size_t bytes);
void* huge_page_calloc(std::size_t count, std::size_t size);

}  // namespace lapmesh
