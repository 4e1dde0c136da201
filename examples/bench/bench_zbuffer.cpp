// dsh-bench-zbuffer — depth compositing of opaque isosurfaces: dsh's
// z-buffer compositor (dsh/mpi/zbuffer_compositor.hpp) with every method,
// and (built with -DDSH_WITH_ICET, target dsh-bench-zbuffer-icet) IceT's
// z-buffer mode with its strategies, on the identical partial images, as
// ratios from the same run.
//
//   mpiexec -n N dsh-bench-zbuffer-icet --volume CT.npy --scene scene.json --iso 300
//        [--decompose grid|interleaved] [--slabs K] [--views 4] [--frames 4] [--warmup 1] [--rounds 2]
//        [--methods dsh-rf:4x4,dsh-sf:4x4,bswap,radixk,direct,tree] [--icet-strategies bswap,radixk,tree,automatic]
//        (a method may end in /deliver or /nodeliver: its deliver_to_root, e.g. dsh-rf:4x4/nodeliver)
//        [--formats float,ubyte,ubyte24] [--only "NAME FORMAT"] [--no-compare] [--deliver|--no-deliver] [--csv out.csv]
//        [--label TEXT]   (printed after n, e.g. "SimGrid, modern platform: simulated time"; without it
//                          n > 2 is labelled as contended real MPI on a 2-core machine)
//
// --only keeps the configurations whose "name format" contains the text
// (for profiling one, e.g. perf record on each rank with many --frames);
// --no-compare skips reading back and comparing the images (which a
// profile would otherwise be full of); --deliver turns dsh's
// deliver_to_root on (zbuffer_options' default: off), --no-deliver off.
//
// Partials: every rank renders its blocks' first hits with dsh-render's ray
// caster (raycast.hpp, the same shading and depth), merged by depth on the
// rank; "float" composites them as dsh::rgbz32f (16 bytes a pixel) against
// IceT's RGBA float colour with float depth (20), "ubyte" as dsh::rgb8z32f
// (8) against IceT's RGBA ubyte with float depth (8), "ubyte24" as
// rgb8z32f with 24-bit fixed depth on the wire (zbuffer_compositor<rgb8z32f,
// rgb8z24>, 6 bytes; dsh only: IceT's depth is float, so its ratio is
// against IceT's ubyte configurations when they ran), with the largest
// colour and depth differences from ubyte's image printed; the 8-bit colour is
// rounded before any timer, for both (what a GL readback gives). Both
// gather the image, colour and depth, to rank 0 (IceT's one tile, displayed
// by rank 0; ICET_COMPOSITE_ONE_BUFFER off), and both count the gather's
// bytes in a rank's bytes sent.
//
// Protocol (per view): each round shuffles the configurations (the same
// order on every rank, a new order every round) and runs each as a block:
// --warmup unrecorded frames, then --frames recorded frames back to back.
// A frame's time is the most any rank spent in the call (after a barrier).
// Every recorded gathered image is compared with the first dsh
// configuration's of the same view (colour and depth; IceT's too).
// Prints, per format, each configuration's median and the ratio of IceT's
// best median to dsh's best (the goal: >= 1.5), and where the time
// goes: compute (a rank's seconds not blocked in MPI; the most of any rank,
// the root's, the mean; IceT's is the sum of its own timers of the phases
// that work on pixels, as dsh-bench-frames reports it) and, for dsh, the
// phases of the slowest rank: before the exchange (the pixel check, the
// records, planning, the working buffer), within it the records' exchange,
// the exchange, the gather, and the whole (the call less its statistics'
// reduction).
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#ifdef DSH_WITH_ICET
#include <IceT.h>
#include <IceTMPI.h>

#include "icet_timers.hpp"
#endif

#include "../04-volume-render/raycast.hpp"
#include "../04-volume-render/scene.hpp"
#include "../04-volume-render/volume_io.hpp"
#include "dsh/mpi/zbuffer_compositor.hpp"
#include "split.hpp"

namespace {

using namespace dsh_render;
using dsh_bench::split;

struct config {
  std::string name, format;  // format: float, ubyte or ubyte24
  bool icet = false;
  dsh::strategy method{};
  bool deliver = true;  // dsh: zbuffer_options::deliver_to_root
  dsh::mpi::tiles_spec tiles{1, 1};
#ifdef DSH_WITH_ICET
  IceTEnum strategy = 0;
#endif
};

// The partial's 8-bit colour, rounded to nearest (a GL readback).
dsh::image<dsh::rgb8z32f> to_rgb8(const dsh::image<dsh::rgbz32f>& p) {
  dsh::image<dsh::rgb8z32f> out(p.bounds());
  auto byte = [](float c) { return std::uint8_t(std::nearbyint(std::clamp(c, 0.0f, 1.0f) * 255.0f)); };
  for (std::size_t i = 0; i < p.pixels().size(); ++i) {
    const dsh::rgbz32f& q = p.pixels()[i];
    out.pixels()[i] = {byte(q.r), byte(q.g), byte(q.b), 0, q.z};
  }
  return out;
}

// Colour as four floats and depth, top-down rows, for comparing images.
struct flat_image {
  std::vector<float> rgb, z;
};
template <class P>
flat_image flatten(const dsh::image<P>& img) {
  flat_image f;
  for (const P& p : img.pixels()) {
    f.rgb.insert(f.rgb.end(), {float(dsh::depth_traits<P>::decode(p.r)), float(dsh::depth_traits<P>::decode(p.g)),
                               float(dsh::depth_traits<P>::decode(p.b))});
    f.z.push_back(p.z);
  }
  return f;
}
double max_difference(const flat_image& a, const flat_image& b) {
  if (a.rgb.size() != b.rgb.size() || a.z.size() != b.z.size()) return INFINITY;
  double d = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) d = std::max(d, double(std::abs(a.rgb[i] - b.rgb[i])));
  for (std::size_t i = 0; i < a.z.size(); ++i) d = std::max(d, double(std::abs(a.z[i] - b.z[i])));
  return d;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

int run(int argc, char** argv, int me, int n) {
  std::string volume, scene_path, decompose = "grid", methods = "dsh-rf:4x4,dsh-sf:4x4,bswap,radixk,direct,tree",
                                  icet_strategies = "bswap,radixk,tree,automatic", formats = "float,ubyte", csv, only,
                                  label;
  double iso = NAN;
  int views = 4, frames = 4, warmup = 1, rounds = 2, slabs = 2;
  bool compare = true, deliver = dsh::mpi::zbuffer_options{}.deliver_to_root;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw dsh::error(-1, a, "", "needs a value");
      return argv[++i];
    };
    if (a == "--volume") volume = next();
    else if (a == "--scene") scene_path = next();
    else if (a == "--iso") iso = std::stod(next());
    else if (a == "--decompose") decompose = next();
    else if (a == "--slabs") slabs = std::stoi(next());
    else if (a == "--views") views = std::stoi(next());
    else if (a == "--frames") frames = std::stoi(next());
    else if (a == "--warmup") warmup = std::stoi(next());
    else if (a == "--rounds") rounds = std::stoi(next());
    else if (a == "--methods") methods = next();
    else if (a == "--icet-strategies") icet_strategies = next();
    else if (a == "--formats") formats = next();
    else if (a == "--csv") csv = next();
    else if (a == "--only") only = next();
    else if (a == "--no-compare") compare = false;
    else if (a == "--no-deliver") deliver = false;
    else if (a == "--deliver") deliver = true;
    else if (a == "--label") label = next();
    else throw dsh::error(-1, "argument", a, "unknown (see the header of bench_zbuffer.cpp)");
  }
  if (volume.empty() || scene_path.empty()) throw dsh::error(-1, "--volume/--scene", "", "both are required");
  if (decompose != "grid" && decompose != "interleaved") throw dsh::error(-1, "--decompose", decompose, "grid or interleaved");
  if (views < 1 || frames < 1 || warmup < 0 || rounds < 1 || slabs < 1)
    throw dsh::error(-1, "--views/--frames/--warmup/--rounds/--slabs", "", "must be positive (warmup >= 0)");
  scene sc = read_scene(scene_path);
  if (std::isnan(iso)) {
    if (!sc.isosurface.value) throw dsh::error(-1, "--iso", "", "needs a value (or the scene's isosurface.value)");
    iso = *sc.isosurface.value;
  }
  const volume_info info = read_info(volume);
  volume_geometry g;
  g.n = {info.shape[2], info.shape[1], info.shape[0]};
  const spacing3 sp = sc.spacing ? *sc.spacing : (info.spacing ? *info.spacing : spacing3{});
  g.s = {sp.x, sp.y, sp.z};
  check_sampling(g, sc.step);
  // Grid: one block per rank, chosen as dsh-render chooses (choose_grid);
  // interleaved: slabs x n z slabs, rank q holding q, q + n, ...
  const std::array<int, 3> b = decompose == "interleaved" ? std::array<int, 3>{1, 1, slabs * n} : choose_grid(n, g);
  const block_decomposition decomposition(g, b);
  const std::vector<block_extent> extents = rank_blocks(decomposition, me, n);
  std::vector<block_data> data(extents.size());
  for (std::size_t i = 0; i < extents.size(); ++i) {
    const read_range r = block_read_range(g, extents[i], true);
    data[i] = read_block(volume, {r.lo[2], r.lo[1], r.lo[0]}, {r.hi[2], r.hi[1], r.hi[0]});
  }
  render_options ro;
  ro.iso = iso;
  ro.iso_colour = sc.isosurface.colour;
  std::vector<block_renderer> renderers;
  renderers.reserve(extents.size());
  for (std::size_t i = 0; i < extents.size(); ++i) renderers.emplace_back(g, extents[i], data[i], sc, ro);

  // The configurations.
  std::vector<config> configs;
  for (const std::string& fmt : split(formats, ',')) {
    if (fmt != "float" && fmt != "ubyte" && fmt != "ubyte24")
      throw dsh::error(-1, "--formats", fmt, "float, ubyte or ubyte24");
    for (const std::string& spec : split(methods, ',')) {
      config c{spec, fmt};
      // METHOD[:CxR][/deliver|/nodeliver]: deliver_to_root for this one (else as --deliver says)
      std::string m = spec;
      c.deliver = deliver;
      if (const auto slash = m.find('/'); slash != std::string::npos) {
        const std::string d = m.substr(slash + 1);
        if (d != "deliver" && d != "nodeliver") throw dsh::error(-1, "--methods", spec, "after / comes deliver or nodeliver");
        c.deliver = d == "deliver";
        m = m.substr(0, slash);
      }
      const auto colon = m.find(':');
      c.method = dsh::find_strategy(m.substr(0, colon), "--methods");
      if (colon != std::string::npos) {
        const std::string t = m.substr(colon + 1);
        const auto x = t.find('x');
        c.tiles = {std::stoi(t.substr(0, x)), std::stoi(t.substr(x + 1))};
      }
      configs.push_back(c);
    }
#ifdef DSH_WITH_ICET
    for (const std::string& st : split(fmt == "ubyte24" ? std::string() : icet_strategies, ',')) {  // IceT: float depth only
      config c{"icet-" + st, fmt, true};
      c.strategy = st == "bswap"     ? ICET_SINGLE_IMAGE_STRATEGY_BSWAP
                   : st == "radixk"  ? ICET_SINGLE_IMAGE_STRATEGY_RADIXK
                   : st == "radixkr" ? ICET_SINGLE_IMAGE_STRATEGY_RADIXKR
                   : st == "tree"    ? ICET_SINGLE_IMAGE_STRATEGY_TREE
                                     : ICET_SINGLE_IMAGE_STRATEGY_AUTOMATIC;
      configs.push_back(c);
    }
#endif
  }
  if (!only.empty()) {
    std::erase_if(configs, [&](const config& c) { return (c.name + " " + c.format).find(only) == std::string::npos; });
    if (configs.empty()) throw dsh::error(-1, "--only", only, "matches no configuration");
  }
  std::vector<std::optional<dsh::mpi::zbuffer_compositor<dsh::rgbz32f>>> zf(configs.size());
  std::vector<std::optional<dsh::mpi::zbuffer_compositor<dsh::rgb8z32f>>> z8(configs.size());
  std::vector<std::optional<dsh::mpi::zbuffer_compositor<dsh::rgb8z32f, dsh::rgb8z24>>> z24(configs.size());
  // Each configuration's frame, kept from frame to frame (composite_into),
  // as a renderer keeps its own: a steady frame allocates nothing.
  std::vector<dsh::mpi::depth_frame<dsh::rgbz32f>> ff(configs.size());
  std::vector<dsh::mpi::depth_frame<dsh::rgb8z32f>> f8(configs.size());  // ubyte and ubyte24
  for (std::size_t c = 0; c < configs.size(); ++c) {
    if (configs[c].icet) continue;
    const dsh::mpi::zbuffer_options o{.method = configs[c].method, .tiles = configs[c].tiles, .k = {},
                                      .result = dsh::mpi::result::gather(0), .width = sc.width, .height = sc.height,
                                      .deliver_to_root = configs[c].deliver};
    if (configs[c].format == "float") zf[c].emplace(MPI_COMM_WORLD, o);
    else if (configs[c].format == "ubyte24") z24[c].emplace(MPI_COMM_WORLD, o);
    else z8[c].emplace(MPI_COMM_WORLD, o);
  }
#ifdef DSH_WITH_ICET
  IceTCommunicator icet_comm = icetCreateMPICommunicator(MPI_COMM_WORLD);
  IceTContext icet_context = icetCreateContext(icet_comm);
  icetResetTiles();
  icetAddTile(0, 0, sc.width, sc.height, 0);
  icetStrategy(ICET_STRATEGY_SEQUENTIAL);
  icetCompositeMode(ICET_COMPOSITE_MODE_Z_BUFFER);
  icetSetDepthFormat(ICET_IMAGE_DEPTH_FLOAT);
  icetDisable(ICET_ORDERED_COMPOSITE);
  icetDisable(ICET_INTERLACE_IMAGES);
  icetDisable(ICET_COMPOSITE_ONE_BUFFER);  // keep depth in the result, as dsh does (renderers overlay with it)
  const std::size_t screen = std::size_t(sc.width) * std::size_t(sc.height);
  std::vector<float> icet_colour_f(screen * 4), icet_depth(screen);
  std::vector<IceTUByte> icet_colour_8(screen * 4);
#endif

  std::FILE* out = nullptr;
  if (me == 0 && !csv.empty()) {
    out = std::fopen(csv.c_str(), "w");
    if (!out) throw dsh::error(-1, "--csv", csv, "cannot write");
    std::fprintf(out,
                 "n,decompose,view,round,frame,config,format,seconds,bytes_sent_max,max_difference,compute_max,"
                 "compute_root,compute_mean,plan_max,exchange_max,gather_max,metadata_max,total_max\n");
  }
  std::map<std::string, std::vector<double>> times;  // "config format" -> recorded frame seconds
  std::map<std::string, double> worst;               // the largest difference from the reference image
  std::map<std::string, double> bytes;
  double depth24_z = 0;            // ubyte24's image against ubyte's: the largest depth difference
  long long depth24_colour = 0;    // and the most pixels of another colour, over views
  bool depth24_compared = false;
  // "config format" -> per recorded frame: compute max, root, mean; dsh's plan, exchange, gather max
  std::map<std::string, std::vector<std::array<double, 8>>> phases;
  std::mt19937 rng(12345);
  for (int v = 0; v < views; ++v) {
    dsh::orbit o = sc.camera;
    o.azimuth_deg += 360.0 * v / views;
    const dsh::camera cam = dsh::orbit_camera(g.box().lo, g.box().hi, sc.width, sc.height, o);
    render_counters counters;
    const dsh::image<dsh::rgbz32f> partial = first_hits(renderers, cam, counters);
    const dsh::image<dsh::rgb8z32f> partial8 = to_rgb8(partial);
    std::map<std::string, flat_image> reference;  // per format: the first dsh configuration's image
#ifdef DSH_WITH_ICET
    // IceT takes the whole tile, rows bottom-up, depth 1 where nothing is drawn.
    std::fill(icet_colour_f.begin(), icet_colour_f.end(), 0.0f);
    std::fill(icet_colour_8.begin(), icet_colour_8.end(), IceTUByte(0));
    std::fill(icet_depth.begin(), icet_depth.end(), 1.0f);
    const dsh::rect r = partial.bounds();
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        const std::size_t i = std::size_t(sc.height - 1 - y) * std::size_t(sc.width) + std::size_t(x);
        const dsh::rgbz32f p = partial.at(x, y);
        const dsh::rgb8z32f q = partial8.at(x, y);
        const bool drawn = !(p == dsh::far_pixel<dsh::rgbz32f>());
        icet_colour_f[4 * i] = p.r, icet_colour_f[4 * i + 1] = p.g, icet_colour_f[4 * i + 2] = p.b;
        icet_colour_f[4 * i + 3] = drawn ? 1.0f : 0.0f;
        icet_colour_8[4 * i] = q.r, icet_colour_8[4 * i + 1] = q.g, icet_colour_8[4 * i + 2] = q.b;
        icet_colour_8[4 * i + 3] = drawn ? 255 : 0;
        icet_depth[i] = p.z;
      }
    const IceTInt viewport[4] = {r.x0, sc.height - r.y1, r.width(), r.height()};
#endif
    // One frame of configuration c: its seconds (max over ranks), bytes, and image on rank 0.
    auto frame = [&](std::size_t c, bool record, int round, int k) {
      const config& cf = configs[c];
      const std::string key = cf.name + " " + cf.format;
      flat_image img;
      double bytes_sent = 0;
      MPI_Barrier(MPI_COMM_WORLD);
      double seconds = 0;
      std::array<double, 8> ph{NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN};
      auto dsh_phases = [&](const dsh::mpi::frame_stats& st) {
        ph = {st.compute.max, st.compute_root, st.compute.mean, st.plan.max, st.exchange.max, st.gather.max, st.metadata.max,
              st.total.max};
      };
      if (!cf.icet) {
        const double t0 = MPI_Wtime();
        if (cf.format == "float") {
          zf[c]->composite_into(partial.const_view(), ff[c]);
          seconds = MPI_Wtime() - t0;
          bytes_sent = ff[c].stats.bytes_sent.max;
          dsh_phases(ff[c].stats);
          if (me == 0 && record && compare) img = flatten(ff[c].final_image);
        } else {
          if (z24[c]) z24[c]->composite_into(partial8.const_view(), f8[c]);
          else z8[c]->composite_into(partial8.const_view(), f8[c]);
          seconds = MPI_Wtime() - t0;
          bytes_sent = f8[c].stats.bytes_sent.max;
          dsh_phases(f8[c].stats);
          if (me == 0 && record && compare) img = flatten(f8[c].final_image);
        }
      }
#ifdef DSH_WITH_ICET
      else {
        icetSetColorFormat(cf.format == "float" ? ICET_IMAGE_COLOR_RGBA_FLOAT : ICET_IMAGE_COLOR_RGBA_UBYTE);
        icetSingleImageStrategy(cf.strategy);
        const IceTFloat background[4] = {0, 0, 0, 0};
        const IceTDouble identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        const void* colour = cf.format == "float" ? static_cast<const void*>(icet_colour_f.data())
                                                  : static_cast<const void*>(icet_colour_8.data());
        const double t0 = MPI_Wtime();
        IceTImage image = icetCompositeImage(colour, icet_depth.data(), viewport, identity, identity, background);
        seconds = MPI_Wtime() - t0;
        IceTInt sent = 0;
        icetGetIntegerv(ICET_BYTES_SENT, &sent);
        bytes_sent = double(sent);
        MPI_Allreduce(MPI_IN_PLACE, &bytes_sent, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
        const double icet_compute = icet_pixel_seconds();  // icet_timers.hpp
        double cmax = 0, csum = 0, croot = me == 0 ? icet_compute : 0.0;
        MPI_Allreduce(&icet_compute, &cmax, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
        MPI_Allreduce(&icet_compute, &csum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
        MPI_Allreduce(MPI_IN_PLACE, &croot, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
        ph[0] = cmax, ph[1] = croot, ph[2] = csum / n;
        if (me == 0 && record && compare) {
          const IceTSizeType w = icetImageGetWidth(image), h = icetImageGetHeight(image);
          std::vector<float> c4(std::size_t(w) * std::size_t(h) * 4), z(std::size_t(w) * std::size_t(h));
          if (cf.format == "float") {
            icetImageCopyColorf(image, c4.data(), ICET_IMAGE_COLOR_RGBA_FLOAT);
          } else {
            std::vector<IceTUByte> u(c4.size());
            icetImageCopyColorub(image, u.data(), ICET_IMAGE_COLOR_RGBA_UBYTE);
            for (std::size_t i = 0; i < u.size(); ++i) c4[i] = float(u[i]) / 255.0f;
          }
          icetImageCopyDepthf(image, z.data(), ICET_IMAGE_DEPTH_FLOAT);
          for (IceTSizeType y = h - 1; y >= 0; --y)  // top-down rows
            for (IceTSizeType x = 0; x < w; ++x) {
              const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
              img.rgb.insert(img.rgb.end(), {c4[4 * i], c4[4 * i + 1], c4[4 * i + 2]});
              img.z.push_back(z[i]);
            }
        }
      }
#endif
      MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
      if (!record) return;
      times[key].push_back(seconds);
      phases[key].push_back(ph);
      bytes[key] = std::max(bytes[key], bytes_sent);
      if (me == 0) {
        const auto ref = reference.find(cf.format);
        const double diff = ref == reference.end() || !compare ? NAN : max_difference(img, ref->second);
        worst[key] = std::max(worst[key], diff);
        if (out)
          std::fprintf(out, "%d,%s,%d,%d,%d,%s,%s,%.9g,%.0f,%.3g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", n, decompose.c_str(), v,
                       round, k, cf.name.c_str(), cf.format.c_str(), seconds, bytes_sent, diff, ph[0], ph[1], ph[2],
                       ph[3], ph[4], ph[5], ph[6], ph[7]);
      }
    };
    // Each format's reference: its first dsh configuration's image (after a
    // warm-up frame), composited on every rank (the root keeps the image).
    for (std::size_t c = 0; c < configs.size(); ++c)
      if (!configs[c].icet && reference.count(configs[c].format) == 0) {
        frame(c, false, -1, -1);
        reference.emplace(configs[c].format, configs[c].format == "float" ? flatten(zf[c]->composite(partial).final_image)
                                             : z24[c] ? flatten(z24[c]->composite(partial8).final_image)
                                                      : flatten(z8[c]->composite(partial8).final_image));
      }
    // 24-bit depth against float depth, the same 8-bit colour.
    if (me == 0 && reference.count("ubyte") && reference.count("ubyte24")) {
      const flat_image &fz = reference["ubyte"], &qz = reference["ubyte24"];
      double dz = 0;
      long long other_colour = 0;
      for (std::size_t i = 0; i < fz.z.size(); ++i) {
        dz = std::max(dz, double(std::abs(fz.z[i] - qz.z[i])));
        other_colour += fz.rgb[3 * i] != qz.rgb[3 * i] || fz.rgb[3 * i + 1] != qz.rgb[3 * i + 1] ||
                        fz.rgb[3 * i + 2] != qz.rgb[3 * i + 2];
      }
      depth24_z = std::max(depth24_z, dz);
      depth24_colour = std::max(depth24_colour, other_colour);
      depth24_compared = true;
    }
    for (int round = 0; round < rounds; ++round) {
      std::vector<std::size_t> order(configs.size());
      for (std::size_t c = 0; c < order.size(); ++c) order[c] = c;
      std::shuffle(order.begin(), order.end(), rng);  // the same seed and calls on every rank
      for (const std::size_t c : order) {
        for (int w = 0; w < warmup; ++w) frame(c, false, round, -1);
        for (int k = 0; k < frames; ++k) frame(c, true, round, k);
      }
    }
  }
  if (out) std::fclose(out);
#ifdef DSH_WITH_ICET
  icetDestroyContext(icet_context);
  icetDestroyMPICommunicator(icet_comm);
#endif
  if (me == 0) {
    const std::string where = !label.empty() ? " (" + label + ")"
                              : n > 2       ? std::string(" (real MPI ranks sharing the cores: contended)")
                                            : std::string();
    std::printf("dsh-bench-zbuffer: n = %d%s, %s decomposition (%dx%dx%d), %dx%d, iso %g, %d views x %d rounds x %d frames\n",
                n, where.c_str(), decompose.c_str(), b[0], b[1], b[2],
                sc.width, sc.height, iso, views, rounds, frames);
    std::map<std::string, std::pair<double, std::string>> icet_best;  // per format
    for (const config& c : configs)
      if (c.icet) {
        const double m = median(times[c.name + " " + c.format]);
        auto& best = icet_best[c.format];
        if (best.second.empty() || m < best.first) best = {m, c.name};
      }
    for (const std::string& fmt : split(formats, ',')) {
      double best_dsh = INFINITY, best_icet = INFINITY;
      std::string best_dsh_name, best_icet_name;
      std::printf("  %s:\n", fmt.c_str());
      for (const config& c : configs) {
        if (c.format != fmt) continue;
        const std::string key = c.name + " " + c.format;
        const double m = median(times[key]);
        std::printf("    %-16s median %9.3f ms  busiest rank sent %10.0f bytes  max difference from dsh %.3g\n",
                    c.name.c_str(), m * 1e3, bytes[key], worst[key]);
        auto phase = [&](std::size_t i) {
          std::vector<double> v;
          for (const auto& a : phases[key]) v.push_back(a[i]);
          return median(v) * 1e3;
        };
        std::printf("      compute ms: max %.3f root %.3f mean %.3f", phase(0), phase(1), phase(2));
        if (!c.icet)
          std::printf("  slowest rank's ms: before the exchange %.3f (records %.3f) exchange %.3f gather %.3f; whole %.3f",
                      phase(3), phase(6), phase(4), phase(5), phase(7));
        std::printf("\n");
        if (c.icet && m < best_icet) best_icet = m, best_icet_name = c.name;
        if (!c.icet && m < best_dsh) best_dsh = m, best_dsh_name = c.name;
      }
      if (fmt == "ubyte24") {
        if (depth24_compared)
          std::printf("    against ubyte (float depth): depth differs by at most %.3g (a step: %.3g), %lld pixels of another colour\n",
                      depth24_z, 1.0 / double(dsh::depth24::max), depth24_colour);
        if (icet_best.count("ubyte")) {
          best_icet = icet_best["ubyte"].first;
          best_icet_name = icet_best["ubyte"].second + " ubyte";
        }
      }
      if (std::isfinite(best_icet))
        std::printf("    IceT's best (%s) / dsh's best (%s) = %.2f  (goal >= 1.5)\n", best_icet_name.c_str(),
                    best_dsh_name.c_str(), best_icet / best_dsh);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int me = 0, n = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  int rc = 0;
  try {
    rc = run(argc, argv, me, n);
  } catch (const std::exception& e) {
    if (me == 0) std::fprintf(stderr, "dsh-bench-zbuffer: error: %s\n", e.what());
    rc = 2;
  }
  MPI_Finalize();
  return rc;
}
