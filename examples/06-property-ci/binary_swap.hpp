// binary_swap.hpp — a small sort-last compositor written against MPI
// directly, as a renderer team might have one: binary swap over the ranks in
// visibility order (with a fold for n that is not a power of two), then a
// gather to rank 0. It uses nothing of dsh; dsh::testing checks it
// (property_test.cpp). Premultiplied RGBA floats, 4 per pixel, row-major.
//
// PLANTED_BUG_STAGE, when defined, swaps the blend order in that stage: the
// copy of this compositor that the example's test expects to fail.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <vector>

namespace example {

struct box {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // half-open
  [[nodiscard]] int width() const { return x1 - x0; }
  [[nodiscard]] int height() const { return y1 - y0; }
  [[nodiscard]] bool empty() const { return x1 <= x0 || y1 <= y0; }
};

// One receive the compositor did, as it did it (the schedule it ran).
struct receive_record {
  int stage, src, dst;
  box region;
  bool src_in_front;
};

// A whole-screen RGBA float buffer.
struct framebuffer {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 floats per pixel
  float* at(int x, int y) { return rgba.data() + 4 * (std::size_t(y) * std::size_t(width) + std::size_t(x)); }
};

inline std::vector<float> pack(framebuffer& f, const box& b) {
  std::vector<float> out;
  out.reserve(4 * std::size_t(std::max(0, b.width())) * std::size_t(std::max(0, b.height())));
  for (int y = b.y0; y < b.y1; ++y) out.insert(out.end(), f.at(b.x0, y), f.at(b.x1, y));
  return out;
}

// dst = front over back, where the received pixels are the front or the back.
inline void blend(framebuffer& f, const box& b, const std::vector<float>& received, bool received_in_front) {
  std::size_t i = 0;
  for (int y = b.y0; y < b.y1; ++y)
    for (int x = b.x0; x < b.x1; ++x, i += 4) {
      float* mine = f.at(x, y);
      const float* in = received.data() + i;
      const float* front = received_in_front ? in : mine;
      const float* back = received_in_front ? mine : in;
      const float t = 1 - front[3];
      float out[4];
      for (int c = 0; c < 4; ++c) out[c] = front[c] + t * back[c];
      std::copy(out, out + 4, mine);
    }
}

// position[q]: rank q's visibility position (0 = front). `mine` is this
// rank's whole-screen buffer (transparent outside what it rendered). Returns
// the whole composite on rank 0 (elsewhere: what this rank ended with);
// `log`, when given, receives this rank's receives and `owned` its final region.
inline framebuffer composite(MPI_Comm comm, const std::vector<int>& position, framebuffer mine,
                             std::vector<receive_record>* log = nullptr, box* owned = nullptr) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  std::vector<int> by_position(static_cast<std::size_t>(n));
  for (int q = 0; q < n; ++q) by_position[std::size_t(position[std::size_t(q)])] = q;
  const int my_pos = position[std::size_t(me)];
  int p2 = 1;
  while (p2 * 2 <= n) p2 *= 2;
  const int r = n - p2;  // positions 2i+1 (i < r) fold into 2i first
  const box screen{0, 0, mine.width, mine.height};
  int stage = 0;
  auto receive = [&](int src, const box& b, bool in_front) {
#ifdef PLANTED_BUG_STAGE
    if (stage == PLANTED_BUG_STAGE) in_front = !in_front;  // the planted bug
#endif
    std::vector<float> in(4 * std::size_t(b.width()) * std::size_t(b.height()));
    MPI_Recv(in.data(), int(in.size()), MPI_FLOAT, src, stage, comm, MPI_STATUS_IGNORE);
    blend(mine, b, in, in_front);
    if (log) log->push_back({stage, src, me, b, in_front});
  };
  if (r > 0) {
    if (my_pos < 2 * r && my_pos % 2 == 1) {  // folds into its front neighbour, then is done
      std::vector<float> out = pack(mine, screen);
      MPI_Send(out.data(), int(out.size()), MPI_FLOAT, by_position[std::size_t(my_pos - 1)], stage, comm);
    } else if (my_pos < 2 * r) {
      receive(by_position[std::size_t(my_pos + 1)], screen, false);
    }
    ++stage;
  }
  const bool active = my_pos >= 2 * r || my_pos % 2 == 0;
  const int v = my_pos < 2 * r ? my_pos / 2 : my_pos - r;  // index among the p2 that swap
  auto rank_of = [&](int w) { return by_position[std::size_t(w < r ? 2 * w : w + r)]; };
  box region = screen;
  for (int bit = 1; bit < p2; bit *= 2, ++stage) {
    if (!active) continue;
    const int partner = v ^ bit;
    // Halve the longer side; the lower index keeps the first half.
    box first = region, second = region;
    if (region.width() >= region.height())
      first.x1 = second.x0 = region.x0 + region.width() / 2;
    else
      first.y1 = second.y0 = region.y0 + region.height() / 2;
    const box keep = v < partner ? first : second, give = v < partner ? second : first;
    std::vector<float> out = pack(mine, give);
    MPI_Request req = MPI_REQUEST_NULL;
    if (!give.empty()) MPI_Isend(out.data(), int(out.size()), MPI_FLOAT, rank_of(partner), stage, comm, &req);
    if (!keep.empty()) receive(rank_of(partner), keep, partner < v);
    MPI_Wait(&req, MPI_STATUS_IGNORE);
    region = keep;
  }
  if (!active) region = box{};
  if (owned) *owned = region;
  // Gather every region to rank 0.
  int mine_box[4] = {region.x0, region.y0, region.x1, region.y1};
  std::vector<int> boxes(4 * std::size_t(n));
  MPI_Gather(mine_box, 4, MPI_INT, boxes.data(), 4, MPI_INT, 0, comm);
  std::vector<float> out = region.empty() ? std::vector<float>{} : pack(mine, region);
  if (me != 0) {
    if (!region.empty()) MPI_Send(out.data(), int(out.size()), MPI_FLOAT, 0, 1 << 14, comm);
    return mine;
  }
  framebuffer result{mine.width, mine.height, std::vector<float>(mine.rgba.size(), 0.0f)};
  for (int q = 0; q < n; ++q) {
    const box b{boxes[4 * std::size_t(q)], boxes[4 * std::size_t(q) + 1], boxes[4 * std::size_t(q) + 2], boxes[4 * std::size_t(q) + 3]};
    if (b.empty()) continue;
    std::vector<float> in = q == 0 ? out : std::vector<float>(4 * std::size_t(b.width()) * std::size_t(b.height()));
    if (q != 0) MPI_Recv(in.data(), int(in.size()), MPI_FLOAT, q, 1 << 14, comm, MPI_STATUS_IGNORE);
    std::size_t i = 0;
    for (int y = b.y0; y < b.y1; ++y, i += 4 * std::size_t(b.width())) std::copy_n(in.data() + i, 4 * b.width(), result.at(b.x0, y));
  }
  return result;
}

}  // namespace example
