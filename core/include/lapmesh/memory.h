#pragma once
// Memory advice for large buffers that core and the layers above it (the server's answer bodies)
// allocate and then write once.
#include <cstddef>

namespace lapmesh {

// Asks for transparent huge pages under a large, not yet touched buffer (madvise MADV_HUGEPAGE):
// on the VMs lapmesh runs on, the first touch of each 4 KiB page is a hypervisor round trip,
// many times the cost of writing the page, and a 2 MiB page costs one such trip instead of 512
// (the measurements are in docs/performance.md). Contents are unchanged; advice only, ignored
// for buffers under 4 MiB.
// Inputs: data, bytes (the buffer). No output.
void advise_huge_pages(void* data, std::size_t bytes);

}  // namespace lapmesh
