#pragma once
// Memory for large, long-lived buffers.
#include <cstddef>
#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lapmesh/memory.h"

namespace lapmesh {

// advise_huge_pages(data, bytes) is public (lapmesh/memory.h), for the layers above core.
inline void advise_huge_pages(Eigen::MatrixXd& matrix) {
  advise_huge_pages(matrix.data(), static_cast<std::size_t>(matrix.size()) * sizeof(double));
}

// malloc and calloc with the advice above, for libraries that take allocator hooks (CHOLMOD);
// the blocks are freed and reallocated with the C library's free and realloc.
void* huge_page_malloc(std::size_t bytes);
void* huge_page_calloc(std::size_t count, std::size_t size);
// A block for ScratchAllocator, freed with free(). From 2 MiB up it starts on a huge-page boundary
// and is advised (below advise_huge_pages' 4 MiB too), so each whole 2 MiB of it can be one huge
// page; its size is not rounded up, so the tail past its last huge-page boundary stays in small
// pages (a huge page there would mostly hold memory the block does not use). Under 2 MiB it is
// plain malloc.
void* whole_huge_pages(std::size_t bytes);

// A std::vector allocator for large scratch arrays that are written before they are read: blocks
// come from whole_huge_pages, and resize() leaves new elements uninitialised (no zeroing pass;
// value-initialise explicitly, assign(n, value), where zeros are needed).
template <class T>
struct ScratchAllocator {
  using value_type = T;
  ScratchAllocator() = default;
  template <class U>
  ScratchAllocator(const ScratchAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > SIZE_MAX / sizeof(T)) throw std::bad_alloc();
    if (void* block = whole_huge_pages(n * sizeof(T))) return static_cast<T*>(block);
    throw std::bad_alloc();
  }
  void deallocate(T* block, std::size_t) noexcept { std::free(block); }
  template <class U>
  void construct(U* place) noexcept {
    ::new (static_cast<void*>(place)) U;  // default-initialised: no zeroing
  }
  template <class U, class... Args>
  void construct(U* place, Args&&... args) {
    ::new (static_cast<void*>(place)) U(std::forward<Args>(args)...);
  }
  template <class U>
  bool operator==(const ScratchAllocator<U>&) const noexcept {
    return true;
  }
};
template <class T>
using ScratchVector = std::vector<T, ScratchAllocator<T>>;

}  // namespace lapmesh
