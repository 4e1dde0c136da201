// volume_io.hpp — reading volumes for dsh-render: .npy, .npz (libzip) and
// NIfTI .nii / .nii.gz (niftilib), as float, one block at a time.
//
// A volume is a 3-D array in (z, y, x) order (NIfTI's x-fastest layout is the
// same memory order). read_block() returns the voxels [lo, hi] (inclusive,
// per axis) only; for .npy it reads just the z-slices it needs.
#pragma once

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <system_error>
#include <vector>

#include <zip.h>
extern "C" {
#include <nifti/nifti2_io.h>
}

#include "dsh/error.hpp"

namespace dsh_render {

struct spacing3 {
  double x = 1, y = 1, z = 1;
};

struct volume_info {
  std::array<std::int64_t, 3> shape{0, 0, 0};  // (z, y, x)
  std::optional<spacing3> spacing;             // from the file, if it says
};

// Voxels [origin, origin + dims) of a volume, (z, y, x) order, as float.
struct block_data {
  std::array<std::int64_t, 3> origin{0, 0, 0};  // (z, y, x)
  std::array<std::int64_t, 3> dims{0, 0, 0};
  std::vector<float> values;
  [[nodiscard]] float at(std::int64_t z, std::int64_t y, std::int64_t x) const noexcept {
    return values[std::size_t(((z - origin[0]) * dims[1] + (y - origin[1])) * dims[2] + (x - origin[2]))];
  }
};

namespace detail {

inline bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The parsed header of a .npy array.
struct npy_header {
  char kind = 'f';        // f, i, u
  int itemsize = 4;
  std::array<std::int64_t, 3> shape{0, 0, 0};
  std::size_t data_offset = 0;
  std::uint64_t data_bytes = 0;  // shape[0] * shape[1] * shape[2] * itemsize
};

// A non-negative decimal integer that fits in int64 (from_chars: no sign, no
// spaces); nullopt otherwise.
inline std::optional<std::int64_t> decimal(const std::string& text) {
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v < 0) return std::nullopt;
  return v;
}

// NumPy's name of a dtype kind and size, for messages ("complex64", "bool").
inline std::string dtype_name(char kind, const std::string& size) {
  const std::optional<std::int64_t> bytes = decimal(size);
  const std::string bits = bytes && *bytes < (std::int64_t(1) << 40) ? std::to_string(*bytes * 8) : size + " bytes";
  switch (kind) {
    case 'f': return "float" + bits;
    case 'i': return "int" + bits;
    case 'u': return "uint" + bits;
    case 'c': return "complex" + bits;
    case 'b': return "bool";
    case 'U': return "unicode string";
    case 'S': case 'a': return "byte string";
    case 'O': return "Python object";
    case 'M': return "datetime64";
    case 'm': return "timedelta64";
    case 'V': return "void (raw or structured)";
    default: return std::string("kind '") + kind + "'";
  }
}

inline npy_header parse_npy_header(const std::string& bytes, const std::string& path) {
  auto bad = [&](const std::string& why) { throw dsh::error(-1, "volume", path, "not a readable .npy: " + why); };
  if (bytes.size() < 10 || std::memcmp(bytes.data(), "\x93NUMPY", 6) != 0) bad("missing the NUMPY magic");
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_len, start;
  if (major == 1) {
    header_len = std::size_t(static_cast<unsigned char>(bytes[8])) | std::size_t(static_cast<unsigned char>(bytes[9])) << 8;
    start = 10;
  } else {
    if (bytes.size() < 12) bad("truncated header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= std::size_t(static_cast<unsigned char>(bytes[8 + std::size_t(i)])) << (8 * i);
    start = 12;
  }
  if (bytes.size() < start + header_len) bad("truncated header");
  const std::string h = bytes.substr(start, header_len);
  // Compiled once: building a std::regex costs far more than matching a header.
  static const std::regex has_descr("['\"]descr['\"]\\s*:");
  static const std::regex descr_value("['\"]descr['\"]\\s*:\\s*['\"]([<>|=]?)([A-Za-z])(\\d*)['\"]");
  static const std::regex fortran("['\"]fortran_order['\"]\\s*:\\s*True");
  static const std::regex shape3("['\"]shape['\"]\\s*:\\s*\\(\\s*(\\d+)\\s*,\\s*(\\d+)\\s*,\\s*(\\d+)\\s*,?\\s*\\)");
  std::smatch m;
  if (!std::regex_search(h, m, has_descr)) bad("no dtype ('descr') in the header");
  if (!std::regex_search(h, m, descr_value))
    bad("unsupported dtype (structured or nested dtypes are not volumes; save one number per voxel)");
  const std::string order = m[1], size = m[3];
  const char kind = m[2].str()[0];
  const std::string descr = m[1].str() + m[2].str() + m[3].str();
  const std::optional<std::int64_t> itemsize = decimal(size);
  const bool known = itemsize && ((kind == 'f' && (*itemsize == 4 || *itemsize == 8)) ||
                                  ((kind == 'i' || kind == 'u') && (*itemsize == 1 || *itemsize == 2 || *itemsize == 4)));
  if (!known)
    bad("unsupported dtype " + dtype_name(kind, size) + " ('" + descr +
        "'); volumes are float32, float64, int8, int16, int32, uint8, uint16 or uint32");
  if (order == ">" && *itemsize > 1) bad("big-endian data");
  npy_header out;
  out.kind = kind;
  out.itemsize = int(*itemsize);
  if (std::regex_search(h, m, fortran)) bad("Fortran order (save it C-contiguous)");
  if (!std::regex_search(h, m, shape3))
    bad("shape is not 3-D");
  const std::string shape_text = "(" + m[1].str() + ", " + m[2].str() + ", " + m[3].str() + ")";
  // The data size in 64 bits, refusing anything past 2^62 bytes (no wrap).
  std::uint64_t total = std::uint64_t(out.itemsize);
  for (int a = 0; a < 3; ++a) {
    const std::optional<std::int64_t> n = decimal(m[std::size_t(a) + 1]);
    if (!n || (*n != 0 && total > (std::uint64_t(1) << 62) / std::uint64_t(*n)))
      bad("shape " + shape_text + " is too large (more than 2^62 bytes of data)");
    out.shape[std::size_t(a)] = *n;
    total *= std::uint64_t(*n);
  }
  out.data_offset = start + header_len;
  out.data_bytes = total;
  return out;
}

// Throws "truncated data" unless `available` bytes (the file's, or the
// archive member's, size) hold the header and all the data it claims.
inline void check_npy_size(const npy_header& h, std::uint64_t available, const std::string& path) {
  if (available >= h.data_offset && available - h.data_offset >= h.data_bytes) return;
  const std::uint64_t have = available > h.data_offset ? available - h.data_offset : 0;
  throw dsh::error(-1, "volume", path,
                   "truncated data: the header claims " + std::to_string(h.shape[0]) + " x " + std::to_string(h.shape[1]) +
                       " x " + std::to_string(h.shape[2]) + " voxels of " + std::to_string(h.itemsize) + " bytes (" +
                       std::to_string(h.data_bytes) + " bytes), but only " + std::to_string(have) + " follow the header");
}

inline float convert_one(const unsigned char* p, char kind, int itemsize) {
  switch (kind) {
    case 'f':
      if (itemsize == 4) { float v; std::memcpy(&v, p, 4); return v; }
      { double v; std::memcpy(&v, p, 8); return float(v); }
    case 'i':
      if (itemsize == 1) return float(std::int8_t(p[0]));
      if (itemsize == 2) { std::int16_t v; std::memcpy(&v, p, 2); return float(v); }
      { std::int32_t v; std::memcpy(&v, p, 4); return float(v); }
    default:
      if (itemsize == 1) return float(p[0]);
      if (itemsize == 2) { std::uint16_t v; std::memcpy(&v, p, 2); return float(v); }
      { std::uint32_t v; std::memcpy(&v, p, 4); return float(v); }
  }
}

// Copies voxels [lo, hi] out of a whole (z, y, x) array in memory.
inline block_data crop(const unsigned char* data, const std::array<std::int64_t, 3>& shape, char kind, int itemsize,
                       const std::array<std::int64_t, 3>& lo, const std::array<std::int64_t, 3>& hi, std::int64_t z_offset = 0) {
  block_data b;
  b.origin = lo;
  for (int a = 0; a < 3; ++a) b.dims[std::size_t(a)] = hi[std::size_t(a)] - lo[std::size_t(a)] + 1;
  b.values.resize(std::size_t(b.dims[0] * b.dims[1] * b.dims[2]));
  std::size_t i = 0;
  for (std::int64_t z = lo[0]; z <= hi[0]; ++z)
    for (std::int64_t y = lo[1]; y <= hi[1]; ++y) {
      const unsigned char* row = data + std::size_t((((z - z_offset) * shape[1] + y) * shape[2] + lo[2]) * itemsize);
      for (std::int64_t x = lo[2]; x <= hi[2]; ++x, row += itemsize) b.values[i++] = convert_one(row, kind, itemsize);
    }
  return b;
}

// The .npy array inside a .npz archive, checked against its header: the
// member is read in chunks, so memory follows the bytes really stored, not
// the sizes the archive or the header claim.
inline std::string read_npz_member(const std::string& path, npy_header* header = nullptr) {
  int err = 0;
  std::unique_ptr<zip_t, decltype(&zip_close)> z(zip_open(path.c_str(), ZIP_RDONLY, &err), &zip_close);
  if (!z) throw dsh::error(-1, "volume", path, "cannot open as a zip (.npz) archive");
  zip_int64_t index = zip_name_locate(z.get(), "volume.npy", 0);
  if (index < 0) {
    for (zip_int64_t i = 0; i < zip_get_num_entries(z.get(), 0); ++i)
      if (ends_with(zip_get_name(z.get(), zip_uint64_t(i), 0), ".npy")) {
        index = i;
        break;
      }
  }
  if (index < 0) throw dsh::error(-1, "volume", path, "the .npz holds no .npy array");
  std::unique_ptr<zip_file_t, decltype(&zip_fclose)> f(zip_fopen_index(z.get(), zip_uint64_t(index), 0), &zip_fclose);
  if (!f) throw dsh::error(-1, "volume", path, "cannot read its array");
  std::string bytes;
  // Reads until `want` bytes are in (or the member ends); false on a read error.
  auto read_to = [&](std::uint64_t want) {
    constexpr std::size_t chunk = std::size_t(1) << 20;
    while (bytes.size() < want) {
      const std::size_t old = bytes.size();
      const std::size_t n = std::size_t(std::min<std::uint64_t>(chunk, want - old));
      bytes.resize(old + n);
      const zip_int64_t got = zip_fread(f.get(), bytes.data() + old, n);
      if (got < 0) return false;
      bytes.resize(old + std::size_t(got));
      if (got == 0) break;
    }
    return true;
  };
  if (!read_to(4096)) throw dsh::error(-1, "volume", path, "cannot read its array (corrupt archive)");
  const npy_header h = parse_npy_header(bytes, path);
  if (!read_to(h.data_offset + h.data_bytes)) throw dsh::error(-1, "volume", path, "cannot read its array (corrupt archive)");
  check_npy_size(h, bytes.size(), path);
  if (header) *header = h;
  return bytes;
}

// NIfTI's own messages go to stderr on every rank; dsh-render reports one line.
inline void quiet_nifti() { nifti_set_debug_level(0); }

struct nifti_handle {
  nifti_image* image = nullptr;
  ~nifti_handle() {
    if (image) nifti_image_free(image);
  }
};

inline void nifti_kind(int datatype, char& kind, int& itemsize, const std::string& path) {
  switch (datatype) {
    case DT_UINT8: kind = 'u'; itemsize = 1; return;
    case DT_INT8: kind = 'i'; itemsize = 1; return;
    case DT_INT16: kind = 'i'; itemsize = 2; return;
    case DT_UINT16: kind = 'u'; itemsize = 2; return;
    case DT_INT32: kind = 'i'; itemsize = 4; return;
    case DT_UINT32: kind = 'u'; itemsize = 4; return;
    case DT_FLOAT32: kind = 'f'; itemsize = 4; return;
    case DT_FLOAT64: kind = 'f'; itemsize = 8; return;
    default: throw dsh::error(-1, "volume", path, "unsupported NIfTI datatype " + std::to_string(datatype));
  }
}

// The size of a file in bytes (0 if it cannot be read: the callers then
// report truncated data or fail to open it).
inline std::uint64_t file_size(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t n = std::filesystem::file_size(path, ec);
  return ec ? 0 : std::uint64_t(n);
}

// The first 4 KiB of a .npy file (its header is at most that long here).
inline std::string read_npy_head(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw dsh::error(-1, "volume", path, "cannot open for reading");
  std::string head(4096, '\0');
  in.read(head.data(), std::streamsize(head.size()));
  head.resize(std::size_t(in.gcount()));
  return head;
}

// Voxels [lo, hi] of the first volume of a NIfTI image whose header is read,
// read row by row from its data file (.nii or .nii.gz; gzip streams seek by
// decompressing): memory follows the voxels of the block really stored, never
// the sizes the header claims (niftilib's own loader allocates those first).
// Throws "truncated data" if the file ends before the block does.
inline block_data read_nifti_block(const nifti_image& im, int itemsize, char kind, const std::array<std::int64_t, 3>& lo,
                                   const std::array<std::int64_t, 3>& hi, const std::string& path) {
  struct znz_closer {
    znzFile f;
    ~znz_closer() {
      if (f) znzclose(f);
    }
  } in{znzopen(im.iname, "rb", nifti_is_gzfile(im.iname))};
  if (!in.f) throw dsh::error(-1, "volume", path, "cannot open its data (" + std::string(im.iname ? im.iname : "") + ")");
  // The shape's size in 64 bits, refusing anything past 2^62 bytes (no wrap
  // in the offsets below).
  std::uint64_t total = std::uint64_t(itemsize);
  for (const std::int64_t n : {im.nx, im.ny, im.nz})
    if (n < 0 || (n != 0 && total > (std::uint64_t(1) << 62) / std::uint64_t(n)))
      throw dsh::error(-1, "volume", path,
                       "shape " + std::to_string(im.nz) + " x " + std::to_string(im.ny) + " x " + std::to_string(im.nx) +
                           " is too large (more than 2^62 bytes of data)");
    else
      total *= std::uint64_t(n);
  const bool swap = itemsize > 1 && im.byteorder != nifti_short_order();
  const std::uint64_t item = std::uint64_t(itemsize), row_bytes = std::uint64_t(im.nx) * item;
  block_data b;
  b.origin = lo;
  for (std::size_t a = 0; a < 3; ++a) b.dims[a] = hi[a] - lo[a] + 1;
  // Room for the block up front (a real block is read without reallocating),
  // but no more than 2^24 voxels before any is read: past that, memory grows
  // with the voxels the file really holds.
  b.values.reserve(std::size_t(std::min<std::uint64_t>(
      std::uint64_t(b.dims[0]) * std::uint64_t(b.dims[1]) * std::uint64_t(b.dims[2]), std::uint64_t(1) << 24)));
  // A row of the block is read in pieces of at most 2^18 voxels.
  const std::int64_t piece = std::min<std::int64_t>(b.dims[2], std::int64_t(1) << 18);
  std::vector<unsigned char> bytes(std::size_t(piece) * std::size_t(itemsize));
  for (std::int64_t z = lo[0]; z <= hi[0]; ++z)
    for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
      for (std::int64_t x = lo[2]; x <= hi[2]; x += piece) {
        const std::int64_t count = std::min(piece, hi[2] + 1 - x);
        const std::size_t want = std::size_t(count) * std::size_t(itemsize);
        const std::uint64_t at = (std::uint64_t(z) * std::uint64_t(im.ny) + std::uint64_t(y)) * row_bytes + std::uint64_t(x) * item;
        if (znzseek(in.f, znz_off_t(std::uint64_t(im.iname_offset) + at), SEEK_SET) < 0 ||
            znzread(bytes.data(), 1, want, in.f) != want)
          throw dsh::error(-1, "volume", path,
                           "truncated data: the header claims " + std::to_string(im.nz) + " x " + std::to_string(im.ny) +
                               " x " + std::to_string(im.nx) + " voxels of " + std::to_string(itemsize) +
                               " bytes, but the data ends before voxel (z " + std::to_string(z) + ", y " + std::to_string(y) +
                               ", x " + std::to_string(x) + ")");
        if (swap) nifti_swap_Nbytes(count, itemsize, bytes.data());
        for (std::size_t i = 0; i < std::size_t(count); ++i)
          b.values.push_back(convert_one(bytes.data() + i * std::size_t(itemsize), kind, itemsize));
      }
  return b;
}

}  // namespace detail

inline volume_info read_info(const std::string& path) {
  volume_info v;
  if (detail::ends_with(path, ".npy")) {
    const detail::npy_header h = detail::parse_npy_header(detail::read_npy_head(path), path);
    detail::check_npy_size(h, detail::file_size(path), path);
    v.shape = h.shape;
  } else if (detail::ends_with(path, ".npz")) {
    detail::npy_header h;
    (void)detail::read_npz_member(path, &h);
    v.shape = h.shape;
  } else if (detail::ends_with(path, ".nii") || detail::ends_with(path, ".nii.gz")) {
    detail::quiet_nifti();
    detail::nifti_handle h;
    h.image = nifti_image_read(path.c_str(), 0);
    if (!h.image) throw dsh::error(-1, "volume", path, "cannot read as NIfTI");
    v.shape = {h.image->nz, h.image->ny, h.image->nx};
    v.spacing = spacing3{std::fabs(double(h.image->dx)), std::fabs(double(h.image->dy)), std::fabs(double(h.image->dz))};
  } else {
    throw dsh::error(-1, "volume", path, "unknown format (expected .npy, .npz, .nii or .nii.gz)");
  }
  return v;
}

// Voxels [lo, hi] (inclusive, (z, y, x)) of the volume in path, as float.
inline block_data read_block(const std::string& path, const std::array<std::int64_t, 3>& lo,
                             const std::array<std::int64_t, 3>& hi) {
  if (detail::ends_with(path, ".npy")) {
    const detail::npy_header h = detail::parse_npy_header(detail::read_npy_head(path), path);
    // Before allocating: the file must hold what the header claims.
    detail::check_npy_size(h, detail::file_size(path), path);
    const std::int64_t slice = h.shape[1] * h.shape[2] * h.itemsize;
    std::vector<unsigned char> slab(std::size_t((hi[0] - lo[0] + 1) * slice));
    std::ifstream in(path, std::ios::binary);
    if (!in) throw dsh::error(-1, "volume", path, "cannot open for reading");
    in.seekg(std::streamoff(h.data_offset + std::size_t(lo[0] * slice)));
    in.read(reinterpret_cast<char*>(slab.data()), std::streamsize(slab.size()));
    if (in.gcount() != std::streamsize(slab.size())) throw dsh::error(-1, "volume", path, "truncated data");
    return detail::crop(slab.data(), h.shape, h.kind, h.itemsize, lo, hi, lo[0]);
  }
  if (detail::ends_with(path, ".npz")) {
    detail::npy_header h;
    const std::string bytes = detail::read_npz_member(path, &h);
    return detail::crop(reinterpret_cast<const unsigned char*>(bytes.data()) + h.data_offset, h.shape, h.kind,
                        h.itemsize, lo, hi);
  }
  detail::quiet_nifti();
  detail::nifti_handle h;
  h.image = nifti_image_read(path.c_str(), 0);  // the header only: niftilib would allocate what it claims
  if (!h.image) throw dsh::error(-1, "volume", path, "cannot read as NIfTI");
  char kind;
  int itemsize;
  detail::nifti_kind(h.image->datatype, kind, itemsize, path);
  block_data b = detail::read_nifti_block(*h.image, itemsize, kind, lo, hi, path);
  if (h.image->scl_slope != 0 && (h.image->scl_slope != 1 || h.image->scl_inter != 0))
    for (float& v : b.values) v = float(double(v) * h.image->scl_slope + h.image->scl_inter);
  return b;
}

}  // namespace dsh_render
