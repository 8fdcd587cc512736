// Global heap-allocation counter for tests that prove "no allocation in the loop".
// Linked into every test binary: it replaces malloc/calloc/realloc/free and the global
// operator new/delete, and counts calls made by the current thread while a scope is armed.
#pragma once

#include <cstdint>

namespace sai::test {

// Allocations (malloc/calloc/realloc/aligned/new) by this thread since the guard started.
class AllocationGuard {
 public:
  AllocationGuard();
  ~AllocationGuard();
  AllocationGuard(const AllocationGuard&) = delete;
  AllocationGuard& operator=(const AllocationGuard&) = delete;
  std::uint64_t count() const;

 private:
  std::uint64_t start_;
};

std::uint64_t thread_allocations();

}  // namespace sai::test
