#include "kept_scratch.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace adpro::internal {

void* AllocateOnHugePages(std::size_t bytes, std::size_t* allocated) {
  constexpr std::size_t kHugePage = std::size_t{2} << 20;
  const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  void* memory = std::aligned_alloc(kHugePage, rounded);
  if (memory == nullptr) return nullptr;
#if defined(MADV_HUGEPAGE)
  // Advice only: where transparent huge pages are off this fails and changes nothing.
  (void)madvise(memory, rounded, MADV_HUGEPAGE);
#endif
  *allocated = rounded;
  return memory;
}

}  // namespace adpro::internal
