#pragma once
// Scratch arrays on transparent huge pages, private to preprocess/. On the machines we measured,
// first-touch page faults of fresh 4 KiB pages cost far more than the sorting and neighbour work
// itself (about 30 us per fault in a VM: 7 ms per MB written, against < 1 ms per MB with 2 MiB
// pages), and core/memory.hpp's advice cannot cover the unaligned ends of a std::vector's
// storage. So large internal arrays use this allocator: whole 2 MiB-aligned mappings advised to
// huge pages. A hint only: where the kernel gives no huge pages, behaviour and results are the
// same (plain zeroed anonymous memory). Elements are default-initialised (see construct()).

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace cleanpath::detail {

template <typename T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr std::size_t kHuge = std::size_t{2} << 20;
  static constexpr std::size_t kMinBytes = std::size_t{512} << 10;  ///< smaller: operator new

  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}

  static std::size_t mapped(std::size_t bytes) { return (bytes + kHuge - 1) & ~(kHuge - 1); }

  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMinBytes) return static_cast<T*>(::operator new(bytes));
    const std::size_t len = mapped(bytes);
    void* p = ::mmap(nullptr, len + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    // Keep the 2 MiB-aligned part, unmap the ends.
    const auto a = reinterpret_cast<std::uintptr_t>(p);
    const std::uintptr_t b = (a + kHuge - 1) & ~(kHuge - 1);
    if (b > a) ::munmap(p, b - a);
    if (a + len + kHuge > b + len) ::munmap(reinterpret_cast<void*>(b + len), a + len + kHuge - (b + len));
    ::madvise(reinterpret_cast<void*>(b), len, MADV_HUGEPAGE);
    return reinterpret_cast<T*>(b);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMinBytes) ::operator delete(p);
    else ::munmap(p, mapped(bytes));
  }
  /// resize(n) default-initialises (no zeroing pass: every user overwrites what it resizes, and
  /// the first write, often in a parallel loop, is what faults the pages in).
  template <typename U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  template <typename U>
  friend bool operator==(const HugePageAllocator&, const HugePageAllocator<U>&) { return true; }
};

template <typename T>
using HugeVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace cleanpath::detail
