// dsh-render — sort-last parallel volume rendering: segmented ray casting of
// one block per MPI rank, composited with dsh.
//
//   mpiexec -n N build/bin/dsh-render --volume FILE --scene scene.json --method dsh-rf --tiles 8x8
//           --wire rgba32f --out DIR [--grid BXxBYxBZ] [--orbit 24] [--early-termination 0.99]
//           [--no-skip] [--threads T] [--cost-model LATENCY,PER_BYTE,PER_PIXEL,PER_PIECE]
//           [--mode volume|isosurface|mixed] [--iso VALUE] [--decompose grid|interleaved] [--slabs K]
//
// --mode volume (default): emission-absorption ray casting of translucent
// blocks, composited with over in visibility order (dsh::mpi::compositor).
// --mode isosurface: the first hit of the surface value >= VALUE, shaded
// (raycast.hpp), composited by depth (dsh::mpi::zbuffer_compositor, colour +
// depth; --wire rgbz32f: float colour and depth, exact; rgb8z32f: 8-bit
// colour rounded to nearest, float depth; rgb8z24: 8-bit colour, 24-bit
// fixed-point depth on the wire): no visibility order is needed, so the pieces may interleave
// along rays: --decompose interleaved cuts the volume into K slabs per rank
// along z and gives rank q every n-th slab (q, q + n, ...), which only depth
// compositing can merge (a rank's slabs go to the compositor as several
// partials, which it merges by depth on the rank first).
// --mode mixed: the translucent volume with the opaque isosurface inside it
// (raycast.hpp: the ray stops at the surface), composited with over in
// visibility order like a volume: on the block grid that needs no depth.
//
// Volume: .npy, .npz or NIfTI (.nii, .nii.gz). Each rank reads only its
// blocks plus a one-voxel ghost layer. Writes DIR/image.png (8-bit over the
// background), DIR/image.npy (float32: premultiplied RGBA, or with
// isosurfaces r, g, b and depth z, the 8-bit wires' colour as c / 255) and
// DIR/stats.json.
// With --orbit N it renders N views 15 degrees apart about the body (z) axis,
// writes the first view's images and reports averages over all views.
// Failures on one rank (a block or a partial image it cannot allocate) are
// agreed on before compositing, so every rank stops with the same error.
#include <mpi.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif
#include <png.h>

#include <CLI/CLI.hpp>

#include "dsh/mpi/compositor.hpp"
#include "dsh/mpi/zbuffer_compositor.hpp"
#include "dsh/scene/order.hpp"
#include "dsh/svg.hpp"
#include "raycast.hpp"
#include "scene.hpp"
#include "volume_io.hpp"

namespace {

using namespace dsh_render;

// "AxB" / "AxBxC": exactly `count` decimal integers separated by single 'x'
// ("1x1x4x", "1xx4" and " 4" are errors). Throws dsh::error naming the option.
std::vector<int> parse_ints(const std::string& text, const std::string& option, std::size_t count) {
  std::vector<int> out;
  const auto fail = [&] {
    throw dsh::error(-1, option, text, "expected " + std::to_string(count) + " integers separated by 'x'");
  };
  for (std::size_t begin = 0;;) {
    const std::size_t end = std::min(text.find('x', begin), text.size());
    int v = 0;
    const auto [stop, ec] = std::from_chars(text.data() + begin, text.data() + end, v);
    if (ec != std::errc() || stop != text.data() + end || end == begin) fail();
    out.push_back(v);
    if (end == text.size()) break;
    begin = end + 1;
  }
  if (out.size() != count) fail();
  return out;
}

// H x W x 4 float32: rgba32f, or rgbz32f (r, g, b, z).
template <class P>
void write_npy(const std::string& path, const dsh::image<P>& img) {
  static_assert(sizeof(P) == 16, "four float channels");
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(img.height()) + ", " +
                       std::to_string(img.width()) + ", 4), }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::ofstream f(path, std::ios::binary);
  if (!f) throw dsh::error(-1, "--out", path, "cannot write");
  f.write("\x93NUMPY\x01\x00", 8);
  const unsigned short len = static_cast<unsigned short>(header.size());
  f.put(char(len & 0xff));
  f.put(char(len >> 8));
  f << header;
  f.write(reinterpret_cast<const char*>(img.pixels().data()), std::streamsize(img.pixels().size_bytes()));
}

// 8-bit RGB over the background, rounded to nearest (ties to even), in
// double: a premultiplied pixel over it, or a depth pixel's colour where
// something was drawn (the background at the far pixel).
template <class P>
void write_png(const std::string& path, const dsh::image<P>& img, const std::array<double, 3>& bg) {
  std::vector<unsigned char> rgb(std::size_t(img.width()) * std::size_t(img.height()) * 3);
  std::size_t i = 0;
  for (const P& p : img.pixels()) {
    const double c[3] = {p.r, p.g, p.b};
    double behind = 1.0;  // how much of the background shows
    if constexpr (std::is_same_v<P, dsh::rgba32f>) behind = 1.0 - double(p.a);
    else behind = p == dsh::far_pixel<P>() ? 1.0 : 0.0;
    for (int k = 0; k < 3; ++k) {
      const double v = std::clamp(c[k] + behind * bg[std::size_t(k)], 0.0, 1.0);
      rgb[i++] = static_cast<unsigned char>(std::nearbyint(v * 255.0));
    }
  }
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(img.width());
  image.height = png_uint_32(img.height());
  image.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&image, path.c_str(), 0, rgb.data(), 0, nullptr))
    throw dsh::error(-1, "--out", path, std::string("cannot write PNG: ") + image.message);
}

// `step: out of memory`, or the exception's text: what a rank reports.
std::string failure_text(const char* step) {
  try {
    throw;
  } catch (const std::bad_alloc&) {
    return std::string(step) + ": out of memory";
  } catch (const std::exception& e) {
    return e.what();
  }
}

// "LATENCY,PER_BYTE,PER_PIXEL,PER_PIECE" (seconds; dsh/cost_model.hpp).
dsh::cost_model parse_cost_model(const std::string& text) {
  std::vector<double> v;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(part, &used));
      if (used != part.size()) throw std::invalid_argument(part);
    } catch (const std::exception&) {
      v.clear();
      break;
    }
  }
  if (v.size() != 4)
    throw dsh::error(-1, "--cost-model", text,
                     "expected 4 numbers separated by ',': seconds per message, per byte, per pixel, per piece");
  return {v[0], v[1], v[2], v[3]};
}

// Collective: if any rank failed, all throw the lowest failing rank's message.
void agree(const std::string& failure, int me, int n) {
  int first = failure.empty() ? n : me;
  MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (first == n) return;
  std::string text = failure;
  int length = int(text.size());
  MPI_Bcast(&length, 1, MPI_INT, first, MPI_COMM_WORLD);
  text.resize(std::size_t(length));
  MPI_Bcast(text.data(), length, MPI_CHAR, first, MPI_COMM_WORLD);
  throw dsh::error("rank " + std::to_string(first) + ": " + text);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

int run(int argc, char** argv, int me, int n) {
  CLI::App app{"dsh-render: sort-last parallel volume rendering (segmented ray casting + dsh compositing)"};
  std::string volume_path, scene_path, method = "dsh-rf", tiles = "8x8", wire = "rgba32f", out_dir = "out", grid_text, svg,
      cost_model_text, mode = "volume", decompose = "grid";
  int orbit = 1, threads = 0, slabs = 2;
  double early = 2.0;
  std::optional<double> iso_option;
  bool no_skip = false, validate = false;
  app.add_option("--volume", volume_path, "volume file (.npy, .npz, .nii, .nii.gz)")->required();
  app.add_option("--scene", scene_path, "scene JSON")->required();
  app.add_option("--method", method, "dsh-rf, dsh-sf, bswap, radixk, direct or tree")->capture_default_str();
  app.add_option("--tiles", tiles, "TXxTY or auto")->capture_default_str();
  app.add_option("--wire", wire, "rgba32f, rgba16f or rgba8 (isosurfaces: rgbz32f, rgb8z32f or rgb8z24)")
      ->capture_default_str();
  app.add_option("--mode", mode,
                 "volume (translucent, over), isosurface (opaque first hit, z-buffer) or mixed (an opaque isosurface "
                 "inside the translucent volume, over)")
      ->capture_default_str();
  app.add_option("--iso", iso_option, "isosurface value (default: the scene's isosurface.value)");
  app.add_option("--decompose", decompose, "grid (one block per rank) or interleaved (isosurfaces: every n-th z slab)")
      ->capture_default_str();
  app.add_option("--slabs", slabs, "with --decompose interleaved: z slabs per rank")->capture_default_str();
  app.add_option("--out", out_dir, "output folder")->capture_default_str();
  app.add_option("--grid", grid_text, "block grid BXxBYxBZ (default: chosen from the rank count)");
  app.add_option("--orbit", orbit, "views 15 degrees apart about the z axis")->capture_default_str();
  app.add_option("--early-termination", early, "stop ray segments at this opacity (default: off)");
  app.add_flag("--no-skip", no_skip, "disable empty-space skipping");
  app.add_option("--svg", svg, "write the first view's compositing schedule as an SVG figure");
  app.add_flag("--validate", validate, "validate pixels and schedules (slower)");
  app.add_option("--threads", threads, "OpenMP threads for rendering (default: OMP_NUM_THREADS or all)");
  app.add_option("--cost-model", cost_model_text,
                 "with --tiles auto: pick the tiling with this cost model (seconds per message, per byte, per pixel, "
                 "per piece) instead of measuring one, so identical runs pick identical tilings");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    if (me == 0) app.exit(e);
    return 0;
  } catch (const CLI::ParseError& e) {
    throw dsh::error(-1, "command line", "", std::string(e.what()) + " (see --help)");
  }
  // Checked before anything is rendered or written.
  if (orbit < 1) throw dsh::error(-1, "--orbit", std::to_string(orbit), "need at least 1 view");
  if (mode != "volume" && mode != "isosurface" && mode != "mixed")
    throw dsh::error(-1, "--mode", mode, "expected volume, isosurface or mixed");
  const bool isosurface = mode == "isosurface", mixed = mode == "mixed";
  if (decompose != "grid" && decompose != "interleaved")
    throw dsh::error(-1, "--decompose", decompose, "expected grid or interleaved");
  const bool interleaved = decompose == "interleaved";
  if (interleaved && !isosurface)
    throw dsh::error(-1, "--decompose", decompose,
                     "needs --mode isosurface: interleaved slabs overlap along rays, and only depth compositing "
                     "merges such pieces (over needs one convex block per rank in visibility order)");
  if (interleaved && !grid_text.empty())
    throw dsh::error(-1, "--grid", grid_text, "applies to --decompose grid only");
  if (!interleaved && app.count("--slabs") > 0)
    throw dsh::error(-1, "--slabs", std::to_string(slabs), "applies to --decompose interleaved only");
  if (slabs < 1) throw dsh::error(-1, "--slabs", std::to_string(slabs), "need at least 1 slab per rank");
  const bool depth_wire = wire == "rgbz32f" || wire == "rgb8z32f" || wire == "rgb8z24";
  if (isosurface && app.count("--wire") > 0 && !depth_wire)
    throw dsh::error(-1, "--wire", wire,
                     "isosurfaces composite colour + depth: rgbz32f (float), rgb8z32f (8-bit colour) or rgb8z24 "
                     "(8-bit colour, 24-bit depth)");
  if (!isosurface && depth_wire)
    throw dsh::error(-1, "--wire", wire, "is a depth format: use it with --mode isosurface");
  if (isosurface && app.count("--wire") == 0) wire = "rgbz32f";
  if (!isosurface && !mixed && iso_option)
    throw dsh::error(-1, "--iso", dsh::detail::to_text(*iso_option), "needs --mode isosurface or mixed");
  if (isosurface && early <= 1)
    throw dsh::error(-1, "--early-termination", dsh::detail::to_text(early), "applies to --mode volume only");
#ifdef _OPENMP
  // Default: share the node's cores among the ranks on it (unless OMP_NUM_THREADS says otherwise).
  if (threads <= 0 && std::getenv("OMP_NUM_THREADS") == nullptr) {
    MPI_Comm node;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, me, MPI_INFO_NULL, &node);
    int on_node = 1;
    MPI_Comm_size(node, &on_node);
    MPI_Comm_free(&node);
    threads = std::max(1, omp_get_num_procs() / on_node);
  }
  if (threads > 0) omp_set_num_threads(threads);
#endif
  const scene sc = read_scene(scene_path);
  const std::optional<double> iso = iso_option ? iso_option : sc.isosurface.value;
  if ((isosurface || mixed) && !iso)
    throw dsh::error(-1, "--iso", "", "--mode " + mode + " needs a value: --iso VALUE or the scene's isosurface.value");
  if (iso && !std::isfinite(*iso)) throw dsh::error(-1, "--iso", dsh::detail::to_text(*iso), "must be a finite number");
  const volume_info info = read_info(volume_path);
  volume_geometry g;
  g.n = {info.shape[2], info.shape[1], info.shape[0]};
  const spacing3 sp = sc.spacing ? *sc.spacing : (info.spacing ? *info.spacing : spacing3{});
  g.s = {sp.x, sp.y, sp.z};
  if (!sc.spacing && !(std::isfinite(sp.x) && std::isfinite(sp.y) && std::isfinite(sp.z) && sp.x > 0 && sp.y > 0 && sp.z > 0))
    throw dsh::error(-1, "volume", volume_path,
                     "the file's voxel spacing (" + dsh::detail::to_text(sp.x) + ", " + dsh::detail::to_text(sp.y) + ", " +
                         dsh::detail::to_text(sp.z) + ") is not positive and finite; give \"spacing\" in the scene");
  for (int a = 0; a < 3; ++a)
    if (g.n[std::size_t(a)] < 2)
      throw dsh::error(-1, "volume", volume_path, "every axis needs at least 2 voxels");
  check_sampling(g, sc.step);
  // Grid: one block per rank. Interleaved: slabs x n slabs along z, rank q
  // holding slabs q, q + n, q + 2n, ...
  const std::string voxels = std::to_string(g.n[0]) + "x" + std::to_string(g.n[1]) + "x" + std::to_string(g.n[2]);
  if (interleaved && std::int64_t(slabs) * n > g.n[2] - 1)
    throw dsh::error(-1, "--slabs", std::to_string(slabs),
                     std::to_string(slabs) + " slabs per rank x " + std::to_string(n) + " ranks is more than the " +
                         std::to_string(g.n[2] - 1) + " voxel intervals along z of the " + voxels + " voxel volume");
  const std::array<int, 3> b = interleaved ? std::array<int, 3>{1, 1, slabs * n} : grid_text.empty() ? choose_grid(n, g) : [&] {
    const auto v = parse_ints(grid_text, "--grid", 3);
    return std::array<int, 3>{v[0], v[1], v[2]};
  }();
  const std::string b_text = std::to_string(b[0]) + "x" + std::to_string(b[1]) + "x" + std::to_string(b[2]);
  if (!interleaved && std::int64_t(b[0]) * b[1] * b[2] != n)
    throw dsh::error(-1, "--grid", grid_text, "needs exactly one block per rank (" + std::to_string(n) + ")");
  for (int a = 0; a < 3; ++a)
    if (b[std::size_t(a)] > g.n[std::size_t(a)] - 1) {
      if (grid_text.empty())  // the grid was chosen here, not given
        throw dsh::error(-1, "ranks", std::to_string(n),
                         "cannot split the " + voxels + " voxel volume into one block per rank (the best grid, " + b_text +
                             ", has more blocks than voxel intervals on an axis); use fewer ranks");
      throw dsh::error(-1, "--grid", b_text, "more blocks than voxel intervals on an axis of the " + voxels + " voxel volume");
    }
  const block_decomposition decomposition(g, b);
  const dsh::block_grid& blocks = decomposition.grid;
  const std::vector<block_extent> extents = rank_blocks(decomposition, me, n);  // this rank's blocks

  // Read this rank's blocks (+ ghost). Read failures and non-finite voxels
  // are agreed on by all ranks, so every rank throws the same error and
  // nobody waits.
  std::vector<block_data> data(extents.size());
  std::string read_failure;
  try {
    for (std::size_t i = 0; i < extents.size(); ++i) {
      const read_range e = block_read_range(g, extents[i], isosurface || mixed || sc.shading);
      data[i] = read_block(volume_path, {e.lo[2], e.lo[1], e.lo[0]}, {e.hi[2], e.hi[1], e.hi[0]});
    }
  } catch (const std::exception&) {
    read_failure = failure_text("volume block");
  }
  agree(read_failure, me, n);
  long long first_bad = std::numeric_limits<long long>::max();
  for (const block_data& d : data)
    for (std::size_t i = 0; i < d.values.size(); ++i)
      if (!std::isfinite(d.values[i])) {
        const std::int64_t x = std::int64_t(i) % d.dims[2], y = (std::int64_t(i) / d.dims[2]) % d.dims[1],
                           z = std::int64_t(i) / (d.dims[2] * d.dims[1]);
        const long long linear = ((z + d.origin[0]) * info.shape[1] + (y + d.origin[1])) * info.shape[2] + x + d.origin[2];
        first_bad = std::min(first_bad, linear);
      }
  MPI_Allreduce(MPI_IN_PLACE, &first_bad, 1, MPI_LONG_LONG, MPI_MIN, MPI_COMM_WORLD);
  if (first_bad != std::numeric_limits<long long>::max()) {
    const long long x = first_bad % info.shape[2], y = (first_bad / info.shape[2]) % info.shape[1],
                    z = first_bad / (info.shape[2] * info.shape[1]);
    throw dsh::error(-1, "volume", volume_path,
                     "voxel (z=" + std::to_string(z) + ", y=" + std::to_string(y) + ", x=" + std::to_string(x) +
                         ") is not a finite number; volumes must be finite");
  }

  render_options ro;
  ro.skip_empty = !no_skip;
  ro.early_termination = early;
  if (isosurface || mixed) {
    ro.iso = iso;
    ro.iso_colour = sc.isosurface.colour;
    ro.mixed = mixed;
  }
  std::vector<block_renderer> renderers;  // they refer to data's blocks, which stay where they are
  std::string renderer_failure;
  try {
    renderers.reserve(extents.size());
    for (std::size_t i = 0; i < extents.size(); ++i) renderers.emplace_back(g, extents[i], data[i], sc, ro);
  } catch (const std::exception&) {
    renderer_failure = failure_text("empty-space cells");
  }
  agree(renderer_failure, me, n);

  dsh::mpi::options co;
  co.method = dsh::find_strategy(method, "--method");
  if (!isosurface) co.wire = dsh::parse_format(wire, "--wire");
  if (tiles == "auto") {
    if (isosurface) throw dsh::error(-1, "--tiles", tiles, "--mode isosurface takes a fixed tile grid (TXxTY)");
    co.tiles = dsh::mpi::auto_tiles;
  } else {
    const auto t = parse_ints(tiles, "--tiles", 2);
    co.tiles = {t[0], t[1]};
  }
  if (!cost_model_text.empty()) {
    if (tiles != "auto") throw dsh::error(-1, "--cost-model", cost_model_text, "applies only with --tiles auto");
    co.cost_model = parse_cost_model(cost_model_text);
  }
  co.validate = validate;
  co.width = sc.width;
  co.height = sc.height;
  co.result = dsh::mpi::result::gather(0);
  // Volumes: over in visibility order; isosurfaces: the z-buffer.
  std::optional<dsh::mpi::compositor> compositor;
  // Isosurfaces: one of three z-buffer compositors, by --wire.
  std::optional<dsh::mpi::zbuffer_compositor<dsh::rgbz32f>> zcompositor;
  std::optional<dsh::mpi::zbuffer_compositor<dsh::rgb8z32f>> z8compositor;
  std::optional<dsh::mpi::zbuffer_compositor<dsh::rgb8z32f, dsh::rgb8z24>> z24compositor;
  if (isosurface) {
    const dsh::mpi::zbuffer_options zo{.method = co.method, .tiles = co.tiles, .k = {}, .result = co.result,
                                       .width = co.width, .height = co.height, .validate = co.validate};
    if (wire == "rgbz32f") zcompositor.emplace(MPI_COMM_WORLD, zo);
    else if (wire == "rgb8z32f") z8compositor.emplace(MPI_COMM_WORLD, zo);
    else z24compositor.emplace(MPI_COMM_WORLD, zo);
  } else {
    compositor.emplace(MPI_COMM_WORLD, co);
  }
  const auto last_layout = [&]() -> const dsh::layout& {
    return zcompositor ? zcompositor->last_layout()
           : z8compositor ? z8compositor->last_layout()
           : z24compositor ? z24compositor->last_layout()
                           : compositor->last_layout();
  };
  const auto last_schedule = [&]() -> const dsh::schedule& {
    return zcompositor ? zcompositor->last_schedule()
           : z8compositor ? z8compositor->last_schedule()
           : z24compositor ? z24compositor->last_schedule()
                           : compositor->last_schedule();
  };
  // The depth composite of this rank's blocks' partials (several with
  // interleaved slabs) as rgbz32f (8-bit colour read as c / 255), with its
  // statistics: the float partials as they are, or their colour rounded to
  // 8 bits (what a GL readback of the shaded surface gives).
  const auto composite_depth = [&](const std::vector<dsh::image<dsh::rgbz32f>>& partials, dsh::mpi::frame_stats& st) {
    if (zcompositor) {
      std::vector<dsh::image_view<const dsh::rgbz32f>> views;
      for (const auto& p : partials) views.push_back(p.const_view());
      dsh::mpi::depth_frame<dsh::rgbz32f> f =
          zcompositor->composite(std::span<const dsh::image_view<const dsh::rgbz32f>>(views));
      st = f.stats;
      return std::move(f.final_image);
    }
    auto byte = [](float c) { return std::uint8_t(std::nearbyint(std::clamp(c, 0.0f, 1.0f) * 255.0f)); };
    std::vector<dsh::image<dsh::rgb8z32f>> partials8;
    std::vector<dsh::image_view<const dsh::rgb8z32f>> views;
    for (const auto& partial : partials) {
      dsh::image<dsh::rgb8z32f>& p8 = partials8.emplace_back(partial.bounds());
      for (std::size_t i = 0; i < partial.pixels().size(); ++i) {
        const dsh::rgbz32f& p = partial.pixels()[i];
        p8.pixels()[i] = dsh::rgb8z32f{byte(p.r), byte(p.g), byte(p.b), 0, p.z};  // far stays far
      }
    }
    for (const auto& p : partials8) views.push_back(p.const_view());
    const std::span<const dsh::image_view<const dsh::rgb8z32f>> span(views);
    dsh::mpi::depth_frame<dsh::rgb8z32f> f = z8compositor ? z8compositor->composite(span) : z24compositor->composite(span);
    st = f.stats;
    dsh::image<dsh::rgbz32f> out(f.final_image.bounds());
    for (std::size_t i = 0; i < out.pixels().size(); ++i) {
      const dsh::rgb8z32f& q = f.final_image.pixels()[i];
      out.pixels()[i] = {float(q.r) / 255.0f, float(q.g) / 255.0f, float(q.b) / 255.0f, q.z};
    }
    return out;
  };

  std::vector<double> render_s, composite_s, frame_s;
  std::vector<dsh::mpi::frame_stats> stats;
  render_counters counters;
  double my_render_total = 0;
  int max_sends = 0;
  dsh::image<dsh::rgba32f> first_image;
  dsh::image<dsh::rgbz32f> first_zimage;
  for (int view = 0; view < orbit; ++view) {
    dsh::orbit o = sc.camera;
    o.azimuth_deg += 15.0 * view;
    const dsh::camera cam = dsh::orbit_camera(g.box().lo, g.box().hi, sc.width, sc.height, o);
    const int position = isosurface ? 0 : dsh::block_layout(blocks, cam).order[std::size_t(me)];
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    dsh::image<dsh::rgba32f> partial;
    std::vector<dsh::image<dsh::rgbz32f>> zpartials;  // one per block of this rank
    std::string render_failure;
    try {
      if (isosurface)
        for (const block_renderer& r : renderers) zpartials.push_back(r.render_isosurface(cam, counters));
      else partial = renderers[0].render(cam, counters);
    } catch (const std::exception&) {
      render_failure = failure_text("partial image");
    }
    const double t_rendered = MPI_Wtime();
    my_render_total += t_rendered - t0;
    // Wait for the slowest renderer here, so that the compositing time is
    // compositing only (the frame time adds both); the same collective says
    // whether any rank failed, so none is left waiting in the compositor.
    agree(render_failure, me, n);
    const double t1 = MPI_Wtime();
    dsh::mpi::frame f;
    dsh::mpi::frame_stats zstats;
    dsh::image<dsh::rgbz32f> zimage;
    if (isosurface) zimage = composite_depth(zpartials, zstats);
    else f = compositor->composite(partial, position);
    const double t2 = MPI_Wtime();
    double times[3] = {t1 - t0, t2 - t1, t2 - t0};
    MPI_Allreduce(MPI_IN_PLACE, times, 3, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    render_s.push_back(times[0]);
    composite_s.push_back(times[1]);
    frame_s.push_back(times[2]);
    stats.push_back(isosurface ? zstats : f.stats);
    if (view == 0) {
      if (me == 0 && isosurface) first_zimage = std::move(zimage);
      if (me == 0 && !isosurface) first_image = std::move(f.final_image.as<dsh::rgba32f>());
      // How often one pixel can be sent (and so quantized to the wire format):
      // the most task regions covering one pixel (enters the error bound).
      if (me == 0) {
        std::vector<int> cover(std::size_t(sc.width) * std::size_t(sc.height), 0);
        for (const dsh::task& t : last_schedule().tasks)
          for (int y = t.region.y0; y < t.region.y1; ++y)
            for (int x = t.region.x0; x < t.region.x1; ++x) ++cover[std::size_t(y) * std::size_t(sc.width) + std::size_t(x)];
        max_sends = cover.empty() ? 0 : *std::max_element(cover.begin(), cover.end());
        if (!svg.empty()) std::ofstream(svg) << dsh::schedule_svg(last_layout(), last_schedule());
      }
    }
  }
  // Per-rank render times and sample counts, for stats.json.
  double mean_render = 0;
  for (double t : render_s) mean_render += t;
  mean_render /= double(render_s.size());
  std::vector<double> per_rank_render(static_cast<std::size_t>(n));
  const double mine_render = my_render_total / double(orbit);
  long long local_counts[3] = {counters.rays, counters.samples, counters.skipped_samples}, total_counts[3] = {0, 0, 0};
  MPI_Reduce(local_counts, total_counts, 3, MPI_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
  MPI_Gather(&mine_render, 1, MPI_DOUBLE, per_rank_render.data(), 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);

  if (me == 0) {
    std::filesystem::create_directories(out_dir);
    if (isosurface) {
      write_npy(out_dir + "/image.npy", first_zimage);
      write_png(out_dir + "/image.png", first_zimage, sc.background);
    } else {
      write_npy(out_dir + "/image.npy", first_image);
      write_png(out_dir + "/image.png", first_image, sc.background);
    }
    double mean_comp = 0, mean_frame = 0;
    for (std::size_t i = 0; i < frame_s.size(); ++i) {
      mean_comp += composite_s[i];
      mean_frame += frame_s[i];
    }
    mean_comp /= double(frame_s.size());
    mean_frame /= double(frame_s.size());
    int threads_used = 1;
#ifdef _OPENMP
    threads_used = omp_get_max_threads();
#endif
    std::ostringstream js;
    js.precision(9);
    js << "{\"ranks\": " << n << ", \"mode\": \"" << mode << "\", \"decompose\": \"" << decompose
       << "\", \"grid\": [" << b[0] << ", " << b[1] << ", " << b[2] << "], \"method\": \"" << method
       << "\", \"wire\": \"" << wire << "\", \"views\": " << orbit << ", \"threads_per_rank\": " << threads_used
       << ", \"empty_space_skipping\": " << (no_skip ? "false" : "true") << ", \"early_termination\": "
       << (early <= 1 ? std::to_string(early) : std::string("null")) << ",\n \"render_seconds_mean\": " << mean_render
       << ", \"composite_seconds_mean\": " << mean_comp << ", \"frame_seconds_mean\": " << mean_frame
       << ", \"max_sends_per_pixel\": " << max_sends << ", \"fps\": " << (mean_frame > 0 ? 1.0 / mean_frame : 0.0) << ", \"render_seconds_median\": " << median(render_s)
       << ", \"composite_seconds_median\": " << median(composite_s) << ",\n \"rays\": " << total_counts[0]
       << ", \"samples\": " << total_counts[1] << ", \"skipped_samples\": " << total_counts[2]
       << ", \"samples_per_second_per_thread\": "
       << (mean_render > 0 ? double(total_counts[1] + total_counts[2]) / double(orbit) / mean_render / double(n * threads_used) : 0.0)
       << ", \"rays_per_second_per_thread\": "
       << (mean_render > 0 ? double(total_counts[0]) / double(orbit) / mean_render / double(n * threads_used) : 0.0)
       << ",\n \"render_seconds_per_rank\": [";
    for (int q = 0; q < n; ++q) js << (q ? ", " : "") << per_rank_render[std::size_t(q)];
    js << "],\n \"compositing\": [";
    for (std::size_t i = 0; i < stats.size(); ++i) js << (i ? ",\n  " : "\n  ") << stats[i].to_json();
    js << "]}\n";
    std::ofstream(out_dir + "/stats.json") << js.str();
    std::printf("dsh-render: %s, %d ranks (%dx%dx%d %s), %s, %s, %d view(s): render %.4f s, composite %.4f s, "
                "%.2f fps; wrote %s/image.png, image.npy, stats.json\n",
                mode.c_str(), n, b[0], b[1], b[2], interleaved ? "slabs, interleaved" : "blocks", method.c_str(),
                wire.c_str(), orbit, mean_render, mean_comp,
                mean_frame > 0 ? 1 / mean_frame : 0.0, out_dir.c_str());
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
    // Errors here are the same on every rank (input checked identically or agreed on); rank 0 reports.
    if (me == 0) std::fprintf(stderr, "dsh-render: error: %s\n", e.what());
    rc = 2;
  }
  MPI_Finalize();
  return rc;
}
