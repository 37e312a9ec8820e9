#include "platform/memory.h"

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace lapmesh {
namespace {

constexpr std::size_t kSmallest = std::size_t{4} << 20;
constexpr std::size_t kHugePage = std::size_t{2} << 20;

void advise(void* data, std::size_t bytes) {
  const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const auto start = reinterpret_cast<std::uintptr_t>(data);
  // Outward to whole pages: the partial pages at either end are the buffer's too (advice leaves
  // contents alone), and a first page left out would keep the first 2 MiB of a block that
  // starts on a huge-page boundary in small pages.
  const std::uintptr_t first = start / page * page;
  const std::uintptr_t last = (start + bytes + page - 1) / page * page;
  // A refusal (THP disabled, old kernel) leaves ordinary pages: nothing to handle.
  (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

}  // namespace

void advise_huge_pages(void* data, std::size_t bytes) {
  if (bytes >= kSmallest) advise(data, bytes);
}

void* huge_page_malloc(std::size_t bytes) {
  void* block = std::malloc(bytes);
  if (block) advise_huge_pages(block, bytes);
  return block;
}

void* whole_huge_pages(std::size_t bytes) {
  if (bytes < kHugePage) return std::malloc(bytes);
  // On a huge-page boundary: a block malloc places anywhere keeps small pages between its start
  // and the first boundary, a megabyte on average, each a first touch of its own. The tail past
  // the last boundary stays in small pages: a huge page there would hold its unused rest.
  void* block = nullptr;
  if (posix_memalign(&block, kHugePage, bytes) != 0) return nullptr;
  advise(block, bytes);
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
