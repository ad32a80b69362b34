// The replacement operator new/delete and, on glibc, malloc/calloc/realloc declared by
// allocation_counter.hpp. Deliberately not inline and not in a header: an executable must contain
// exactly one definition of each.

#include "allocation_counter.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_new_count{0};
std::atomic<long> g_malloc_count{0};

void count(std::atomic<long>& counter) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) counter.fetch_add(1, std::memory_order_relaxed);
}

void* counted_new(std::size_t size) noexcept {
  count(g_new_count);
  return std::malloc(size == 0 ? 1 : size);
}
void* counted_new_aligned(std::size_t size, std::align_val_t al) noexcept {
  count(g_new_count);
  std::size_t alignment = static_cast<std::size_t>(al);
  if (alignment < sizeof(void*)) alignment = sizeof(void*);
  void* p = nullptr;
  if (posix_memalign(&p, alignment, size == 0 ? 1 : size) != 0) return nullptr;
  return p;
}
// Out of line so that GCC does not pair an inlined operator new with free (-Wmismatched-new-delete).
[[gnu::noinline]] void release(void* p) noexcept { std::free(p); }
}  // namespace

// ---------------------------------------------------------------- operator new / delete

void* operator new(std::size_t size) {
  if (void* p = counted_new(size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (void* p = counted_new(size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted_new(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted_new(size); }
void* operator new(std::size_t size, std::align_val_t al) {
  if (void* p = counted_new_aligned(size, al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t al) {
  if (void* p = counted_new_aligned(size, al)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return counted_new_aligned(size, al);
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return counted_new_aligned(size, al);
}

void operator delete(void* p) noexcept { release(p); }
void operator delete[](void* p) noexcept { release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete(void* p, std::size_t) noexcept { release(p); }
void operator delete[](void* p, std::size_t) noexcept { release(p); }
void operator delete(void* p, std::align_val_t) noexcept { release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { release(p); }

// ---------------------------------------------------------------- malloc (glibc only)

#if defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);

void* malloc(std::size_t size) {
  count(g_malloc_count);
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  count(g_malloc_count);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  count(g_malloc_count);
  return __libc_realloc(p, size);
}
}  // extern "C"
#endif

// ---------------------------------------------------------------- the window

namespace dsh_test {

bool malloc_counting_supported() noexcept {
#if defined(__GLIBC__)
  return true;
#else
  return false;
#endif
}

AllocationWindow::AllocationWindow() noexcept {
  g_new_count = 0;
  g_malloc_count = 0;
  g_counting = true;
}
AllocationWindow::~AllocationWindow() { stop(); }
void AllocationWindow::stop() noexcept { g_counting = false; }
long AllocationWindow::news() const noexcept { return g_new_count.load(); }
long AllocationWindow::mallocs() const noexcept { return g_malloc_count.load(); }

}  // namespace dsh_test
