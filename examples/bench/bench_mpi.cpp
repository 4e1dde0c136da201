// dsh-bench-mpi — compositing time and bytes per method over MPI (real Open
// MPI or SimGrid SMPI), on partial images of a block-decomposed volume.
//
// Each rank owns one block of a 512x512x269 box (grid from n, at most a factor
// 2 between axes) and renders it with a ray caster for a constant-density
// box per block (alpha = 1 - exp(-sigma * chord)), so every partial image has
// the real projected shape of its block. Views orbit the body axis. For every
// view, every method / wire / encoding runs in turn (interleaved, because
// the machine's speed drifts), and medians over views and repetitions are
// printed: the exchange (compositing) time and the gather, both the max over
// ranks, bytes and messages per rank, stages. Figures, not assertions.
//
// As in the paper, when n does not split evenly over the three axes the
// figures are medians over every assignment of the factors to the axes
// (--grid BXxBYxBZ picks one).
//
//   mpiexec -n 4 build/bin/dsh-bench-mpi [--views 8] [--reps 3] [--screen 512] [--tiles 8x8|auto] [--grid 2x1x2]
//            [--methods dsh-rf,bswap,...] [--wires rgba32f,rgba16f,rgba8] [--csv FILE]
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "dsh/mpi/compositor.hpp"
#include "dsh/scene/order.hpp"
#include "split.hpp"

namespace {

std::array<int, 3> grid_for(int n) {
  // Factor n into three near-equal factors (at most a factor 2 apart when n is a power of two).
  std::array<int, 3> g{1, 1, 1};
  for (int f = 2; n > 1;) {
    if (n % f == 0) {
      *std::min_element(g.begin(), g.end()) *= f;
      n /= f;
    } else {
      ++f;
    }
  }
  std::sort(g.begin(), g.end());
  return {g[1], g[0], g[2]};  // the largest count along z (the longest axis of a body CT)
}

// A constant-density block seen by cam: alpha from the chord length through the box.
dsh::image<dsh::rgba32f> render_block(const dsh::camera& cam, const dsh::box& b, float density, dsh::rgba32f colour) {
  dsh::image<dsh::rgba32f> img(cam.width, cam.height);
  const dsh::rect r = dsh::project_box(cam, b);
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) {
      const dsh::ray ray = cam.ray_through(x + 0.5, y + 0.5);
      double t0 = -1e300, t1 = 1e300;
      for (int a = 0; a < 3; ++a) {
        if (std::fabs(ray.direction[a]) < 1e-15) {
          if (ray.origin[a] < b.lo[a] || ray.origin[a] > b.hi[a]) t1 = -1e300;
          continue;
        }
        double u = (b.lo[a] - ray.origin[a]) / ray.direction[a], v = (b.hi[a] - ray.origin[a]) / ray.direction[a];
        if (u > v) std::swap(u, v);
        t0 = std::max(t0, u);
        t1 = std::min(t1, v);
      }
      if (t1 <= t0) continue;
      const float alpha = float(1.0 - std::exp(-double(density) * (t1 - t0)));
      img.at(x, y) = {alpha * colour.r, alpha * colour.g, alpha * colour.b, alpha};
    }
  return img;
}

using dsh_bench::split;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

struct series {
  std::vector<double> plan, exchange, gather, bytes_max, bytes_mean, messages_max, pixels_max, stages;
  int tiles_c = 1, tiles_r = 1;
};

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  int views = 8, reps = 3, screen = 512;
  std::string grid_option, tiles = "8x8", methods = "dsh-rf,dsh-sf,bswap,radixk,direct,tree", wires = "rgba32f,rgba16f,rgba8",
              csv;
  bool encodings_both = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--views") views = std::stoi(next());
    else if (a == "--reps") reps = std::stoi(next());
    else if (a == "--screen") screen = std::stoi(next());
    else if (a == "--tiles") tiles = next();
    else if (a == "--grid") grid_option = next();
    else if (a == "--methods") methods = next();
    else if (a == "--wires") wires = next();
    else if (a == "--csv") csv = next();
    else if (a == "--runs-only") encodings_both = false;
    else {
      if (me == 0) std::fprintf(stderr, "dsh-bench-mpi: unknown option %s\n", a.c_str());
      MPI_Finalize();
      return 2;
    }
  }
  try {
    std::vector<std::array<int, 3>> grids;
    if (!grid_option.empty()) {
      const auto t = split(grid_option, 'x');
      grids.push_back({std::stoi(t.at(0)), std::stoi(t.at(1)), std::stoi(t.at(2))});
      if (grids[0][0] * grids[0][1] * grids[0][2] != n) throw dsh::error(-1, "--grid", grid_option, "the block count must equal the number of ranks");
    } else {
      std::array<int, 3> g = grid_for(n);
      std::sort(g.begin(), g.end());
      do grids.push_back(g);
      while (std::next_permutation(g.begin(), g.end()));
    }
    const dsh::box volume{{0, 0, 0}, {512, 512, 269}};
    const float hue = float(me) / float(std::max(n - 1, 1));
    const dsh::rgba32f colour{1.0f - hue, 0.3f + 0.4f * hue, hue, 1.0f};
    const float density = 0.004f + 0.004f * float((me * 7) % 5) / 4.0f;

    struct config {
      dsh::strategy m;
      dsh::format w;
      bool runs;
    };
    std::vector<config> configs;
    for (const std::string& m : split(methods, ','))
      for (const std::string& w : split(wires, ','))
        for (bool runs : {true, false}) {
          if (!runs && !encodings_both) continue;
          configs.push_back({dsh::find_strategy(m, "--methods"), dsh::parse_format(w, "--wires"), runs});
        }
    std::vector<std::unique_ptr<dsh::mpi::compositor>> comps;
    for (const config& c : configs) {
      dsh::mpi::options o;
      o.method = c.m;
      o.wire = c.w;
      o.encoding = c.runs ? dsh::encoding::active_runs : dsh::encoding::raw;
      o.validate = false;
      o.width = screen;
      o.height = screen;
      if (tiles == "auto") {
        o.tiles = dsh::mpi::auto_tiles;
      } else {
        const auto t = split(tiles, 'x');
        o.tiles = {std::stoi(t.at(0)), std::stoi(t.at(1))};
      }
      comps.push_back(std::make_unique<dsh::mpi::compositor>(MPI_COMM_WORLD, o));
    }
    std::vector<series> results(configs.size());
    double render_seconds = 0;
    for (const auto& g : grids) {
      const dsh::block_grid grid = dsh::uniform_grid(volume, g[0], g[1], g[2]);
      const dsh::box mine = grid.block_box(me);
      for (int v = 0; v < views; ++v) {
        dsh::orbit o;
        o.azimuth_deg = 15.0 * v;
        o.elevation_deg = 0;
        const dsh::camera cam = dsh::orbit_camera(volume.lo, volume.hi, screen, screen, o);
        const double t0 = MPI_Wtime();
        const dsh::image<dsh::rgba32f> frame = render_block(cam, mine, density, colour);
        // Hand over only the block's projected rect, as a renderer would.
        const dsh::image_view<const dsh::rgba32f> partial = frame.const_view().subview(dsh::project_box(cam, mine));
        render_seconds += MPI_Wtime() - t0;
        const int position = dsh::block_layout(grid, cam).order[std::size_t(me)];
        for (int r = 0; r < reps; ++r)
          for (std::size_t c = 0; c < configs.size(); ++c) {
            MPI_Barrier(MPI_COMM_WORLD);
            const dsh::mpi::frame f = comps[c]->composite(partial, position);
            series& s = results[c];
            s.plan.push_back(f.stats.plan.max);
            s.exchange.push_back(f.stats.exchange.max);
            s.gather.push_back(f.stats.gather.max);
            s.bytes_max.push_back(f.stats.bytes_sent.max);
            s.bytes_mean.push_back(f.stats.bytes_sent.mean);
            s.messages_max.push_back(std::max(f.stats.messages_sent.max, f.stats.messages_received.max));
            s.pixels_max.push_back(f.stats.pixels_sent.max);
            s.stages.push_back(f.stats.stages);
            s.tiles_c = f.stats.tile_columns;
            s.tiles_r = f.stats.tile_rows;
          }
      }
    }
    if (me == 0) {
      std::string grid_text;
      for (const auto& g : grids)
        grid_text += (grid_text.empty() ? "" : ", ") + std::to_string(g[0]) + "x" + std::to_string(g[1]) + "x" + std::to_string(g[2]);
      std::printf("dsh-bench-mpi: n = %d ranks, block grids %s of a 512x512x269 box, %dx%d screen, %d views 15 deg apart x %d reps, tiles %s\n",
                  n, grid_text.c_str(), screen, screen, views, reps, tiles.c_str());
      std::printf("median over views and repetitions; times are the max over ranks (MPI_Wtime)\n\n");
      std::printf("| method | wire | encoding | tiles | plan ms | exchange ms | gather ms | max bytes sent/rank | mean bytes sent/rank | max pixels sent/rank | max msgs/rank | stages |\n");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
      std::FILE* out = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
      if (out)
        std::fprintf(out, "ranks,method,wire,encoding,tiles,plan_ms,exchange_ms,exchange_min_ms,exchange_max_ms,gather_ms,"
                          "bytes_sent_max,bytes_sent_mean,pixels_sent_max,messages_max,stages\n");
      for (std::size_t c = 0; c < configs.size(); ++c) {
        const series& s = results[c];
        const char* enc = configs[c].runs ? "active runs" : "raw";
        const std::string t = configs[c].m.tiled ? std::to_string(s.tiles_c) + "x" + std::to_string(s.tiles_r) : "-";
        std::printf("| %s | %s | %s | %s | %.3f | %.3f | %.3f | %.0f | %.0f | %.0f | %.0f | %.0f |\n",
                    std::string(configs[c].m.name).c_str(), std::string(dsh::to_string(configs[c].w)).c_str(),
                    enc, t.c_str(), median(s.plan) * 1e3, median(s.exchange) * 1e3, median(s.gather) * 1e3, median(s.bytes_max),
                    median(s.bytes_mean), median(s.pixels_max), median(s.messages_max), median(s.stages));
        if (out)
          std::fprintf(out, "%d,%s,%s,%s,%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.0f,%.1f,%.0f,%.0f,%.0f\n", n,
                       std::string(configs[c].m.name).c_str(), std::string(dsh::to_string(configs[c].w)).c_str(),
                       enc, t.c_str(), median(s.plan) * 1e3, median(s.exchange) * 1e3,
                       *std::min_element(s.exchange.begin(), s.exchange.end()) * 1e3,
                       *std::max_element(s.exchange.begin(), s.exchange.end()) * 1e3, median(s.gather) * 1e3,
                       median(s.bytes_max), median(s.bytes_mean), median(s.pixels_max), median(s.messages_max),
                       median(s.stages));
      }
      if (out) std::fclose(out);
      std::printf("\nrendering the partial images took %.3f s per view on rank 0\n", render_seconds / (views * double(grids.size())));
    }
  } catch (const dsh::error& e) {
    std::fprintf(stderr, "rank %d: dsh-bench-mpi: error: %s\n", me, e.what());
    MPI_Finalize();
    return 2;
  }
  MPI_Finalize();
  return 0;
}
