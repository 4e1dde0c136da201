// dsh's own MPI compositor under dsh::testing's MPI property (as a renderer
// team would check theirs, examples/06-property-ci): every method, float
// throughout and the native 8-bit path, on random layouts with one rank per
// process and random partials with the hard cases. Exit 0 when every
// property held. RC_PARAMS sets the number of cases per property.
#include <mpi.h>

#include <algorithm>
#include <string>

#include "dsh/mpi/compositor.hpp"
#include "dsh/testing/mpi.hpp"

namespace {

template <dsh::pixel_format P>
bool check(const dsh::strategy& m, dsh::format wire, const std::string& name) {
  return dsh::testing::check_mpi_compositor<P>(
      MPI_COMM_WORLD, "dsh::mpi::compositor, " + std::string(m.name) + ", " + name,
      [&m, wire](MPI_Comm comm, const dsh::layout& l, const dsh::image<P>& mine) {
        int me = 0;
        MPI_Comm_rank(comm, &me);
        dsh::mpi::compositor c(comm, {.method = m,
                                      .tiles = {std::min(4, l.width), std::min(3, l.height)},
                                      .wire = wire,
                                      .result = dsh::mpi::result::gather(0),
                                      .width = l.width,
                                      .height = l.height,
                                      .final_format = dsh::format_of<P>()});
        const dsh::mpi::frame f = c.composite(mine.const_view(), l.order[std::size_t(me)]);
        return me == 0 ? f.final_image.template as<P>() : dsh::image<P>();
      },
      {.max_ranks = 8, .max_side = 24, .tolerance = {}, .hard_cases = true, .deep_stacks = false, .max_deep_ranks = 0});
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  bool ok = true;
  for (const dsh::strategy& m : dsh::strategies) {
    ok = check<dsh::rgba32f>(m, dsh::format::rgba32f, "rgba32f") && ok;
    ok = check<dsh::rgba8>(m, dsh::format::rgba8, "rgba8 throughout") && ok;
  }
  MPI_Finalize();
  return ok ? 0 : 1;
}
