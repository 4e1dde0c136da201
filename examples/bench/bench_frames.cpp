// dsh-bench-frames — the measuring engine of dsh-bench (examples/bench/dsh_bench.py):
// renders the partial images of a real volume with dsh-render's ray caster and
// composites every frame with every configuration, over real MPI or SimGrid.
// Built with -DDSH_WITH_ICET (target dsh-bench-icet) it also composites the
// identical partial images with IceT, alternating with dsh frame by frame.
//
//   mpiexec -n N dsh-bench-frames --volume CT.npy --scene scene.json --views 24 --reps 1
//        --configs "dsh-rf,8x8,rgba32f,runs;bswap,-,rgba32f,runs,distributed;..." --csv out.csv
//        [--grids all|BXxBYxBZ] [--early-termination T] [--save-view0 DIR] [--icet]
//
// Per view: every rank renders its block (timed; a barrier follows), then
// every configuration composites the same partial images in turn, the
// starting configuration rotating from view to view. One CSV row per
// composited frame: the maxima (and means) over ranks from the compositor's
// statistics. Times are MPI_Wtime (simulated time under SimGrid).
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#ifdef DSH_WITH_ICET
#include <IceT.h>
#include <IceTMPI.h>
#endif

#include "../04-volume-render/raycast.hpp"
#include "../04-volume-render/scene.hpp"
#include "../04-volume-render/volume_io.hpp"
#include "dsh/mpi/compositor.hpp"
#include "dsh/scene/order.hpp"
#include "split.hpp"

namespace {

using namespace dsh_render;

using dsh_bench::split;

// Every assignment of n's factors to (x, y, z) with at most a factor 2
// between axes (the paper's protocol), or the one given.
std::vector<std::array<int, 3>> grids_for(int n, const std::string& spec) {
  std::vector<std::array<int, 3>> out;
  if (spec != "all") {
    const auto v = split(spec, 'x');
    out.push_back({std::stoi(v.at(0)), std::stoi(v.at(1)), std::stoi(v.at(2))});
    return out;
  }
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n / x; ++y) {
      if (n % (x * y) != 0) continue;
      const int z = n / (x * y);
      const int lo = std::min({x, y, z}), hi = std::max({x, y, z});
      if (hi <= 2 * lo) out.push_back({x, y, z});
    }
  if (out.empty()) out.push_back({n, 1, 1});
  return out;
}

struct config {
  std::string text;
  dsh::strategy method;
  std::string tiles;  // "TXxTY", "auto" or "-"
  dsh::format wire;
  bool runs;
  bool gather = true;  // result::gather(0) (dsh::deliver_to reshapes tiled schedules), or result::distributed()
};

struct row_writer {
  std::FILE* f = nullptr;
  void header() {
    std::fprintf(f, "library,ranks,grid,view,rep,config,method,tiles_requested,tiles,wire,encoding,early_termination,"
                    "render_s,plan_s,exchange_s,gather_s,composite_s,total_s,bytes_sent_max,bytes_sent_mean,pixels_sent_max,"
                    "pixels_sent_mean,pixels_received_max,messages_max,stages,result\n");
  }
};

#ifdef DSH_WITH_ICET
struct icet_config {
  std::string name;
  IceTEnum strategy;
  IceTEnum color;
};
#endif

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  std::string volume_path, scene_path, configs_text, csv_path, grids_text = "all", save_dir;
  int views = 24, reps = 1;
  double early = 2.0;
  bool with_icet = false, duplicate = true;
  const bool trace = std::getenv("DSH_BENCH_TRACE") != nullptr;  // real-time progress on stderr
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--volume") volume_path = next();
    else if (a == "--scene") scene_path = next();
    else if (a == "--configs") configs_text = next();
    else if (a == "--csv") csv_path = next();
    else if (a == "--grids") grids_text = next();
    else if (a == "--views") views = std::stoi(next());
    else if (a == "--reps") reps = std::stoi(next());
    else if (a == "--early-termination") early = std::stod(next());
    else if (a == "--save-view0") save_dir = next();
    else if (a == "--icet") with_icet = true;
    else if (a == "--no-dup") duplicate = false;  // SimGrid: MPI_Comm_dup costs ~38 s of real time at 1024 ranks
    else {
      if (me == 0) std::fprintf(stderr, "dsh-bench-frames: unknown option %s\n", a.c_str());
      MPI_Finalize();
      return 2;
    }
  }
  try {
#ifndef DSH_WITH_ICET
    if (with_icet) throw dsh::error(-1, "--icet", "", "this binary was built without IceT (use dsh-bench-icet)");
#endif
    const scene sc = read_scene(scene_path);
    const volume_info info = read_info(volume_path);
    volume_geometry g;
    g.n = {info.shape[2], info.shape[1], info.shape[0]};
    const spacing3 sp = sc.spacing ? *sc.spacing : spacing3{};
    g.s = {sp.x, sp.y, sp.z};

    std::vector<config> configs;
    for (const std::string& c : split(configs_text, ';')) {
      const auto f = split(c, ',');
      if (f.size() != 4 && f.size() != 5) throw dsh::error(-1, "--configs", c, "expected method,tiles,wire,runs|raw[,gather|distributed]");
      if (f[3] != "runs" && f[3] != "raw") throw dsh::error(-1, "--configs", c, "encoding must be runs or raw");
      if (f.size() == 5 && f[4] != "gather" && f[4] != "distributed")
        throw dsh::error(-1, "--configs", c, "result must be gather or distributed");
      configs.push_back({c, dsh::find_strategy(f[0], "--configs"), f[1], dsh::parse_format(f[2], "--configs"), f[3] == "runs",
                         f.size() == 4 || f[4] == "gather"});
    }
    std::vector<std::unique_ptr<dsh::mpi::compositor>> comps;
    std::vector<dsh::mpi::frame> frames(configs.size());  // reused: as a renderer compositing frame after frame
    for (const config& c : configs) {
      dsh::mpi::options o;
      o.method = c.method;
      o.wire = c.wire;
      o.encoding = c.runs ? dsh::encoding::active_runs : dsh::encoding::raw;
      o.result = c.gather ? dsh::mpi::result::gather(0) : dsh::mpi::result::distributed();
      o.validate = false;
      o.width = sc.width;
      o.height = sc.height;
      o.duplicate_communicator = duplicate;
      if (c.tiles == "auto") {
        o.tiles = dsh::mpi::auto_tiles;
      } else if (c.tiles != "-") {
        const auto t = split(c.tiles, 'x');
        o.tiles = {std::stoi(t.at(0)), std::stoi(t.at(1))};
      }
      comps.push_back(std::make_unique<dsh::mpi::compositor>(MPI_COMM_WORLD, o));
    }
#ifdef DSH_WITH_ICET
    std::vector<icet_config> icet_configs;
    IceTCommunicator icet_comm = nullptr;
    IceTContext icet_context = nullptr;
    if (with_icet) {
      icet_comm = icetCreateMPICommunicator(MPI_COMM_WORLD);
      icet_context = icetCreateContext(icet_comm);
      icetResetTiles();
      icetAddTile(0, 0, sc.width, sc.height, 0);
      icetStrategy(ICET_STRATEGY_SEQUENTIAL);
      icetCompositeMode(ICET_COMPOSITE_MODE_BLEND);
      icetSetDepthFormat(ICET_IMAGE_DEPTH_NONE);
      icetEnable(ICET_ORDERED_COMPOSITE);
      icetDisable(ICET_INTERLACE_IMAGES);
      for (IceTEnum color : {ICET_IMAGE_COLOR_RGBA_FLOAT, ICET_IMAGE_COLOR_RGBA_UBYTE}) {
        const std::string suffix = color == ICET_IMAGE_COLOR_RGBA_FLOAT ? "float" : "ubyte";
        icet_configs.push_back({"icet-bswap", ICET_SINGLE_IMAGE_STRATEGY_BSWAP, color});
        icet_configs.push_back({"icet-radixk", ICET_SINGLE_IMAGE_STRATEGY_RADIXK, color});
        icet_configs.push_back({"icet-radixkr", ICET_SINGLE_IMAGE_STRATEGY_RADIXKR, color});
        icet_configs.push_back({"icet-tree", ICET_SINGLE_IMAGE_STRATEGY_TREE, color});
        icet_configs.push_back({"icet-automatic", ICET_SINGLE_IMAGE_STRATEGY_AUTOMATIC, color});
      }
    }
#endif

    row_writer out;
    if (me == 0) {
      out.f = std::fopen(csv_path.c_str(), "w");
      if (!out.f) throw dsh::error(-1, "--csv", csv_path, "cannot write");
      out.header();
    }
    if (!save_dir.empty() && me == 0) std::filesystem::create_directories(save_dir);
    char early_buf[32];
    std::snprintf(early_buf, sizeof early_buf, "%g", early);
    const std::string early_text = early <= 1 ? std::string(early_buf) : std::string("off");

    const std::vector<std::array<int, 3>> grids = grids_for(n, grids_text);
    for (std::size_t gi = 0; gi < grids.size(); ++gi) {
      const std::array<int, 3>& b = grids[gi];
      const std::string grid_text = std::to_string(b[0]) + "x" + std::to_string(b[1]) + "x" + std::to_string(b[2]);
      const block_decomposition decomposition(g, b);
      const dsh::block_grid& blocks = decomposition.grid;
      const block_extent e = decomposition.block(me);
      const block_data data = read_block(volume_path, {e.lo[2], e.lo[1], e.lo[0]}, {e.hi[2], e.hi[1], e.hi[0]});
      render_options ro;
      ro.early_termination = early;
      const block_renderer renderer(g, e, data, sc, ro);
      for (int v = 0; v < views; ++v) {
        dsh::orbit o = sc.camera;
        o.azimuth_deg += 15.0 * v;
        const dsh::camera cam = dsh::orbit_camera(g.box().lo, g.box().hi, sc.width, sc.height, o);
        const dsh::layout bl = dsh::block_layout(blocks, cam);
        const int position = bl.order[std::size_t(me)];
        MPI_Barrier(MPI_COMM_WORLD);
        const double t0 = MPI_Wtime();
        render_counters counters;
        const auto real0 = std::chrono::steady_clock::now();
        const dsh::image<dsh::rgba32f> partial = renderer.render(cam, counters);
        if (trace) {
          double mine_real = std::chrono::duration<double>(std::chrono::steady_clock::now() - real0).count(), sum = 0;
          MPI_Reduce(&mine_real, &sum, 1, MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
          if (me == 0) std::fprintf(stderr, "trace: view %d: sum over ranks of real render time %.2f s\n", v, sum);
        }
        double render_s = MPI_Wtime() - t0;
        MPI_Allreduce(MPI_IN_PLACE, &render_s, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
        if (trace && me == 0)
          std::fprintf(stderr, "trace: view %d rendered in %.2f s real\n", v,
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - real0).count());
#ifdef DSH_WITH_ICET
        std::vector<float> full;
        std::vector<IceTInt> front_to_back;
        if (with_icet) {  // IceT wants the whole tile, rows bottom-up
          full.assign(std::size_t(sc.width) * std::size_t(sc.height) * 4, 0.0f);
          const dsh::rect r = partial.bounds();
          for (int y = r.y0; y < r.y1; ++y)
            for (int x = r.x0; x < r.x1; ++x) {
              const dsh::rgba32f p = partial.at(x, y);
              float* q = &full[(std::size_t(sc.height - 1 - y) * std::size_t(sc.width) + std::size_t(x)) * 4];
              q[0] = p.r;
              q[1] = p.g;
              q[2] = p.b;
              q[3] = p.a;
            }
          front_to_back.resize(std::size_t(n));
          for (int q = 0; q < n; ++q) front_to_back[std::size_t(bl.order[std::size_t(q)])] = q;
        }
#endif
        for (int rep = 0; rep < reps; ++rep) {
          const std::size_t start = std::size_t(v * reps + rep) % std::max<std::size_t>(configs.size(), 1);
          for (std::size_t k = 0; k < configs.size(); ++k) {
            const std::size_t c = (start + k) % configs.size();
            MPI_Barrier(MPI_COMM_WORLD);
            dsh::mpi::frame& f = frames[c];
            const auto real1 = std::chrono::steady_clock::now();
            comps[c]->composite_into(partial, position, f);
            if (trace && me == 0)
              std::fprintf(stderr, "trace: %s composited in %.2f s real\n", configs[c].text.c_str(),
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - real1).count());
            const auto& s = f.stats;
            if (me == 0) {
              std::fprintf(out.f, "dsh,%d,%s,%d,%d,%zu,%s,%s,%dx%d,%s,%s,%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.0f,%.1f,%.0f,%.1f,%.0f,%.0f,%d,%s\n",
                           n, grid_text.c_str(), v, rep, c, std::string(configs[c].method.name).c_str(),
                           configs[c].tiles.c_str(), s.tile_columns, s.tile_rows, std::string(dsh::to_string(configs[c].wire)).c_str(),
                           configs[c].runs ? "runs" : "raw", early_text.c_str(), render_s, s.plan.max, s.exchange.max,
                           s.gather.max, s.composite.max, s.total.max, s.bytes_sent.max, s.bytes_sent.mean, s.pixels_sent.max,
                           s.pixels_sent.mean, s.pixels_received.max, std::max(s.messages_sent.max, s.messages_received.max),
                           s.stages, configs[c].gather ? "gather" : "distributed");
              if (!save_dir.empty() && v == 0 && rep == 0 && gi == 0 && configs[c].gather) {
                std::string name = configs[c].text;
                std::replace(name.begin(), name.end(), ',', '_');
                std::ofstream img(save_dir + "/" + name + ".f32", std::ios::binary);
                const auto& final_image = f.final_image.as<dsh::rgba32f>();
                img.write(reinterpret_cast<const char*>(final_image.pixels().data()),
                          std::streamsize(final_image.pixels().size_bytes()));
              }
            }
          }
#ifdef DSH_WITH_ICET
          for (const icet_config& ic : icet_configs) {
            icetSetColorFormat(ic.color);
            icetSingleImageStrategy(ic.strategy);
            icetCompositeOrder(front_to_back.data());
            const IceTFloat background[4] = {0, 0, 0, 0};
            const IceTDouble identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
            std::vector<unsigned char> bytes;
            const void* buffer = full.data();
            if (ic.color == ICET_IMAGE_COLOR_RGBA_UBYTE) {  // the same partial, rounded to 8 bits
              bytes.resize(full.size());
              for (std::size_t i = 0; i < full.size(); ++i) bytes[i] = dsh::pixel_traits<dsh::rgba8>::encode(full[i]);
              buffer = bytes.data();
            }
            MPI_Barrier(MPI_COMM_WORLD);
            const double c0 = MPI_Wtime();
            IceTImage image = icetCompositeImage(buffer, nullptr, nullptr, identity, identity, background);
            double seconds = MPI_Wtime() - c0;
            IceTInt sent = 0;
            icetGetIntegerv(ICET_BYTES_SENT, &sent);
            double bytes_sent = double(sent), bytes_max = 0, bytes_sum = 0;
            MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
            MPI_Allreduce(&bytes_sent, &bytes_max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
            MPI_Allreduce(&bytes_sent, &bytes_sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
            const std::string wire = ic.color == ICET_IMAGE_COLOR_RGBA_FLOAT ? "float" : "ubyte";
            if (me == 0) {
              std::fprintf(out.f, "icet,%d,%s,%d,%d,-1,%s,-,1x1,%s,active-pixels,%s,%.9g,0,%.9g,0,%.9g,%.9g,%.0f,%.1f,0,0,0,0,0,gather\n", n,
                           grid_text.c_str(), v, rep, ic.name.c_str(), wire.c_str(), early_text.c_str(), render_s, seconds,
                           seconds, seconds, bytes_max, bytes_sum / n);
              if (!save_dir.empty() && v == 0 && rep == 0 && gi == 0) {
                std::ofstream img(save_dir + "/" + ic.name + "_" + wire + ".f32", std::ios::binary);
                const IceTSizeType w = icetImageGetWidth(image), h = icetImageGetHeight(image);
                std::vector<float> rgba(std::size_t(w) * std::size_t(h) * 4);
                if (ic.color == ICET_IMAGE_COLOR_RGBA_FLOAT) {
                  icetImageCopyColorf(image, rgba.data(), ICET_IMAGE_COLOR_RGBA_FLOAT);
                } else {
                  std::vector<IceTUByte> u(rgba.size());
                  icetImageCopyColorub(image, u.data(), ICET_IMAGE_COLOR_RGBA_UBYTE);
                  for (std::size_t i = 0; i < u.size(); ++i) rgba[i] = float(u[i]) / 255.0f;
                }
                // back to top-down rows
                for (IceTSizeType y = 0; y < h; ++y)
                  img.write(reinterpret_cast<const char*>(&rgba[std::size_t(h - 1 - y) * std::size_t(w) * 4]),
                            std::streamsize(std::size_t(w) * 16));
              }
            }
          }
#endif
        }
      }
    }
    if (me == 0) std::fclose(out.f);
#ifdef DSH_WITH_ICET
    if (with_icet) {
      icetDestroyContext(icet_context);
      icetDestroyMPICommunicator(icet_comm);
    }
#endif
  } catch (const std::exception& e) {
    if (me == 0) std::fprintf(stderr, "dsh-bench-frames: error: %s\n", e.what());
    MPI_Finalize();
    return 2;
  }
  MPI_Finalize();
  return 0;
}
