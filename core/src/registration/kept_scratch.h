// internal: a scratch array that a thread keeps between calls, on transparent huge pages
// where the kernel offers them. A fresh 4096-point cloud's neighbour lists are 3.3 MB: in
// 4 KiB pages that is ~800 page faults the first time a thread touches them, each a trap
// into the kernel (on this project's VMs, a few microseconds each: ~6 ms of a registration
// in a fresh process). Aligned to 2 MiB and advised MADV_HUGEPAGE, the same memory faults
// in twice. Where the kernel has huge pages off, it is ordinary memory.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <memory>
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

// Several arrays of one call carved from one buffer: from `kept` (the calling thread's,
// on huge pages) when they fit in `max_kept_bytes`, else from memory of its own, freed with
// the arena. Plan the arrays with Add, then Allocate, then Take them in the same order.
class ScratchArena {
 public:
  static constexpr std::size_t kAlignment = 64;
  template <typename T>
  void Add(std::size_t count) {
    static_assert(std::is_trivially_copyable_v<T> && alignof(T) <= kAlignment, "arena slots are raw memory");
    bytes_ += Rounded(count * sizeof(T));
  }
  void Allocate(KeptScratch<unsigned char>* kept, std::size_t max_kept_bytes) {
    if (bytes_ <= max_kept_bytes) {
      base_ = kept->Reserve(bytes_);
    } else {
      own_.reset(static_cast<unsigned char*>(std::aligned_alloc(kAlignment, Rounded(bytes_))));
      if (!own_) throw std::bad_alloc();
      base_ = own_.get();
    }
  }
  // The next planned array (its contents unspecified).
  template <typename T>
  T* Take(std::size_t count) {
    T* slots = reinterpret_cast<T*>(base_ + used_);
    used_ += Rounded(count * sizeof(T));
    return slots;
  }

 private:
  struct Free {
    void operator()(unsigned char* p) const { std::free(p); }
  };
  static std::size_t Rounded(std::size_t bytes) { return (bytes + kAlignment - 1) / kAlignment * kAlignment; }
  std::size_t bytes_ = 0, used_ = 0;
  unsigned char* base_ = nullptr;
  std::unique_ptr<unsigned char, Free> own_;
};

// One array of one call, from the calling thread's kept buffer up to MaxKeptBytes, else
// memory of its own (an arena of one array).
template <typename T, std::size_t MaxKeptBytes>
class ScratchArray {
 public:
  ScratchArray(KeptScratch<unsigned char>* kept, std::size_t count) {
    arena_.Add<T>(count);
    arena_.Allocate(kept, MaxKeptBytes);
    data_ = arena_.Take<T>(count);
  }
  ScratchArray(const ScratchArray&) = delete;
  ScratchArray& operator=(const ScratchArray&) = delete;
  T* data() const { return data_; }

 private:
  ScratchArena arena_;
  T* data_ = nullptr;
};

}  // namespace adpro::internal
