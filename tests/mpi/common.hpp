// tests/mpi/common.hpp — deterministic scenes for the MPI tests (no test
// framework, so the same programs build with smpicxx for SimGrid).
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "dsh/dsh.hpp"

namespace dsh_mpi_test {

struct scene {
  int width = 0, height = 0;
  std::vector<int> order;                        // visibility position per rank
  std::vector<dsh::image<dsh::rgba32f>> frames;  // every rank's full-screen partial image
};

// The same scene on every rank (seeded): n ranks, random rects (some empty),
// random premultiplied pixels inside them (some transparent), zeros outside.
// Rank q's image comes from its own seed, so a rank that only needs its own
// (only != -1) does not generate the others (they stay empty).
// width/height > 0 fix the screen size instead of drawing it.
inline scene make_scene(unsigned seed, int n, int max_side, bool all_empty = false, int only = -1, int width = 0,
                        int height = 0) {
  std::mt19937 rng(seed);
  auto uniform = [](std::mt19937& g, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(g); };
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  scene s;
  s.width = uniform(rng, 1, max_side);
  s.height = uniform(rng, 1, max_side);
  if (width > 0) s.width = width;
  if (height > 0) s.height = height;
  s.order.resize(std::size_t(n));
  std::iota(s.order.begin(), s.order.end(), 0);
  std::shuffle(s.order.begin(), s.order.end(), rng);
  for (int q = 0; q < n; ++q) {
    dsh::image<dsh::rgba32f> f(s.width, s.height);
    std::mt19937 g(seed * 7919u + unsigned(q) * 104729u + 1u);
    if ((only < 0 || only == q) && !all_empty && uniform(g, 0, 6) != 0) {
      const int x0 = uniform(g, 0, s.width - 1), y0 = uniform(g, 0, s.height - 1);
      const int x1 = uniform(g, x0 + 1, s.width), y1 = uniform(g, y0 + 1, s.height);
      const bool sparse = uniform(g, 0, 1) == 1;
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
          if (sparse && uniform(g, 0, 2) == 0) continue;
          const float a = uniform(g, 0, 9) == 0 ? 1.0f : u(g);
          f.at(x, y) = {a * u(g), a * u(g), a * u(g), a};
        }
    }
    s.frames.push_back(std::move(f));
  }
  return s;
}

inline std::vector<dsh::image_view<const dsh::rgba32f>> views(const scene& s) {
  std::vector<dsh::image_view<const dsh::rgba32f>> v;
  for (const auto& f : s.frames) v.push_back(f.const_view());
  return v;
}

// Max over pixels and colour channels of (|err_c| + |err_a|) / bound, against
// a long-double front-to-back composite; <= 1 means within the documented bound.
template <dsh::pixel_format Wire>
double worst_error_ratio(const scene& s, const dsh::schedule& sched, const dsh::image<dsh::rgba32f>& result) {
  const std::vector<int> by_position = [&] {
    std::vector<int> r(s.order.size());
    for (std::size_t q = 0; q < s.order.size(); ++q) r[std::size_t(s.order[q])] = int(q);
    return r;
  }();
  double worst = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      long double c[4] = {0, 0, 0, 0};
      int m = 0;
      for (auto it = by_position.rbegin(); it != by_position.rend(); ++it) {
        const dsh::rgba32f p = s.frames[std::size_t(*it)].at(x, y);
        if (p.a == 0) continue;
        ++m;
        const long double t = 1.0L - p.a;
        c[0] = p.r + t * c[0];
        c[1] = p.g + t * c[1];
        c[2] = p.b + t * c[2];
        c[3] = p.a + t * c[3];
      }
      int sends = 0;
      for (const dsh::task& t : sched.tasks) sends += t.region.contains(x, y) ? 1 : 0;
      const double bound = dsh::composite_error_bound<dsh::rgba32f, Wire>(m, sends) + 1e-15;
      const dsh::rgba32f r = result.at(x, y);
      const long double ea = std::fabs(r.a - c[3]);
      const long double e = std::max({std::fabs(r.r - c[0]) + ea, std::fabs(r.g - c[1]) + ea, std::fabs(r.b - c[2]) + ea});
      worst = std::max(worst, double(e) / bound);
    }
  return worst;
}

// Gathers every rank's message to rank 0 and checks they are all equal and
// contain the expected words; returns true on every rank if so.
// Collective: every rank's ints, concatenated in rank order, on `root`
// (empty elsewhere).
inline std::vector<int> gather_ints(const std::vector<int>& mine, int root, MPI_Comm comm) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  int count = int(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(n)), displs(static_cast<std::size_t>(n));
  MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, root, comm);
  int total = 0;
  for (int q = 0; q < n; ++q) {
    displs[std::size_t(q)] = total;
    total += counts[std::size_t(q)];
  }
  std::vector<int> all(static_cast<std::size_t>(me == root ? total : 0));
  MPI_Gatherv(mine.data(), count, MPI_INT, all.data(), counts.data(), displs.data(), MPI_INT, root, comm);
  return all;
}

inline bool same_error_everywhere(const std::string& msg, const std::vector<std::string>& words, MPI_Comm comm, const char* label) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  int length = int(msg.size());
  std::vector<int> lengths(static_cast<std::size_t>(n));
  MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, comm);
  std::vector<int> displs(static_cast<std::size_t>(n));
  int total = 0;
  for (int q = 0; q < n; ++q) {
    displs[std::size_t(q)] = total;
    total += lengths[std::size_t(q)];
  }
  std::vector<char> all(std::size_t(std::max(total, 1)));
  MPI_Gatherv(msg.data(), length, MPI_CHAR, all.data(), lengths.data(), displs.data(), MPI_CHAR, 0, comm);
  int ok = 1;
  if (me == 0) {
    for (int q = 0; q < n; ++q) {
      const std::string other(all.data() + displs[std::size_t(q)], std::size_t(lengths[std::size_t(q)]));
      if (other != msg) {
        std::fprintf(stderr, "%s: rank %d says \"%s\" but rank 0 says \"%s\"\n", label, q, other.c_str(), msg.c_str());
        ok = 0;
      }
    }
    for (const std::string& w : words)
      if (msg.find(w) == std::string::npos) {
        std::fprintf(stderr, "%s: \"%s\" lacks \"%s\"\n", label, msg.c_str(), w.c_str());
        ok = 0;
      }
    if (ok) std::printf("%s: every rank: %s\n", label, msg.c_str());
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, comm);
  return ok == 1;
}

struct checker {
  int rank = 0;
  int failures = 0;
  void operator()(bool ok, const std::string& what) {
    if (!ok) {
      ++failures;
      std::fprintf(stderr, "rank %d: FAILED: %s\n", rank, what.c_str());
    }
  }
  // Sum of failures over all ranks (collective).
  int total(MPI_Comm comm) const {
    int sum = 0;
    MPI_Allreduce(&failures, &sum, 1, MPI_INT, MPI_SUM, comm);
    return sum;
  }
};

}  // namespace dsh_mpi_test
