// dsh/testing/mpi.hpp — the compositor property of check_compositor.hpp for
// an MPI compositor, run on every rank of a communicator.
//
//   bool ok = dsh::testing::check_mpi_compositor<dsh::rgba32f>(MPI_COMM_WORLD, "my binary swap",
//       [](MPI_Comm comm, const dsh::layout& l, const dsh::image<dsh::rgba32f>& mine) {
//         return my_binary_swap(comm, l, mine);  // on rank 0: the whole screen
//       });
//
// Collective: every rank calls it, and every rank returns the same verdict.
// Cases are generated and shrunk on rank 0 by rapidcheck (which prints the
// report there) and broadcast: each case is a layout with one rank per
// process of comm and each rank's partial image (exactly over its rect).
// Every rank then calls f, collectively; f returns the whole-screen composite
// on rank 0 (other ranks' return values are ignored). A rank whose f throws
// reports it, and the verdict (pass, or the lowest failing rank's message) is
// agreed on every rank before rank 0 looks at pixels, so a failure anywhere
// ends the case everywhere and the shrink loop never hangs — provided f
// itself does not leave some ranks inside a collective call (an f that
// throws on one rank before a collective the others enter cannot be rescued
// by any test harness). Deep stacks are left to the serial property.
// Needs <mpi.h>: link MPI (MPI::MPI_CXX, or dsh::mpi) beside dsh::testing.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "dsh/testing/check_compositor.hpp"

namespace dsh::testing {

namespace detail {

template <class T>
void put(std::vector<char>& out, const T& v) {
  const char* p = reinterpret_cast<const char*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}
template <class T>
T take(const std::vector<char>& in, std::size_t& at) {
  T v;
  std::memcpy(&v, in.data() + at, sizeof(T));
  at += sizeof(T);
  return v;
}

template <pixel_format P>
std::vector<char> pack(const compositor_case<P>& c) {
  std::vector<char> out;
  put(out, c.l.width);
  put(out, c.l.height);
  put(out, c.l.size());
  for (int q = 0; q < c.l.size(); ++q) {
    const rect& r = c.l.rects[std::size_t(q)];
    put(out, r.x0), put(out, r.y0), put(out, r.x1), put(out, r.y1), put(out, c.l.order[std::size_t(q)]);
  }
  for (const image<P>& img : c.partials)
    for (const P& p : img.pixels()) put(out, p);
  return out;
}

template <pixel_format P>
compositor_case<P> unpack(const std::vector<char>& in) {
  compositor_case<P> c;
  std::size_t at = 0;
  c.l.width = take<int>(in, at);
  c.l.height = take<int>(in, at);
  const int n = take<int>(in, at);
  for (int q = 0; q < n; ++q) {
    rect r;
    r.x0 = take<int>(in, at), r.y0 = take<int>(in, at), r.x1 = take<int>(in, at), r.y1 = take<int>(in, at);
    c.l.rects.push_back(r);
    c.l.order.push_back(take<int>(in, at));
  }
  for (int q = 0; q < n; ++q) {
    image<P> img(c.l.rects[std::size_t(q)]);
    for (P& p : img.pixels()) p = take<P>(in, at);
    c.partials.push_back(std::move(img));
  }
  return c;
}

inline void bcast_bytes(std::vector<char>& bytes, MPI_Comm comm) {
  long long size = static_cast<long long>(bytes.size());
  MPI_Bcast(&size, 1, MPI_LONG_LONG, 0, comm);
  bytes.resize(std::size_t(size));
  for (long long done = 0; done < size;) {  // in pieces that fit MPI's int count
    const int count = int(std::min<long long>(size - done, 1 << 30));
    MPI_Bcast(bytes.data() + done, count, MPI_CHAR, 0, comm);
    done += count;
  }
}

// Runs f on this rank and agrees on the outcome: "" on every rank when every
// rank's f returned, else the lowest failing rank's message (in full on rank
// 0, which reports it; the other ranks need only know that a rank failed).
template <pixel_format P, class F>
std::string run_case(MPI_Comm comm, const compositor_case<P>& c, F& f, image<P>& result) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  std::string why;
  try {
    result = f(comm, c.l, c.partials[std::size_t(me)]);
  } catch (const std::exception& e) {
    why = e.what();
    if (why.empty()) why = "an exception without a message";
  } catch (...) {
    why = "an exception that is not a std::exception";
  }
  // The lowest failing rank (none: every rank's f returned).
  constexpr int none = 1 << 30;
  const int key = why.empty() ? none : me;
  int lowest = none;
  MPI_Allreduce(&key, &lowest, 1, MPI_INT, MPI_MIN, comm);
  if (lowest == none) return "";
  if (lowest != 0) {
    if (me == lowest) {
      const int len = int(why.size());
      MPI_Send(&len, 1, MPI_INT, 0, 0, comm);
      MPI_Send(why.data(), len, MPI_CHAR, 0, 0, comm);
    } else if (me == 0) {
      int len = 0;
      MPI_Recv(&len, 1, MPI_INT, lowest, 0, comm, MPI_STATUS_IGNORE);
      why.assign(std::size_t(len), '\0');
      MPI_Recv(why.data(), len, MPI_CHAR, lowest, 0, comm, MPI_STATUS_IGNORE);
    }
  }
  return "rank " + std::to_string(lowest) + "'s compositor threw: " + why;
}

}  // namespace detail

// f(MPI_Comm, const layout&, const image<P>& this rank's partial) -> image<P>.
template <pixel_format P, class F>
bool check_mpi_compositor(MPI_Comm comm, const std::string& description, F f, check_options o = {}) {
  int me = 0, n = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &n);
  o.deep_stacks = false;
  int verdict = 0;
  if (me == 0) {
    const tolerance_fn tolerance = o.tolerance ? o.tolerance : default_tolerance<P>();
    const bool ok = rc::check(description + " (" + std::to_string(n) + (n == 1 ? " rank)" : " ranks)"), [&] {
      const compositor_case<P> c = *gen_case<P>(o, n);
      RC_TAG(c.kind);
      int command = 1;
      MPI_Bcast(&command, 1, MPI_INT, 0, comm);
      std::vector<char> bytes = detail::pack(c);
      detail::bcast_bytes(bytes, comm);
      image<P> result;
      const std::string why = detail::run_case(comm, c, f, result);
      if (!why.empty()) RC_FAIL("layout: " + layout_text(c.l) + "\n" + why);
      if (const auto m = compare_with_front_to_back<P>(c.l, c.partials, result, tolerance)) RC_FAIL(to_text(*m, c.l));
    });
    verdict = ok ? 1 : 0;
    int command = 0;
    MPI_Bcast(&command, 1, MPI_INT, 0, comm);
  } else {
    for (;;) {
      int command = 0;
      MPI_Bcast(&command, 1, MPI_INT, 0, comm);
      if (command == 0) break;
      std::vector<char> bytes;
      detail::bcast_bytes(bytes, comm);
      const compositor_case<P> c = detail::unpack<P>(bytes);
      image<P> result;
      (void)detail::run_case(comm, c, f, result);
    }
  }
  MPI_Bcast(&verdict, 1, MPI_INT, 0, comm);
  return verdict == 1;
}

}  // namespace dsh::testing
