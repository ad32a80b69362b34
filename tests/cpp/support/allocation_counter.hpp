// Counting global allocator for the no-allocation tests.
//
// allocation_counter.cpp replaces the global operator new/delete (every usual overload, incl.
// aligned and nothrow) with versions that count the allocations made while a flag is on. Eigen's
// dynamic matrices do not use operator new but std::malloc, so on glibc malloc/calloc/realloc are
// counted as well (forwarding to glibc's __libc_* functions). operator new allocates through
// std::malloc, so on glibc each operator new call is also seen as one malloc.
//
// Link allocation_counter.cpp into a test executable (dsh_add_test(... ALLOCATION_COUNTER)) to
// get the replacements; it must be in the executable exactly once.

#pragma once

namespace dsh_test {

// True where malloc/calloc/realloc are counted (glibc). Elsewhere only operator new is counted,
// and mallocs() stays 0.
bool malloc_counting_supported() noexcept;

// Resets both counters and starts counting; counting stops at stop() or at the end of the scope.
// One window at a time.
class AllocationWindow {
 public:
  AllocationWindow() noexcept;
  ~AllocationWindow();
  AllocationWindow(const AllocationWindow&) = delete;
  AllocationWindow& operator=(const AllocationWindow&) = delete;

  void stop() noexcept;
  // Calls of operator new (all overloads) since the window opened.
  long news() const noexcept;
  // Calls of malloc/calloc/realloc since the window opened (0 where not supported).
  long mallocs() const noexcept;
  // news() + mallocs(): 0 exactly when nothing was allocated by either route.
  long total() const noexcept { return news() + mallocs(); }
};

// Keeps the optimiser from removing an allocation whose result is otherwise unused.
template <typename T>
void do_not_optimize(T const& value) {
  asm volatile("" : : "g"(&value) : "memory");
}

}  // namespace dsh_test
