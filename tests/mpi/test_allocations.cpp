// tests/mpi/test_allocations.cpp — a steady-state frame allocates nothing.
//
// Every operator new of this program is counted (MPI's own mallocs are not:
// they do not go through it). Each rank composites frames of one layout
// with the compositor's defaults but the method, the result and the pixel
// format: after a few frames every buffer, list and compiled program has
// reached its size, and a frame with the same layout must make no heap
// allocation on any rank. The same frames with a moving camera (every
// rank's rect shifts every frame, so the plan and the compiled program are
// rebuilt) are counted too and reported beside them: what a cache miss costs.
// Plain program (no test framework), like the other MPI tests.
#include <mpi.h>

// The replacement operator delete frees what the replacement operator new
// malloc'd; GCC sees only the pairing of the standard names.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "dsh/mpi/compositor.hpp"

namespace {
std::atomic<long> allocations{0};
bool counting = false;

void* allocate(std::size_t n, std::size_t align) {
  if (counting) allocations.fetch_add(1, std::memory_order_relaxed);
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = std::malloc(n ? n : 1);
  } else if (posix_memalign(&p, align, n ? n : 1) != 0) {
    p = nullptr;
  }
  return p;
}
}  // namespace

void* operator new(std::size_t n) {
  if (void* p = allocate(n, 0)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  if (void* p = allocate(n, std::size_t(a))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return ::operator new(n, a); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return allocate(n, 0); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return allocate(n, 0); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return allocate(n, std::size_t(a)); }
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate(n, std::size_t(a));
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {
constexpr int width = 160, height = 120;

// Rank me's partial for camera step `shift`: a rect that moves with it,
// random premultiplied pixels (some transparent), the identity elsewhere.
template <class P>
dsh::image<P> partial(int me, int n, int shift) {
  dsh::image<P> img(width, height);
  std::mt19937 g(unsigned(1000 + me));
  const int x0 = (me * 37 + shift * 3) % (width / 2), y0 = (me * 23 + shift * 2) % (height / 2);
  const int x1 = x0 + width / 3 + (me * 11) % (width / 4), y1 = y0 + height / 3 + (me * 7) % (height / 4);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  (void)n;
  for (int y = y0; y < std::min(y1, height); ++y)
    for (int x = x0; x < std::min(x1, width); ++x) {
      if (g() % 5 == 0) continue;
      const float a = u(g);
      const dsh::rgba32f v{a * u(g), a * u(g), a * u(g), a};
      img.at(x, y) = dsh::convert<P, dsh::rgba32f>(v);
    }
  return img;
}

struct counts {
  long steady = 0, moving = 0;  // the most allocations any rank made in one frame
};

// Frames of one configuration, with partials in P; `eight_bit`: the rgba8
// wire and an rgba8 result, the native 8-bit path (rgba32f partials rounded
// to rgba8 once, into a buffer kept between frames).
template <class P>
counts run(const dsh::strategy& method, bool gather, bool background, int me, int n, bool eight_bit) {
  dsh::mpi::options o;
  o.method = method;
  o.tiles = {4, 3};
  o.width = width;
  o.height = height;
  o.result = gather ? dsh::mpi::result::gather(0) : dsh::mpi::result::distributed();
  if (eight_bit) {
    o.wire = dsh::format::rgba8;
    o.final_format = dsh::format::rgba8;
  }
  if (background) o.background = {0.1f, 0.2f, 0.3f, 1.0f};
  dsh::mpi::compositor c(MPI_COMM_WORLD, o);
  const int position = (me + 1) % n;  // a permutation: rank n - 1 in front
  dsh::mpi::frame f;
  counts out;
  // Steady: one layout, frame after frame.
  const dsh::image<P> still = partial<P>(me, n, 0);
  long most = 0;
  for (int frame = 0; frame < 8; ++frame) {
    allocations = 0;
    counting = frame >= 4;  // the first frames size everything
    c.composite_into(still.const_view(), position, f);
    counting = false;
    most = std::max(most, allocations.load());
  }
  MPI_Allreduce(&most, &out.steady, 1, MPI_LONG, MPI_MAX, MPI_COMM_WORLD);
  // Moving: a new layout every frame (partials made before counting).
  std::vector<dsh::image<P>> moving;
  for (int frame = 0; frame < 6; ++frame) moving.push_back(partial<P>(me, n, frame + 1));
  most = 0;
  for (int frame = 0; frame < 6; ++frame) {
    allocations = 0;
    counting = frame >= 2;
    c.composite_into(moving[std::size_t(frame)].const_view(), position, f);
    counting = false;
    most = std::max(most, allocations.load());
  }
  MPI_Allreduce(&most, &out.moving, 1, MPI_LONG, MPI_MAX, MPI_COMM_WORLD);
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  int failures = 0;
  if (me == 0)
    std::printf("test_allocations: %d ranks, %dx%d; heap allocations per frame, the most of any rank\n"
                "  %-12s %-11s %-7s %-10s %6s %6s\n",
                n, width, height, "method", "result", "input", "background", "steady", "moving");
  for (const dsh::strategy& s : dsh::strategies)
    for (const bool gather : {true, false})
      for (const bool background : {false, true})
        for (const int input : {0, 1, 2}) {  // rgba32f, float path; rgba8, native; rgba32f rounded, native
          const counts k = input == 1 ? run<dsh::rgba8>(s, gather, background, me, n, true)
                                      : run<dsh::rgba32f>(s, gather, background, me, n, input == 2);
          if (me == 0)
            std::printf("  %-12s %-11s %-7s %-10s %6ld %6ld%s\n", std::string(s.name).c_str(),
                        gather ? "gather(0)" : "distributed", input == 0 ? "rgba32f" : input == 1 ? "rgba8" : "f32->u8",
                        background ? "yes" : "no", k.steady, k.moving,
                        k.steady != 0 ? "   <- FAIL: a steady frame allocated" : "");
          failures += k.steady != 0;
        }
  if (me == 0) std::printf(failures ? "test_allocations: %d configurations FAILED\n" : "test_allocations: %d ranks, all steady frames allocation-free\n", failures ? failures : n);
  MPI_Finalize();
  return failures ? 1 : 0;
}
