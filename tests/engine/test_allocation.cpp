// No heap allocation per evaluation (BM_EvaluateGait and BM_EvaluateGaitGradient run
// allocation-free once the Evaluation's buffers exist).
//
// This file replaces the global operator new/delete of the whole test_engine binary, and also
// interposes malloc & co. (Eigen's dynamic matrices allocate with std::malloc, not operator new).
// Both only forward to glibc unless a counting scope is active, so the other tests are
// unaffected. The first counted allocation's call stack is kept and printed on failure.
#include <gtest/gtest.h>

#include <execinfo.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "tests/engine/test_support.hpp"

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
}

namespace gaitsynth::test::allocation {

std::atomic<bool> counting{false};
std::atomic<long> operator_new_calls{0}, malloc_calls{0};
thread_local bool inside = false;  // re-entrancy guard (backtrace may allocate)
void* first_stack[48];
int first_depth = 0;

inline void note(std::atomic<long>& counter) {
  if (!counting.load(std::memory_order_relaxed) || inside) return;
  inside = true;
  if (counter.fetch_add(1) == 0 && operator_new_calls + malloc_calls == 1) first_depth = backtrace(first_stack, 48);
  inside = false;
}

// Counts the allocations made between construction and destruction.
class Scope {
 public:
  Scope() {
    operator_new_calls = 0;
    malloc_calls = 0;
    first_depth = 0;
    counting = true;
  }
  ~Scope() { counting = false; }
  long news() const { return operator_new_calls.load(); }
  long mallocs() const { return malloc_calls.load(); }
  // symbolized stack of the first allocation (addresses; resolve with addr2line -e test_engine)
  static void print_first_stack() {
    if (first_depth > 0) backtrace_symbols_fd(first_stack, first_depth, STDERR_FILENO);
  }
};

}  // namespace gaitsynth::test::allocation

// ---- the replacements ------------------------------------------------------------------------------
namespace ga = gaitsynth::test::allocation;

extern "C" {
void* malloc(size_t n) noexcept {
  ga::note(ga::malloc_calls);
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) noexcept {
  ga::note(ga::malloc_calls);
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) noexcept {
  ga::note(ga::malloc_calls);
  return __libc_realloc(p, n);
}
void free(void* p) noexcept { __libc_free(p); }
int posix_memalign(void** out, size_t alignment, size_t n) noexcept {
  ga::note(ga::malloc_calls);
  void* p = __libc_memalign(alignment, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(size_t alignment, size_t n) noexcept {
  ga::note(ga::malloc_calls);
  return __libc_memalign(alignment, n);
}
void* memalign(size_t alignment, size_t n) noexcept {
  ga::note(ga::malloc_calls);
  return __libc_memalign(alignment, n);
}
}

namespace {
void* counted_new(std::size_t n) {
  ga::note(ga::operator_new_calls);
  if (n == 0) n = 1;
  if (void* p = __libc_malloc(n)) return p;
  throw std::bad_alloc();
}
void* counted_new_aligned(std::size_t n, std::align_val_t a) {
  ga::note(ga::operator_new_calls);
  if (n == 0) n = 1;
  if (void* p = __libc_memalign(static_cast<size_t>(a), n)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t n) { return counted_new(n); }
void* operator new[](std::size_t n) { return counted_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }

// ---- the tests -------------------------------------------------------------------------------------
namespace gaitsynth::test {
namespace {

TEST(AllocationCounter, SeesOperatorNewAndMalloc) {
  {
    void* warm[4];
    backtrace(warm, 4);  // loads the unwinder outside the scope
  }
  allocation::Scope scope;
  std::vector<int>* v = new std::vector<int>(100);
  Eigen::VectorXd* x = new Eigen::VectorXd(1000);  // Eigen: std::malloc
  delete x;
  delete v;
  EXPECT_GE(scope.news(), 3);    // two objects and the vector's buffer
  EXPECT_GE(scope.mallocs(), 1);  // Eigen's buffer (operator new forwards to glibc directly)
}

struct Case {
  const char* name;
  EvaluationSettings settings;
};

std::vector<Case> cases() {
  EvaluationSettings no_coulomb = settings_with(32, 12, 0.0);
  no_coulomb.coulomb_friction = false;
  return {{"search grid, smoothed friction", settings_with(24, 12, 0.2)},
          {"default grid, exact friction", settings_with(32, 12, 0.0)},
          {"verification grid, exact friction", settings_with(96, 32, 0.0)},
          {"no Coulomb friction", no_coulomb}};
}

TEST(Allocation, NoneAcrossEvaluationsAfterTheFirstCall) {
  ASSERT_TRUE(feasible_optimum().feasible);
  void* warm[4];
  backtrace(warm, 4);
  std::mt19937_64 rng(5);
  std::vector<Parameters> points;
  for (int k = 0; k < 6; ++k) points.push_back(perturbed(feasible_optimum().parameters, 1e-2, rng));
  Parameters undefined = feasible_optimum().parameters;
  undefined[kStepLength] = 2.0;
  points.push_back(undefined);
  points.push_back(Parameters::Zero());

  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const GaitEvaluator ev(rabbit(), default_limits(), c.settings);
    Evaluation e = ev.make_evaluation();
    ev.evaluate(points[0], e);  // the first call may allocate (nothing should, but it is allowed)
    ev.evaluate_with_gradient(points[0], e);
    // every entry point, over all the points: no operator new, no malloc
    const auto expect_none = [&](const char* what, auto&& evaluate) {
      long news = 0, mallocs = 0;
      {
        allocation::Scope scope;
        for (const Parameters& p : points) evaluate(p);
        news = scope.news(), mallocs = scope.mallocs();
      }
      EXPECT_EQ(news, 0) << "operator new in " << what;
      EXPECT_EQ(mallocs, 0) << "malloc in " << what;
      if (news + mallocs > 0) allocation::Scope::print_first_stack();
    };
    expect_none("evaluate()", [&](const Parameters& p) { ev.evaluate(p, e); });
    expect_none("evaluate_with_gradient()", [&](const Parameters& p) { ev.evaluate_with_gradient(p, e); });
    expect_none("evaluate_with_gauss_newton()", [&](const Parameters& p) { ev.evaluate_with_gauss_newton(p, e); });
  }
}

}  // namespace
}  // namespace gaitsynth::test
