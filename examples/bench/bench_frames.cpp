// dsh-bench-frames — the measuring engine of dsh-bench (examples/bench/dsh_bench.py):
// renders the partial images of a real volume with dsh-render's ray caster and
// composites every frame with every configuration, over real MPI or SimGrid.
// Built with -DDSH_WITH_ICET (target dsh-bench-icet) it also composites the
// identical partial images with IceT, its configurations in the same blocks.
//
//   mpiexec -n N dsh-bench-frames --volume CT.npy --scene scene.json --views 24 --reps 1
//        --configs "dsh-rf,8x8,rgba32f,runs;bswap,-,rgba32f,runs,distributed;dsh-rf,8x8,rgba8,runs,gather,rgba8;..."
//        (an encoding ending in :unchecked, e.g. runs:unchecked, turns options.check_pixels off;
//        in :float, options.native_rgba8 off; in :nodeliver, options.deliver_to_root off)
//        --csv out.csv [--grids all|BXxBYxBZ] [--early-termination T] [--save-view0 DIR]
//        [--icet] [--icet-strategies bswap,radixk,radixkr,tree,automatic] [--icet-colors float,ubyte,ubyte-from-float]
//        [--calibrate FILE.json] [--first-view K] [--no-dup] [--warmup W] [--collective-gather-from N]
//        [--pairs] [--rounds R]
//   DSH_BENCH_PERF_CTL=PREFIX: perf record on around the timed calls only (perf_switch below)
//
// A config is method,tiles,wire,encoding[,gather|distributed[,final format[,input format]]];
// tiles TXxTY, "auto" or "-"; ":tight" or ":loose" after a grid sets
// options.tight_tiles (true, false; without it the library's default); the
// input format rgba8 hands the compositor the partial rounded to rgba8 before
// the timer (a GL readback), as IceT's "ubyte" colour is; IceT's
// "ubyte-from-float" rounds the float partial inside its timer, as dsh's
// float-input configs with an rgba8 result do.
// Per view: every rank renders its block (timed; a barrier follows), the
// reference configuration composites the view once, unrecorded (the image
// every gathered image is compared with), then the blocks run: every
// configuration, dsh's and IceT's, in an order shuffled per view
// (block_order), composites W warm-up frames (default 1; unrecorded: a
// renderer's first frame allocates the buffers that later frames reuse, and
// both libraries are measured in that steady state) and then --reps recorded
// frames back to back; --rounds R (default 1) runs a view's blocks R times,
// each round in a fresh shuffle, so that a slow spell of the host's (it moved
// whole blocks by a fifth, docs/benchmarks.md) falls on every configuration
// alike; a row's rep counts on across rounds. One CSV row per recorded
// frame: the maxima (and means)
// over ranks from the compositor's statistics, the view's active pixels
// (summed and max over ranks, and of the composite) for the alpha-beta-gamma
// floor, and for gathered images the max abs difference from dsh's gathered
// rgba32f image of the same frame (the first such config), IceT's included,
// and the compositor's optional figures (metadata and planning seconds,
// metadata bytes, bytes copied, plan reuse) when its statistics have them.
// --collective-gather-from N sets options.collective_gather_from for every
// configuration (1: the gather by one MPI_Gatherv at every n; a number above
// n: point to point), for comparing the two; without it the library's default.
// Times are MPI_Wtime (simulated time under SimGrid).
#include <mpi.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#ifdef DSH_WITH_ICET
#include <IceT.h>
#include <IceTMPI.h>
#include <sys/mman.h>

#include "icet_timers.hpp"
#endif

#include "../04-volume-render/raycast.hpp"
#include "../04-volume-render/scene.hpp"
#include "../04-volume-render/volume_io.hpp"
#include <nlohmann/json.hpp>

#include "dsh/mpi/compositor.hpp"
#include "dsh/over.hpp"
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
  std::string tightness;  // "", ":tight" (options.tight_tiles = true) or ":loose" (false)
  dsh::format wire;
  bool runs;
  bool gather = true;  // result::gather(0) (dsh::deliver_to reshapes tiled schedules), or result::distributed()
  dsh::format final_format = dsh::format::rgba32f;
  dsh::format input = dsh::format::rgba32f;  // the partial handed to the compositor: float, or rounded to rgba8 before the timer
  bool check_pixels = true;                   // options.check_pixels (false: "runs:unchecked")
  bool native_rgba8 = true;                   // options.native_rgba8 (false: "runs:float")
  bool deliver_to_root = true;                // options.deliver_to_root (false: "runs:nodeliver")
};

// Profiling the timed call only: with DSH_BENCH_PERF_CTL=PREFIX, a rank r
// for which the FIFOs PREFIX<r>.ctl and PREFIX<r>.ack exist switches its
//   perf record -D -1 --control=fifo:PREFIX<r>.ctl,PREFIX<r>.ack ...
// on around each compositing call (dsh's and IceT's, warm-up frames too) and
// off after it, so that the profile leaves out the renderer and the
// benchmark's own checks (docs/benchmarks.md says how to run it).
class perf_switch {
 public:
  explicit perf_switch(int rank) {
    const char* prefix = std::getenv("DSH_BENCH_PERF_CTL");
    if (prefix == nullptr) return;
    const std::string base = prefix + std::to_string(rank);
    if (!std::filesystem::exists(base + ".ctl") || !std::filesystem::exists(base + ".ack")) return;
    ctl_ = std::fopen((base + ".ctl").c_str(), "w");
    ack_ = ctl_ ? std::fopen((base + ".ack").c_str(), "r") : nullptr;
    if (ctl_ == nullptr || ack_ == nullptr) fail("rank " + std::to_string(rank) + ": cannot open " + base + ".ctl and .ack");
  }
  perf_switch(const perf_switch&) = delete;
  perf_switch& operator=(const perf_switch&) = delete;
  ~perf_switch() {
    if (ctl_) std::fclose(ctl_);
    if (ack_) std::fclose(ack_);
  }
  // perf answers each command with "ack" once it holds.
  void set(bool on) {
    if (ctl_ == nullptr) return;
    std::fputs(on ? "enable\n" : "disable\n", ctl_);
    std::fflush(ctl_);
    char reply[16];
    if (std::fgets(reply, sizeof reply, ack_) == nullptr) fail("perf closed its ack FIFO");
  }

 private:
  [[noreturn]] static void fail(const std::string& why) {
    std::fprintf(stderr, "dsh-bench-frames: DSH_BENCH_PERF_CTL: %s\n", why.c_str());
    MPI_Abort(MPI_COMM_WORLD, 2);
    std::abort();
  }
  std::FILE* ctl_ = nullptr;
  std::FILE* ack_ = nullptr;
};

// The order in which the blocks of a view run (a block: one configuration's
// warm-up and recorded frames): a Fisher-Yates shuffle driven by splitmix64
// of the view's number, the same on every rank, so drift over a run falls on
// every configuration alike and none always follows the same one (a frame
// right after direct send 32x32 paid 1.4-2.5 ms in its first collective,
// docs/benchmarks.md). Blocks rather than single frames interleaved: 57
// configurations taking turns frame by frame thrashed each other's caches
// (0.53 ms alone, 2.08 ms interleaved, with 16 ms outliers; TOOLCHAIN.md).
// Round r > 0 of a view (--rounds) is shuffled afresh; round 0's order is
// what it was before rounds existed.
std::vector<std::size_t> block_order(std::size_t units, int view, int round = 0) {
  std::vector<std::size_t> order(units);
  for (std::size_t i = 0; i < units; ++i) order[i] = i;
  std::uint64_t state = ((std::uint64_t(std::uint32_t(view)) << 32) ^ 0x5eedull) + std::uint64_t(round) * 0xd1b54a32d192ed03ull;
  auto next = [&state] {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  };
  for (std::size_t i = units; i > 1; --i) std::swap(order[i - 1], order[std::size_t(next() % i)]);
  return order;
}

// A gathered image as float RGBA, top-down rows, the whole screen (zeros
// outside its bounds).
std::vector<float> to_float_screen(const dsh::any_image& img, int width, int height) {
  std::vector<float> out(std::size_t(width) * std::size_t(height) * 4, 0.0f);
  img.visit([&](const auto& im) {
    const dsh::rect r = dsh::intersect(im.bounds(), dsh::rect{0, 0, width, height});
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        const dsh::rgba32f p = dsh::decode(im.at(x, y));
        float* q = &out[(std::size_t(y) * std::size_t(width) + std::size_t(x)) * 4];
        q[0] = p.r;
        q[1] = p.g;
        q[2] = p.b;
        q[3] = p.a;
      }
  });
  return out;
}

double max_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size() || a.empty()) return std::nan("");
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, double(std::fabs(a[i] - b[i])));
  return m;
}

// Active pixels (alpha > 0) of this view: summed and max over ranks, and of the
// composite (the union, from a bit mask OR-reduced to rank 0). Outside every
// timed region.
struct active_counts {
  double sum = 0, max = 0, composite = 0;
};

active_counts count_active(const dsh::image<dsh::rgba32f>& partial, int width, int height, MPI_Comm comm) {
  const std::size_t bits = std::size_t(width) * std::size_t(height);
  std::vector<unsigned char> mask((bits + 7) / 8, 0), all;
  double mine = 0;
  const dsh::rect r = dsh::intersect(partial.bounds(), dsh::rect{0, 0, width, height});
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x)
      if (partial.at(x, y).a > 0) {
        const std::size_t i = std::size_t(y) * std::size_t(width) + std::size_t(x);
        mask[i / 8] = static_cast<unsigned char>(mask[i / 8] | (1u << (i % 8)));
        mine += 1;
      }
  int me = 0;
  MPI_Comm_rank(comm, &me);
  if (me == 0) all.resize(mask.size());
  MPI_Reduce(mask.data(), me == 0 ? all.data() : nullptr, int(mask.size()), MPI_UNSIGNED_CHAR, MPI_BOR, 0, comm);
  active_counts c;
  MPI_Reduce(&mine, &c.sum, 1, MPI_DOUBLE, MPI_SUM, 0, comm);
  MPI_Reduce(&mine, &c.max, 1, MPI_DOUBLE, MPI_MAX, 0, comm);
  if (me == 0)
    for (unsigned char b : all) c.composite += double(std::popcount(static_cast<unsigned int>(b)));
  return c;
}

// Figures the compositor's statistics may carry (frame_stats::to_json):
// "seconds":{"metadata","planning"}, "metadata_bytes", "bytes_copied" (each
// {max,mean}) and "plan_reused" (a count). Read from the JSON so that this
// program builds and runs whether or not the library has them yet; NaN
// (empty in analyze.py's tables) when absent.
struct optional_stats {
  double metadata_s = std::nan(""), planning_s = std::nan(""), metadata_bytes_max = std::nan(""),
         metadata_bytes_mean = std::nan(""), bytes_copied_max = std::nan(""), bytes_copied_mean = std::nan(""),
         plan_reused = std::nan(""), compute_root = std::nan(""), compute_busiest_other = std::nan(""),
         compute_mean = std::nan("");
};

optional_stats read_optional_stats(const dsh::mpi::frame_stats& s) {
  optional_stats o;
  const nlohmann::json j = nlohmann::json::parse(s.to_json());
  auto field = [](const nlohmann::json& parent, const char* key, const char* part, double& out) {
    const auto it = parent.find(key);
    if (it == parent.end()) return;
    if (part && it->is_object() && it->contains(part) && (*it)[part].is_number()) out = (*it)[part].get<double>();
    if (!part && it->is_number()) out = it->get<double>();
  };
  if (const auto sec = j.find("seconds"); sec != j.end() && sec->is_object()) {
    field(*sec, "metadata", "max", o.metadata_s);
    field(*sec, "planning", "max", o.planning_s);
    field(*sec, "compute", "root", o.compute_root);
    field(*sec, "compute", "busiest_other", o.compute_busiest_other);
    field(*sec, "compute", "mean", o.compute_mean);
  }
  field(j, "metadata_bytes", "max", o.metadata_bytes_max);
  field(j, "metadata_bytes", "mean", o.metadata_bytes_mean);
  field(j, "bytes_copied", "max", o.bytes_copied_max);
  field(j, "bytes_copied", "mean", o.bytes_copied_mean);
  field(j, "plan_reused", nullptr, o.plan_reused);
  return o;
}

struct row_writer {
  std::FILE* f = nullptr;
  void header() {
    std::fprintf(f, "library,ranks,grid,view,rep,config,method,tiles_requested,tiles,wire,encoding,early_termination,"
                    "render_s,plan_s,exchange_s,gather_s,composite_s,total_s,bytes_sent_max,bytes_sent_mean,pixels_sent_max,"
                    "pixels_sent_mean,pixels_received_max,messages_max,stages,result,final_format,width,height,"
                    "active_sum,active_max,active_composite,diff_vs_dsh,metadata_s,planning_s,metadata_bytes_max,"
                    "metadata_bytes_mean,bytes_copied_max,bytes_copied_mean,plan_reused,input_format,compute_root_s,"
                    "compute_busiest_other_s,compute_mean_s,layout_changed\n");
  }
};

// Alpha, beta and gamma for the floor (analyze.py): a ping-pong between ranks
// 0 and 1 and a timing of the rgba32f over kernel on rank 0, each the minimum
// over many single repetitions, so that a rank descheduled by other load on
// the machine does not count (dsh::mpi::calibrate_cost_model averages).
// Broadcast from rank 0; MPI_Wtime, so simulated time under SimGrid.
std::array<double, 3> calibrate_floor(MPI_Comm comm) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  std::array<double, 3> m{0, 0, 0};
  if (n >= 2 && me < 2) {
    auto round_trip = [&](std::vector<char>& buf) {
      const int bytes = int(buf.size()), tag = 5901;
      const double start = MPI_Wtime();
      if (me == 0) {
        MPI_Send(buf.data(), bytes, MPI_BYTE, 1, tag, comm);
        MPI_Recv(buf.data(), bytes, MPI_BYTE, 1, tag, comm, MPI_STATUS_IGNORE);
      } else {
        MPI_Recv(buf.data(), bytes, MPI_BYTE, 0, tag, comm, MPI_STATUS_IGNORE);
        MPI_Send(buf.data(), bytes, MPI_BYTE, 0, tag, comm);
      }
      return MPI_Wtime() - start;
    };
    std::vector<char> small(8), big(std::size_t(1) << 20);
    double best_small = 1e300, best_big = 1e300;
    for (int i = 0; i < 200; ++i) best_small = std::min(best_small, round_trip(small));
    for (int i = 0; i < 20; ++i) best_big = std::min(best_big, round_trip(big));
    m[0] = best_small / 2;
    m[1] = std::max(0.0, (best_big / 2 - m[0]) / double(big.size()));
  }
  if (me == 0) {
    std::vector<dsh::rgba32f> back(65536, dsh::rgba32f{0.1f, 0.1f, 0.1f, 0.5f});
    const std::vector<dsh::rgba32f> front(65536, dsh::rgba32f{0.2f, 0.1f, 0.0f, 0.4f});
    double best = 1e300;
    for (int rep = 0; rep < 20; ++rep) {
      std::fill(back.begin(), back.end(), dsh::rgba32f{0.1f, 0.1f, 0.1f, 0.5f});
      const double start = MPI_Wtime();
      dsh::over_into_back<dsh::rgba32f, dsh::rgba32f>(front, back);
      best = std::min(best, MPI_Wtime() - start);
    }
    m[2] = best / double(back.size());
  }
  MPI_Bcast(m.data(), 3, MPI_DOUBLE, 0, comm);
  return m;
}

#ifdef DSH_WITH_ICET
struct icet_config {
  std::string name;
  IceTEnum strategy;
  IceTEnum color;
  // ubyte from the float partial inside the timer (as dsh's rgba8 results
  // from float partials are), rather than from a buffer rounded before it.
  bool convert_in_timer = false;
  [[nodiscard]] std::string wire() const {
    return color == ICET_IMAGE_COLOR_RGBA_FLOAT ? "float" : convert_in_timer ? "ubyte-from-float" : "ubyte";
  }
};

// A whole-screen buffer for IceT (which takes the full tile, rows bottom-up),
// zero-filled lazily: an anonymous mapping gets zero pages that cost no
// memory until written, and only the rank's rect is written and read (IceT is
// given that rect as its valid-pixels viewport). At 1024 simulated ranks in
// one process a touched 512x512 float screen per rank would be 4 GiB.
template <class T>
class lazy_screen {
 public:
  lazy_screen() = default;
  lazy_screen(const lazy_screen&) = delete;
  lazy_screen& operator=(const lazy_screen&) = delete;
  ~lazy_screen() { release(); }
  // Zeroes what the previous frame wrote and returns the buffer.
  T* reset(std::size_t count, std::size_t dirty_begin, std::size_t dirty_end) {
    if (count != count_) {
      release();
      void* p = mmap(nullptr, count * sizeof(T), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p == MAP_FAILED) throw dsh::error(-1, "IceT buffer", std::to_string(count), "out of memory");
      data_ = static_cast<T*>(p);
      count_ = count;
    } else if (dirty_end > dirty_begin) {
      std::fill(data_ + dirty_begin, data_ + dirty_end, T(0));
    }
    return data_;
  }
  [[nodiscard]] T* data() const noexcept { return data_; }

 private:
  void release() noexcept {
    if (data_) munmap(data_, count_ * sizeof(T));
    data_ = nullptr;
    count_ = 0;
  }
  T* data_ = nullptr;
  std::size_t count_ = 0;
};
#endif

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  perf_switch perf(me);  // DSH_BENCH_PERF_CTL: perf record on around the timed calls only
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  std::string volume_path, scene_path, configs_text, csv_path, grids_text = "all", save_dir, calibrate_path;
  std::string icet_strategies = "bswap,radixk,radixkr,tree,automatic", icet_colors = "float,ubyte,ubyte-from-float";
  int views = 24, reps = 1, rounds = 1, first_view = 0, warmup = 1, collective_gather_from = dsh::mpi::collective_gather_ranks;
  double early = 2.0;
  bool with_icet = false, duplicate = true, pairs = false;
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
    else if (a == "--first-view") first_view = std::stoi(next());  // views first..first+views-1: a long run in parts
    else if (a == "--reps") reps = std::stoi(next());
    else if (a == "--rounds") rounds = std::stoi(next());
    else if (a == "--warmup") warmup = std::stoi(next());
    else if (a == "--early-termination") early = std::stod(next());
    else if (a == "--save-view0") save_dir = next();
    else if (a == "--icet") with_icet = true;
    else if (a == "--icet-strategies") icet_strategies = next();
    else if (a == "--icet-colors") icet_colors = next();
    else if (a == "--calibrate") calibrate_path = next();
    else if (a == "--collective-gather-from") collective_gather_from = std::stoi(next());
    else if (a == "--no-dup") duplicate = false;  // SimGrid: MPI_Comm_dup costs ~38 s of real time at 1024 ranks
    // Configurations 2i and 2i + 1 (in --configs order) share a block, taking
    // turns frame by frame: for an A/B of two settings (e.g. runs and
    // runs:unchecked) whose difference is smaller than the host's drift from
    // block to block; two compositors' buffers do not thrash the caches as 57 did.
    else if (a == "--pairs") pairs = true;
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
    if (pairs && split(configs_text, ';').size() % 2 != 0)
      throw dsh::error(-1, "--pairs", configs_text, "needs an even number of configurations (2i and 2i + 1 alternate)");
    if (rounds < 1 || reps < 1)
      throw dsh::error(-1, rounds < 1 ? "--rounds" : "--reps", std::to_string(rounds < 1 ? rounds : reps), "must be at least 1");
    const scene sc = read_scene(scene_path);
    const volume_info info = read_info(volume_path);
    volume_geometry g;
    g.n = {info.shape[2], info.shape[1], info.shape[0]};
    const spacing3 sp = sc.spacing ? *sc.spacing : spacing3{};
    g.s = {sp.x, sp.y, sp.z};

    std::vector<config> configs;
    for (const std::string& c : split(configs_text, ';')) {
      const auto f = split(c, ',');
      if (f.size() < 4 || f.size() > 7)
        throw dsh::error(-1, "--configs", c,
                         "expected method,tiles,wire,runs|raw[,gather|distributed[,final format[,input format]]]");
      // "runs:unchecked": options.check_pixels = false (to measure what the check costs);
      // "runs:float": options.native_rgba8 = false (the float working buffer with the rgba8 wire);
      // "runs:nodeliver": options.deliver_to_root = false (tiles reach the root by the gather alone).
      const auto flags = split(f[3], ':');
      const std::string& encoding = flags.at(0);
      bool unchecked = false, float_path = false, no_delivery = false;
      for (std::size_t k = 1; k < flags.size(); ++k) {
        if (flags[k] == "unchecked") unchecked = true;
        else if (flags[k] == "float") float_path = true;
        else if (flags[k] == "nodeliver") no_delivery = true;
        else throw dsh::error(-1, "--configs", c, "an encoding may end in :unchecked, :float and :nodeliver only");
      }
      if (encoding != "runs" && encoding != "raw")
        throw dsh::error(-1, "--configs", c,
                         "encoding must be runs or raw (either may end in :unchecked, :float or :nodeliver)");
      if (f.size() >= 5 && f[4] != "gather" && f[4] != "distributed")
        throw dsh::error(-1, "--configs", c, "result must be gather or distributed");
      std::string tiles = f[1], tightness;
      if (const auto colon = tiles.find(':'); colon != std::string::npos) {
        tightness = tiles.substr(colon);
        tiles.resize(colon);
        if (tightness != ":tight" && tightness != ":loose")
          throw dsh::error(-1, "--configs", c, "tiles may end in :tight or :loose only");
      }
      configs.push_back({c, dsh::find_strategy(f[0], "--configs"), tiles, tightness, dsh::parse_format(f[2], "--configs"),
                         encoding == "runs", f.size() == 4 || f[4] == "gather",
                         f.size() >= 6 ? dsh::parse_format(f[5], "--configs") : dsh::format::rgba32f,
                         f.size() == 7 ? dsh::parse_format(f[6], "--configs") : dsh::format::rgba32f, !unchecked,
                         !float_path, !no_delivery});
      if (configs.back().input == dsh::format::rgba16f)
        throw dsh::error(-1, "--configs", c, "the input format is rgba32f or rgba8");
    }
    std::vector<std::unique_ptr<dsh::mpi::compositor>> comps;
    std::vector<dsh::mpi::frame> frames(configs.size());  // reused: as a renderer compositing frame after frame
    dsh::mpi::frame reference_frame;
    for (const config& c : configs) {
      dsh::mpi::options o;
      o.method = c.method;
      o.wire = c.wire;
      o.encoding = c.runs ? dsh::encoding::active_runs : dsh::encoding::raw;
      o.result = c.gather ? dsh::mpi::result::gather(0) : dsh::mpi::result::distributed();
      o.final_format = c.final_format;
      o.validate = false;
      o.check_pixels = c.check_pixels;
      o.native_rgba8 = c.native_rgba8;
      o.deliver_to_root = c.deliver_to_root;
      o.width = sc.width;
      o.height = sc.height;
      o.duplicate_communicator = duplicate;
      o.collective_gather_from = collective_gather_from;
      if (!c.tightness.empty()) o.tight_tiles = c.tightness == ":tight";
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
      const auto real0 = std::chrono::steady_clock::now();
      icet_comm = icetCreateMPICommunicator(MPI_COMM_WORLD);
      icet_context = icetCreateContext(icet_comm);
      if (trace && me == 0)
        std::fprintf(stderr, "trace: IceT context created in %.2f s real\n",
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - real0).count());
      icetResetTiles();
      icetAddTile(0, 0, sc.width, sc.height, 0);
      icetStrategy(ICET_STRATEGY_SEQUENTIAL);
      icetCompositeMode(ICET_COMPOSITE_MODE_BLEND);
      icetSetDepthFormat(ICET_IMAGE_DEPTH_NONE);
      icetEnable(ICET_ORDERED_COMPOSITE);
      icetDisable(ICET_INTERLACE_IMAGES);
      for (const std::string& color : split(icet_colors, ',')) {
        if (color != "float" && color != "ubyte" && color != "ubyte-from-float")
          throw dsh::error(-1, "--icet-colors", color, "expected float, ubyte or ubyte-from-float");
        const IceTEnum c = color == "float" ? ICET_IMAGE_COLOR_RGBA_FLOAT : ICET_IMAGE_COLOR_RGBA_UBYTE;
        for (const std::string& st : split(icet_strategies, ',')) {
          IceTEnum e = ICET_SINGLE_IMAGE_STRATEGY_AUTOMATIC;
          if (st == "bswap") e = ICET_SINGLE_IMAGE_STRATEGY_BSWAP;
          else if (st == "radixk") e = ICET_SINGLE_IMAGE_STRATEGY_RADIXK;
          else if (st == "radixkr") e = ICET_SINGLE_IMAGE_STRATEGY_RADIXKR;
          else if (st == "tree") e = ICET_SINGLE_IMAGE_STRATEGY_TREE;
          else if (st != "automatic")
            throw dsh::error(-1, "--icet-strategies", st, "expected bswap, radixk, radixkr, tree or automatic");
          icet_configs.push_back({"icet-" + st, e, c, color == "ubyte-from-float"});
        }
      }
    }
    lazy_screen<float> icet_float;
    lazy_screen<unsigned char> icet_ubyte, icet_ubyte_timed;
    std::size_t dirty_begin = 0, dirty_end = 0;  // the rows of the screen the last view wrote, in floats
#endif
    const bool needs_rgba8_input =
        std::any_of(configs.begin(), configs.end(), [](const config& c) { return c.input == dsh::format::rgba8; });
    dsh::image<dsh::rgba8> partial8;
#ifdef DSH_WITH_ICET
    const std::size_t icet_units = icet_configs.size();
#else
    const std::size_t icet_units = 0;
#endif
    if (!calibrate_path.empty()) {  // the floor's alpha and beta (real MPI) and gamma (analyze.py)
      const std::array<double, 3> m = calibrate_floor(MPI_COMM_WORLD);
      if (me == 0) {
        std::ofstream cal(calibrate_path);
        char buf[256];
        std::snprintf(buf, sizeof buf, "{\"latency_s\": %.6g, \"seconds_per_byte\": %.6g, \"seconds_per_pixel\": %.6g}\n",
                      m[0], m[1], m[2]);
        cal << buf;
      }
    }
    // The first gathered config with an rgba32f result: the image every
    // other gathered image (IceT's too) is compared with.
    std::size_t reference = configs.size();
    for (std::size_t c = 0; c < configs.size(); ++c)
      if (configs[c].gather && configs[c].final_format == dsh::format::rgba32f) {
        reference = c;
        break;
      }
    std::vector<double> worst_diff(configs.size(), 0.0);
    std::vector<std::pair<std::string, double>> icet_worst;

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

    if (trace && me == 0) std::fprintf(stderr, "trace: set up; rendering\n");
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
      for (int v = first_view; v < first_view + views; ++v) {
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
        const active_counts active = count_active(partial, sc.width, sc.height, MPI_COMM_WORLD);
        // What a GL readback gives: the same partial rounded to rgba8 before
        // any timer (IceT's ubyte input is made the same way, below).
        if (needs_rgba8_input) {
          partial8.reshape(partial.bounds());
          for (int y = partial.bounds().y0; y < partial.bounds().y1; ++y)
            dsh::convert<dsh::rgba8, dsh::rgba32f>(partial.const_view().row(y, partial.bounds().x0, partial.bounds().x1),
                                                   partial8.view().row(y, partial.bounds().x0, partial.bounds().x1));
        }
#ifdef DSH_WITH_ICET
        std::vector<IceTInt> front_to_back;
        IceTInt valid_viewport[4] = {0, 0, 0, 0};  // x, y (from the bottom), width, height
        if (with_icet) {  // IceT wants the whole tile, rows bottom-up: the rank's rect is written, the rest stays zero
          const std::size_t screen = std::size_t(sc.width) * std::size_t(sc.height) * 4;
          float* full = icet_float.reset(screen, dirty_begin, dirty_end);
          unsigned char* bytes = icet_ubyte.reset(screen, dirty_begin, dirty_end);
          icet_ubyte_timed.reset(screen, dirty_begin, dirty_end);  // written inside the timer
          const dsh::rect r = dsh::intersect(partial.bounds(), dsh::rect{0, 0, sc.width, sc.height});
          dirty_begin = dirty_end = 0;
          if (!r.empty()) {
            dirty_begin = std::size_t(sc.height - r.y1) * std::size_t(sc.width) * 4;
            dirty_end = std::size_t(sc.height - r.y0) * std::size_t(sc.width) * 4;
            valid_viewport[0] = r.x0;
            valid_viewport[1] = sc.height - r.y1;
            valid_viewport[2] = r.width();
            valid_viewport[3] = r.height();
          }
          for (int y = r.y0; y < r.y1; ++y)
            for (int x = r.x0; x < r.x1; ++x) {
              const dsh::rgba32f p = partial.at(x, y);
              const std::size_t i = (std::size_t(sc.height - 1 - y) * std::size_t(sc.width) + std::size_t(x)) * 4;
              full[i] = p.r;
              full[i + 1] = p.g;
              full[i + 2] = p.b;
              full[i + 3] = p.a;
              for (std::size_t k = 0; k < 4; ++k) bytes[i + k] = dsh::pixel_traits<dsh::rgba8>::encode(full[i + k]);
            }
          front_to_back.resize(std::size_t(n));
          for (int q = 0; q < n; ++q) front_to_back[std::size_t(bl.order[std::size_t(q)])] = q;
        }
#endif
        // The reference image of this view's correctness check, composited
        // before the blocks and not recorded.
        std::vector<float> ref;
        if (reference < configs.size()) {
          MPI_Barrier(MPI_COMM_WORLD);
          comps[reference]->composite_into(partial, position, reference_frame);
          if (me == 0) ref = to_float_screen(reference_frame.final_image, sc.width, sc.height);
        }
        // One dsh frame of config c; its row is written at once (its image is
        // compared with the reference, outside the timer).
        // A first warm-up frame after another view (not the reference
        // configuration's, which composited this view just before) is a frame
        // whose layout changed: the compositor plans and compiles afresh. Its
        // row says so (layout_changed = 1; analyze.py keeps it apart), so the
        // tables show a moving camera's frame beside a steady one.
        int round = 0;  // of this view's blocks (--rounds)
        // A recorded frame's rep in its row: counted on across rounds (warm-ups keep theirs).
        auto row_rep = [&](int rep) { return rep < 0 ? rep : rep + round * reps; };
        auto dsh_frame = [&](std::size_t c, int rep) {
          const bool changed = rep == -warmup && round == 0 && v > first_view && c != reference;
          const bool record = rep >= 0 || changed;
          MPI_Barrier(MPI_COMM_WORLD);
          dsh::mpi::frame& f = frames[c];
          const auto real1 = std::chrono::steady_clock::now();
          perf.set(true);
          if (configs[c].input == dsh::format::rgba8)
            comps[c]->composite_into(partial8, position, f);
          else
            comps[c]->composite_into(partial, position, f);
          perf.set(false);
          if (trace && me == 0)
            std::fprintf(stderr, "trace: %s composited in %.2f s real\n", configs[c].text.c_str(),
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - real1).count());
          const auto& s = f.stats;
          if (me == 0 && record) {
            const optional_stats extra = read_optional_stats(s);
            double diff = std::nan("");
            if (configs[c].gather && !ref.empty()) {
              // The reference configuration too (its difference is 0): every
              // recorded frame, dsh's and IceT's, is followed by the same
              // comparison on rank 0, which leaves its caches alike. Skipped
              // for the reference alone, it gave that configuration frames
              // with warm caches: 0.31 ms against 0.59 for the same options
              // in another configuration (real n = 2, dsh-rf 8x8 rgba32f).
              diff = max_abs_difference(to_float_screen(f.final_image, sc.width, sc.height), ref);
              worst_diff[c] = std::max(worst_diff[c], diff);
            }
            std::fprintf(out.f, "dsh,%d,%s,%d,%d,%zu,%s,%s,%dx%d,%s,%s,%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.0f,%.1f,%.0f,%.1f,%.0f,%.0f,%d,%s,"
                         "%s,%d,%d,%.0f,%.0f,%.0f,%.3g,%.9g,%.9g,%.0f,%.1f,%.0f,%.1f,%.0f,%s,%.9g,%.9g,%.9g,%d\n",
                         n, grid_text.c_str(), v, row_rep(rep), c,
                         std::string(configs[c].method.name).c_str(),
                         (configs[c].tiles + configs[c].tightness).c_str(), s.tile_columns, s.tile_rows, std::string(dsh::to_string(configs[c].wire)).c_str(),
                         configs[c].runs ? "runs" : "raw", early_text.c_str(), render_s, s.plan.max, s.exchange.max,
                         s.gather.max, s.composite.max, s.total.max, s.bytes_sent.max, s.bytes_sent.mean, s.pixels_sent.max,
                         s.pixels_sent.mean, s.pixels_received.max, std::max(s.messages_sent.max, s.messages_received.max),
                         s.stages, configs[c].gather ? "gather" : "distributed",
                         configs[c].gather ? std::string(dsh::to_string(configs[c].final_format)).c_str() : "-", sc.width,
                         sc.height, active.sum, active.max, active.composite, diff, extra.metadata_s, extra.planning_s,
                         extra.metadata_bytes_max, extra.metadata_bytes_mean, extra.bytes_copied_max,
                         extra.bytes_copied_mean, extra.plan_reused, std::string(dsh::to_string(configs[c].input)).c_str(),
                         extra.compute_root, extra.compute_busiest_other, extra.compute_mean, changed ? 1 : 0);
            if (!save_dir.empty() && v == 0 && row_rep(rep) == 0 && gi == 0 && configs[c].gather) {
              std::string name = configs[c].text;
              std::replace(name.begin(), name.end(), ',', '_');
              std::ofstream img(save_dir + "/" + name + ".f32", std::ios::binary);
              const std::vector<float> rgba = to_float_screen(f.final_image, sc.width, sc.height);
              img.write(reinterpret_cast<const char*>(rgba.data()), std::streamsize(rgba.size() * sizeof(float)));
            }
          }
        };
#ifdef DSH_WITH_ICET
        auto icet_frame = [&](const icet_config& ic, int rep) {
          const bool record = rep >= 0;
          icetSetColorFormat(ic.color);
          icetSingleImageStrategy(ic.strategy);
          icetCompositeOrder(front_to_back.data());
          const IceTFloat background[4] = {0, 0, 0, 0};
          const IceTDouble identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
          // the same partial, in float or rounded to 8 bits (before the timer, or inside it)
          const void* buffer = ic.color == ICET_IMAGE_COLOR_RGBA_FLOAT ? static_cast<const void*>(icet_float.data())
                               : ic.convert_in_timer                   ? static_cast<const void*>(icet_ubyte_timed.data())
                                                                       : static_cast<const void*>(icet_ubyte.data());
          MPI_Barrier(MPI_COMM_WORLD);
          const auto real1 = std::chrono::steady_clock::now();
          perf.set(true);
          const double c0 = MPI_Wtime();
          if (ic.convert_in_timer) {  // the float partial's rect into IceT's bottom-up ubyte tile, with dsh's SSE2 encode
            const dsh::rect r = dsh::intersect(partial.bounds(), dsh::rect{0, 0, sc.width, sc.height});
            auto* tile = reinterpret_cast<dsh::rgba8*>(icet_ubyte_timed.data());
            for (int y = r.y0; y < r.y1; ++y)
              dsh::convert<dsh::rgba8, dsh::rgba32f>(
                  partial.const_view().row(y, r.x0, r.x1),
                  std::span<dsh::rgba8>(tile + std::size_t(sc.height - 1 - y) * std::size_t(sc.width) + std::size_t(r.x0),
                                        std::size_t(r.width())));
          }
          IceTImage image = icetCompositeImage(buffer, nullptr, valid_viewport, identity, identity, background);
          double seconds = MPI_Wtime() - c0;
          perf.set(false);
          if (trace && me == 0)
            std::fprintf(stderr, "trace: %s %s composited in %.2f s real\n", ic.name.c_str(), ic.wire().c_str(),
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - real1).count());
          IceTInt sent = 0;
          icetGetIntegerv(ICET_BYTES_SENT, &sent);
          const double icet_compute = icet_pixel_seconds();  // icet_timers.hpp
          double compute_max_other = 0, compute_sum = 0, compute_root = me == 0 ? icet_compute : 0.0;
          const double compute_other = me == 0 ? 0.0 : icet_compute;
          MPI_Allreduce(&compute_other, &compute_max_other, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
          MPI_Allreduce(&icet_compute, &compute_sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
          MPI_Allreduce(MPI_IN_PLACE, &compute_root, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
          double bytes_sent = double(sent), bytes_max = 0, bytes_sum = 0;
          MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
          MPI_Allreduce(&bytes_sent, &bytes_max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
          MPI_Allreduce(&bytes_sent, &bytes_sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
          const std::string wire = ic.wire();
          if (me == 0 && record) {
            const IceTSizeType w = icetImageGetWidth(image), h = icetImageGetHeight(image);
            std::vector<float> bottom_up(std::size_t(w) * std::size_t(h) * 4), rgba(bottom_up.size());
            if (ic.color == ICET_IMAGE_COLOR_RGBA_FLOAT) {
              icetImageCopyColorf(image, bottom_up.data(), ICET_IMAGE_COLOR_RGBA_FLOAT);
            } else {
              std::vector<IceTUByte> u(bottom_up.size());
              icetImageCopyColorub(image, u.data(), ICET_IMAGE_COLOR_RGBA_UBYTE);
              for (std::size_t i = 0; i < u.size(); ++i) bottom_up[i] = float(u[i]) / 255.0f;
            }
            for (IceTSizeType y = 0; y < h; ++y)  // back to top-down rows
              std::copy_n(&bottom_up[std::size_t(h - 1 - y) * std::size_t(w) * 4], std::size_t(w) * 4,
                          &rgba[std::size_t(y) * std::size_t(w) * 4]);
            const double diff = max_abs_difference(rgba, ref);
            auto worst = std::find_if(icet_worst.begin(), icet_worst.end(),
                                      [&](const auto& entry) { return entry.first == ic.name + " " + wire; });
            if (worst == icet_worst.end()) worst = icet_worst.insert(icet_worst.end(), {ic.name + " " + wire, 0.0});
            if (!std::isnan(diff)) worst->second = std::max(worst->second, diff);
            std::fprintf(out.f, "icet,%d,%s,%d,%d,-1,%s,-,1x1,%s,active-pixels,%s,%.9g,0,%.9g,0,%.9g,%.9g,%.0f,%.1f,0,0,0,0,0,gather,"
                         "%s,%d,%d,%.0f,%.0f,%.0f,%.3g,nan,nan,nan,nan,nan,nan,nan,%s,%.9g,%.9g,%.9g,0\n", n, grid_text.c_str(), v,
                         row_rep(rep), ic.name.c_str(), wire.c_str(),
                         early_text.c_str(), render_s, seconds, seconds, seconds, bytes_max, bytes_sum / n,
                         ic.color == ICET_IMAGE_COLOR_RGBA_FLOAT ? "rgba32f" : "rgba8", sc.width, sc.height, active.sum,
                         active.max, active.composite, diff, ic.color == ICET_IMAGE_COLOR_RGBA_UBYTE && !ic.convert_in_timer ? "rgba8" : "rgba32f",
                         compute_root, compute_max_other, compute_sum / n);
            if (!save_dir.empty() && v == 0 && row_rep(rep) == 0 && gi == 0) {
              std::ofstream img(save_dir + "/" + ic.name + "_" + wire + ".f32", std::ios::binary);
              img.write(reinterpret_cast<const char*>(rgba.data()), std::streamsize(rgba.size() * sizeof(float)));
            }
          }
        };
#endif
        // The blocks: every configuration, dsh's and IceT's, in an order
        // shuffled per view (the same on every rank), composites W unrecorded
        // warm-up frames and then its recorded frames back to back.
        const std::size_t dsh_units = pairs ? configs.size() / 2 : configs.size();
        const std::size_t units = dsh_units + icet_units;
        for (round = 0; round < rounds; ++round)
          for (const std::size_t u : block_order(units, v, round)) {
            for (int rep = -warmup; rep < reps; ++rep) {
              if (u < dsh_units && pairs) {
                dsh_frame(2 * u, rep);
                dsh_frame(2 * u + 1, rep);
              } else if (u < dsh_units) {
                dsh_frame(u, rep);
              } else {
#ifdef DSH_WITH_ICET
                icet_frame(icet_configs[u - dsh_units], rep);
#endif
              }
            }
          }
      }
    }
    if (me == 0) {
      std::fclose(out.f);
      if (reference < configs.size()) {  // the correctness check, in the run's output
        std::printf("check: max abs difference from %s's gathered image, over every frame:", configs[reference].text.c_str());
        for (std::size_t c = 0; c < configs.size(); ++c)
          if (configs[c].gather && c != reference) std::printf(" %s %.3g;", configs[c].text.c_str(), worst_diff[c]);
        for (const auto& [name, d] : icet_worst) std::printf(" %s %.3g;", name.c_str(), d);
        std::printf("\n");
      }
    }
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
