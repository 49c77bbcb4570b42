// Counts every heap allocation of the process, for the no-allocation tests. Include it from ONE
// file per test executable: it defines malloc and its relatives.
//
// The count sits under every allocator: the including executable defines malloc, calloc, realloc and free
// (ELF symbol interposition: the definitions of the executable take precedence over the C
// library's for every shared object and static library in the process, which is how glibc's
// manual says malloc may be replaced, "Replacing malloc"), forwarding to glibc's own entry points
// __libc_malloc and friends. Eigen's heap matrices (aligned_malloc -> malloc), operator new
// (libstdc++ -> malloc: std containers, strings, exceptions) and any C code all pass through it,
// so one counter sees what EIGEN_RUNTIME_NO_MALLOC and a counting operator new each see only in
// part. posix_memalign and aligned_alloc are counted too (Eigen uses them where malloc's
// alignment is too small).
#pragma once

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>

// Under AddressSanitizer (the asan preset) ASan's allocator owns malloc, and memory from glibc's
// entry points would reach ASan's free: the count then comes from the sanitizer's own allocation
// hook, which sees the same allocations (malloc and its relatives, operator new) and nothing else.
#if defined(__SANITIZE_ADDRESS__)
#define ARMOPT_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ARMOPT_TEST_ASAN 1
#endif
#endif

namespace {
// Counted only while armed, so that gtest's own bookkeeping outside the measured region is free to
// allocate; relaxed order suffices (the measured code runs on the test's thread).
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
inline void noteAllocation() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

#ifdef ARMOPT_TEST_ASAN
// The sanitizer's interface (<sanitizer/allocator_interface.h>, which GCC does not install).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void countingMallocHook(const volatile void*, std::size_t) { noteAllocation(); }
void ignoringFreeHook(const volatile void*) {}
// Installed before main (the hooks see allocations from then on; the measured code runs later).
[[maybe_unused]] const int g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(countingMallocHook, ignoringFreeHook);
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}

extern "C" {
void* malloc(std::size_t size) {
  noteAllocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  noteAllocation();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  noteAllocation();
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  noteAllocation();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  noteAllocation();
  return __libc_memalign(alignment, size);
}
}

#endif  // ARMOPT_TEST_ASAN

namespace armopt::test {

// Runs `f` and returns the number of heap allocations it made, of any kind.
template <class F>
long allocationsDuring(F&& f) {
  const long before = g_allocations.load();
  g_counting = true;
  try {
    f();
  } catch (...) {
    g_counting = false;
    throw;
  }
  g_counting = false;
  return g_allocations.load() - before;
}

}  // namespace armopt::test
