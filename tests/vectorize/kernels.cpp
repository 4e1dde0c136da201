// One of dsh's span kernels, selected by -DDSH_KERNEL=<n>; check_vectorized.py
// compiles each alone with GCC's vectorizer report and reads the assembly.
#include <span>

#include "dsh/detail/denormals.hpp"
#include "dsh/over.hpp"

#if DSH_KERNEL == 1
void kernel(std::span<const dsh::rgba32f> f, std::span<dsh::rgba32f> b) noexcept { dsh::over_into_back<dsh::rgba32f, dsh::rgba32f>(f, b); }
#elif DSH_KERNEL == 2
void kernel(std::span<const dsh::rgba16f> f, std::span<dsh::rgba32f> b) noexcept { dsh::over_into_back<dsh::rgba16f, dsh::rgba32f>(f, b); }
#elif DSH_KERNEL == 3
void kernel(std::span<const dsh::rgba8> f, std::span<dsh::rgba32f> b) noexcept { dsh::over_into_back<dsh::rgba8, dsh::rgba32f>(f, b); }
#elif DSH_KERNEL == 4
void kernel(std::span<dsh::rgba32f> f, std::span<const dsh::rgba16f> b) noexcept { dsh::over_into_front<dsh::rgba32f, dsh::rgba16f>(f, b); }
#elif DSH_KERNEL == 5
void kernel(std::span<const dsh::rgba16f> f, std::span<dsh::rgba16f> b) noexcept { dsh::over_into_back<dsh::rgba16f, dsh::rgba16f>(f, b); }
#elif DSH_KERNEL == 6
void kernel(std::span<const dsh::rgba8> f, std::span<dsh::rgba8> b) noexcept { dsh::over_into_back<dsh::rgba8, dsh::rgba8>(f, b); }
#elif DSH_KERNEL == 10
void kernel(std::span<const dsh::rgba8> f, std::span<dsh::rgba8> b) noexcept { dsh::over_into_back<dsh::rgba8, dsh::rgba8>(f, b); }
#elif DSH_KERNEL == 7
void kernel(std::span<const dsh::rgba32f> s, std::span<dsh::rgba16f> d) noexcept { dsh::convert<dsh::rgba16f, dsh::rgba32f>(s, d); }
#elif DSH_KERNEL == 8
void kernel(std::span<const dsh::rgba32f> s, std::span<dsh::rgba8> d) noexcept { dsh::convert<dsh::rgba8, dsh::rgba32f>(s, d); }
#elif DSH_KERNEL == 9
void kernel(std::span<const dsh::rgba32f> s, std::span<dsh::rgba32f> d) noexcept { dsh::detail::copy_flushing_subnormals(s, d); }
#endif
