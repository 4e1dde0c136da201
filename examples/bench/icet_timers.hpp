// icet_timers.hpp — IceT's compute for one frame, as dsh's benchmarks report
// it: the sum of IceT's own timers of the phases that work on pixels
// (reading and writing buffers, compressing, which is also its activity
// test, interlacing, blending). dsh's compute is its frame less its MPI
// waits, which also counts its bookkeeping. Include after <IceT.h>.
#pragma once

#include <IceT.h>

inline double icet_pixel_seconds() {
  double total = 0;
  for (const IceTEnum timer : {ICET_BUFFER_READ_TIME, ICET_BUFFER_WRITE_TIME, ICET_COMPRESS_TIME, ICET_INTERLACE_TIME,
                               ICET_BLEND_TIME}) {
    IceTDouble seconds = 0;
    icetGetDoublev(timer, &seconds);
    total += double(seconds);
  }
  return total;
}
