#include "platform/memory.h"

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace lapmesh {
namespace {

constexpr std::size_t kSmallest = std::size_t{4} << 20;

}  // namespace

void advise_huge_pages(void* data, std::size_t bytes) {
  if (bytes < kSmallest) return;
  const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const auto start = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (start + page - 1) / page * page;
  const std::uintptr_t last = (start + bytes) / page * page;
  // A refusal (THP disabled, old kernel) leaves ordinary pages: nothing to handle.
  (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

void* huge_page_malloc(std::size_t bytes) {
  void* block = std::malloc(bytes);
  if (block) advise_huge_pages(block, bytes);
  return block;
}

void* huge_page_calloc(std::size_t count, std::size_t size) {
  if (size != 0 && count > SIZE_MAX / size) return nullptr;
  const std::size_t bytes = count * size;
  if (bytes < kSmallest) return std::calloc(count, size);
  void* block = huge_page_malloc(bytes);
  if (block) std::memset(block, 0, bytes);
  return block;
}

}  // namespace lapmesh
