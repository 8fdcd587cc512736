#include "support/alloc_counter.hpp"

#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(SAI_SANITIZER_BUILD)
// Under ASan/TSan the sanitizer owns malloc and operator new: replacing them would bypass its
// checks (and free its blocks with the wrong allocator). Count through the runtime's hooks instead;
// every malloc/calloc/realloc/aligned/new of the program reaches them.
// (Declared here: GCC does not install <sanitizer/allocator_interface.h>.)
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));

namespace {
thread_local std::uint64_t g_allocs = 0;
thread_local int g_armed = 0;
void on_malloc(const volatile void*, std::size_t) {
  if (g_armed > 0) ++g_allocs;
}
void on_free(const volatile void*) {}
const int g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace

#else

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
}

namespace {
thread_local std::uint64_t g_allocs = 0;
thread_local int g_armed = 0;
inline void note() {
  if (g_armed > 0) ++g_allocs;
}
}  // namespace

extern "C" {
void* malloc(size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  note();
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
int posix_memalign(void** out, size_t align, size_t n) {
  note();
  void* p = __libc_memalign(align, n);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void* aligned_alloc(size_t align, size_t n) {
  note();
  return __libc_memalign(align, n);
}
void* memalign(size_t align, size_t n) {
  note();
  return __libc_memalign(align, n);
}
}

void* operator new(std::size_t n) {
  void* p = malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return malloc(n == 0 ? 1 : n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return malloc(n == 0 ? 1 : n);
}
void* operator new(std::size_t n, std::align_val_t a) {
  void* p = nullptr;
  if (posix_memalign(&p, static_cast<size_t>(a), n == 0 ? 1 : n) != 0) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { free(p); }
void operator delete[](void* p) noexcept { free(p); }
void operator delete(void* p, std::size_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t) noexcept { free(p); }
void operator delete(void* p, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { free(p); }

#endif  // SAI_SANITIZER_BUILD

namespace sai::test {

AllocationGuard::AllocationGuard() : start_(g_allocs) {
#if defined(SAI_SANITIZER_BUILD)
  (void)g_hooks_installed;
#endif
  ++g_armed;
}
AllocationGuard::~AllocationGuard() { --g_armed; }
std::uint64_t AllocationGuard::count() const { return g_allocs - start_; }
std::uint64_t thread_allocations() { return g_allocs; }

}  // namespace sai::test
