// internal: a scratch array that a thread keeps between calls, on transparent huge pages
// where the kernel offers them. A fresh 4096-point cloud's neighbour lists are 3.3 MB: in
// 4 KiB pages that is ~800 page faults the first time a thread touches them, each a trap
// into the kernel (on this project's VMs, a few microseconds each: ~6 ms of a registration
// in a fresh process). Aligned to 2 MiB and advised MADV_HUGEPAGE, the same memory faults
// in twice. Where the kernel has huge pages off, it is ordinary memory.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>

namespace adpro::internal {

// Allocation of `bytes` rounded up to whole 2 MiB pages, 2 MiB aligned, advised for huge
// pages; nullptr when it fails. Release with std::free.
void* AllocateOnHugePages(std::size_t bytes, std::size_t* allocated);

// T: trivially copyable; the slots' contents are unspecified after Reserve grows them
// (callers write before they read).
template <typename T>
class KeptScratch {
  static_assert(std::is_trivially_copyable_v<T>, "scratch slots are raw memory");

 public:
  KeptScratch() = default;
  KeptScratch(const KeptScratch&) = delete;
  KeptScratch& operator=(const KeptScratch&) = delete;
  ~KeptScratch() { std::free(data_); }

  // At least `count` slots; they only grow.
  T* Reserve(std::size_t count) {
    if (count <= capacity_) return data_;
    std::free(data_);
    data_ = nullptr;
    capacity_ = 0;
    std::size_t bytes = 0;
    void* memory = AllocateOnHugePages(count * sizeof(T), &bytes);
    if (memory == nullptr) throw std::bad_alloc();
    data_ = static_cast<T*>(memory);
    capacity_ = bytes / sizeof(T);
    return data_;
  }

 private:
  T* data_ = nullptr;
  std::size_t capacity_ = 0;
};

}  // namespace adpro::internal
