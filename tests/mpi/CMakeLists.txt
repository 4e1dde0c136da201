# MPI tests: plain programs (no test framework) so that the very same sources
# build with Open MPI here and with SimGrid's smpicxx (DSH_SMPI=ON).
set(DSH_MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;PRTE_MCA_rmaps_default_mapping_policy=:oversubscribe")

add_executable(dsh-test-mpi-compositor test_compositor.cpp)
add_executable(dsh-test-mpi-errors test_errors.cpp)
# The frames test calls the compositor through its instances compiled once
# (DSH_EXTERN_COMPOSITOR, compositor_instances.cpp), as a renderer of many
# files would: every frame, format and error it checks goes through them.
add_executable(dsh-test-mpi-frames test_frames.cpp compositor_instances.cpp)
target_compile_definitions(dsh-test-mpi-frames PRIVATE DSH_EXTERN_COMPOSITOR)
# The no-deadlock test sends with MPI_Issend (DSH_MPI_SYNCHRONOUS_SENDS): no
# frame may depend on MPI buffering its messages.
add_executable(dsh-test-mpi-no-deadlock test_no_deadlock.cpp compositor_instances.cpp)
target_compile_definitions(dsh-test-mpi-no-deadlock PRIVATE DSH_EXTERN_COMPOSITOR DSH_MPI_SYNCHRONOUS_SENDS)
foreach(t dsh-test-mpi-compositor dsh-test-mpi-errors dsh-test-mpi-frames dsh-test-mpi-no-deadlock)
  target_link_libraries(${t} PRIVATE dsh::mpi dsh_warnings)
endforeach()

if(DSH_SMPI)
  # Simulated clusters: the paper's (Myrinet-2000) and a modern one.
  set(PLATFORMS ${PROJECT_SOURCE_DIR}/examples/bench/platforms)
  # The compositor test runs at 64 simulated ranks only: since the ranks
  # exchange tight rects point to point, its random overlapping layouts
  # (every rank in every tile: n - 1 messages per rank per frame) ran past
  # 15 minutes at 256 (an open item of the overhead issue). The error tests
  # still run at 64 and 256.
  foreach(np 64 256)
    if(np EQUAL 64)
    add_test(NAME "smpi: compositor n=${np} (paper cluster)"
             COMMAND ${DSH_SMPIRUN} -np ${np} -platform ${PLATFORMS}/paper-myrinet2000.xml
                     -hostfile ${PLATFORMS}/hosts-paper.txt --cfg=smpi/host-speed:1Gf
                     --cfg=smpi/simulate-computation:no --cfg=smpi/coll-selector:mpich --log=root.thres:critical
                     $<TARGET_FILE:dsh-test-mpi-compositor> 1 48 0)
    set_tests_properties("smpi: compositor n=${np} (paper cluster)" PROPERTIES TIMEOUT 900 ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}")
    endif()
    add_test(NAME "smpi: errors n=${np} (modern cluster)"
             COMMAND ${DSH_SMPIRUN} -np ${np} -platform ${PLATFORMS}/modern-100g.xml
                     -hostfile ${PLATFORMS}/hosts-modern.txt --cfg=smpi/host-speed:1Gf
                     --cfg=smpi/simulate-computation:no --cfg=smpi/coll-selector:mpich --log=root.thres:critical
                     $<TARGET_FILE:dsh-test-mpi-errors>)
    set_tests_properties("smpi: errors n=${np} (modern cluster)"
                         PROPERTIES TIMEOUT 900 ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}")
  endforeach()
else()
  # Zero heap allocations per steady-state frame (operator new counted; not
  # under SimGrid, whose runtime shares the process's allocator).
  add_executable(dsh-test-mpi-allocations test_allocations.cpp)
  target_link_libraries(dsh-test-mpi-allocations PRIVATE dsh::mpi dsh_warnings)
  foreach(np 1 2 3 4)
    add_test(NAME "mpi: a steady-state frame allocates nothing n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:dsh-test-mpi-allocations> ${MPIEXEC_POSTFLAGS})
    set_tests_properties("mpi: a steady-state frame allocates nothing n=${np}" PROPERTIES TIMEOUT 120
                         ENVIRONMENT "${DSH_MPI_ENV}")
  endforeach()
  # The z-buffer (colour + depth pixels, unordered schedules) through the MPI exchange engine and dsh::mpi::zbuffer_compositor.
  add_executable(dsh-test-mpi-zbuffer test_zbuffer.cpp)
  target_link_libraries(dsh-test-mpi-zbuffer PRIVATE dsh::mpi dsh_warnings)
  foreach(np 1 2 3 4 5)
    add_test(NAME "mpi: z-buffer exchange and compositor, every method, gathered and distributed, bad input, n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:dsh-test-mpi-zbuffer> ${MPIEXEC_POSTFLAGS})
    set_tests_properties("mpi: z-buffer exchange and compositor, every method, gathered and distributed, bad input, n=${np}" PROPERTIES TIMEOUT 300
                         ENVIRONMENT "${DSH_MPI_ENV}")
  endforeach()
  # The pixel check: no bad pixel gets past it, on any method, format or
  # result kind, and every rank names each bad rank's first bad pixel.
  add_executable(dsh-test-mpi-pixel-check test_pixel_check.cpp)
  target_link_libraries(dsh-test-mpi-pixel-check PRIVATE dsh::mpi dsh_warnings)
  foreach(np 1 2 3 5)
    add_test(NAME "mpi: every bad pixel found, wherever it is, the same error everywhere n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:dsh-test-mpi-pixel-check> ${MPIEXEC_POSTFLAGS})
    set_tests_properties("mpi: every bad pixel found, wherever it is, the same error everywhere n=${np}" PROPERTIES
                         TIMEOUT 300 ENVIRONMENT "${DSH_MPI_ENV}")
  endforeach()
  # dsh's compositor under dsh::testing's MPI property (as another project would check theirs).
  if(TARGET dsh::testing)
    add_executable(dsh-test-mpi-property test_property.cpp)
    target_link_libraries(dsh-test-mpi-property PRIVATE dsh::mpi dsh::testing dsh_warnings)
    foreach(np 1 2 3 5 8)
      add_test(NAME "mpi: dsh::testing's MPI property on dsh's compositor, every method, n=${np}"
               COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                       $<TARGET_FILE:dsh-test-mpi-property> ${MPIEXEC_POSTFLAGS})
      set_tests_properties("mpi: dsh::testing's MPI property on dsh's compositor, every method, n=${np}" PROPERTIES
                           TIMEOUT 600 ENVIRONMENT "${DSH_MPI_ENV};RC_PARAMS=max_success=40")
    endforeach()
  endif()
  foreach(np 1 2 3 4 5 6 7 8)
    add_test(NAME "mpi: compositor n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:dsh-test-mpi-compositor> ${MPIEXEC_POSTFLAGS})
    add_test(NAME "mpi: bad input on one rank, same error everywhere n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:dsh-test-mpi-errors> ${MPIEXEC_POSTFLAGS})
    set_tests_properties("mpi: compositor n=${np}" PROPERTIES TIMEOUT 600 ENVIRONMENT "${DSH_MPI_ENV}")
    if(np LESS_EQUAL 5)
      add_test(NAME "mpi: frames, formats, toy method and operator n=${np}"
               COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                       $<TARGET_FILE:dsh-test-mpi-frames> ${MPIEXEC_POSTFLAGS})
      set_tests_properties("mpi: frames, formats, toy method and operator n=${np}" PROPERTIES TIMEOUT 600
                           ENVIRONMENT "${DSH_MPI_ENV}")
    endif()
    set_tests_properties("mpi: bad input on one rank, same error everywhere n=${np}" PROPERTIES TIMEOUT 30
                         ENVIRONMENT "${DSH_MPI_ENV}")
    if(np GREATER_EQUAL 3)
      add_test(NAME "mpi: large messages in varying arrival orders, no hang n=${np}"
               COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
                       $<TARGET_FILE:dsh-test-mpi-no-deadlock> ${MPIEXEC_POSTFLAGS})
      set_tests_properties("mpi: large messages in varying arrival orders, no hang n=${np}" PROPERTIES TIMEOUT 120
                           ENVIRONMENT "${DSH_MPI_ENV}")
    endif()
  endforeach()
endif()

# Hostile input to the MPI layer (issue 10): large messages in chunks, pieces
# too large for the wire format, schedules that differ between ranks, a rank
# that cannot allocate its buffers (under `ulimit -v`, via mpiexec's MPMD
# syntax), reproducible automatic tiles. Each case has a timeout: a hang fails.
# Real processes only (address-space limits, zero pages, MPMD launches).
if(NOT DSH_SMPI)
  add_executable(dsh-test-mpi-hostile test_hostile.cpp)
  add_executable(dsh-test-mpi-large large_screen.cpp)
  foreach(t dsh-test-mpi-hostile dsh-test-mpi-large)
    target_link_libraries(${t} PRIVATE dsh::mpi dsh_warnings)
  endforeach()
  set(DSH_HOSTILE $<TARGET_FILE:dsh-test-mpi-hostile>)
  foreach(np 1 2 3 5)
    add_test(NAME "mpi hostile: messages in chunks, every method x wire x encoding n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS} ${DSH_HOSTILE} chunks)
    add_test(NAME "mpi hostile: schedules differ between ranks, same error everywhere n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS} ${DSH_HOSTILE} mismatch)
    add_test(NAME "mpi hostile: automatic tiles with a given cost model n=${np}"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS} ${DSH_HOSTILE} cost-model)
    set_tests_properties("mpi hostile: messages in chunks, every method x wire x encoding n=${np}"
                         "mpi hostile: schedules differ between ranks, same error everywhere n=${np}"
                         "mpi hostile: automatic tiles with a given cost model n=${np}"
                         PROPERTIES TIMEOUT 300 LABELS "hostile;mpi" ENVIRONMENT "${DSH_MPI_ENV}")
  endforeach()
  # The 12000^2 run (2.3 GB messages) is too heavy for ctest; this runs the
  # same program on a small screen with small chunks.
  foreach(method tree dsh-rf)
    add_test(NAME "mpi hostile: whole-screen messages in chunks (${method}, 1024^2, 64 KiB chunks) n=2"
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:dsh-test-mpi-large> 1024 1024 ${method} 65536)
    set_tests_properties("mpi hostile: whole-screen messages in chunks (${method}, 1024^2, 64 KiB chunks) n=2"
                         PROPERTIES TIMEOUT 120 LABELS "hostile;mpi" ENVIRONMENT "${DSH_MPI_ENV}")
  endforeach()
  add_test(NAME "mpi hostile: a piece over 2^32 bytes, same error before any allocation n=2"
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS} ${DSH_HOSTILE} pieces)
  # Rank 1 (the root) under an address-space limit. 16384^2: a 4 GiB working
  # buffer, which 2 GiB cannot hold; 8192^2 with direct send over 3x1 tiles: the
  # 1 GiB buffer fits in 1.6 GiB, the 0.7 GiB gather buffers besides it do not.
  set(DSH_LIMITED sh -c "ulimit -v $1 && shift && exec \"$@\"" sh)
  add_test(NAME "mpi hostile: working buffer out of memory on one rank (ulimit -v), n=3"
           COMMAND ${MPIEXEC_EXECUTABLE} -n 1 ${DSH_HOSTILE} alloc 16384 16384 dsh-rf rgba32f "working buffer"
                   : -n 1 ${DSH_LIMITED} 2097152 ${DSH_HOSTILE} alloc 16384 16384 dsh-rf rgba32f "working buffer"
                   : -n 1 ${DSH_HOSTILE} alloc 16384 16384 dsh-rf rgba32f "working buffer")
  add_test(NAME "mpi hostile: gather buffers out of memory on one rank (ulimit -v), n=3"
           COMMAND ${MPIEXEC_EXECUTABLE} -n 1 ${DSH_HOSTILE} alloc 8192 8192 direct rgba16f "gather buffers"
                   : -n 1 ${DSH_LIMITED} 1677722 ${DSH_HOSTILE} alloc 8192 8192 direct rgba16f "gather buffers"
                   : -n 1 ${DSH_HOSTILE} alloc 8192 8192 direct rgba16f "gather buffers")
  set_tests_properties("mpi hostile: a piece over 2^32 bytes, same error before any allocation n=2"
                       "mpi hostile: working buffer out of memory on one rank (ulimit -v), n=3"
                       "mpi hostile: gather buffers out of memory on one rank (ulimit -v), n=3"
                       PROPERTIES TIMEOUT 120 LABELS "hostile;mpi" ENVIRONMENT "${DSH_MPI_ENV}")
endif()

# dsh-render: --cost-model makes --tiles auto reproducible; a rank that cannot
# allocate its partial image (under `ulimit -v`) stops every rank with the same error.
if(TARGET dsh-render AND Python3_EXECUTABLE)
  add_test(NAME "mpi hostile: dsh-render with a given cost model, and out of memory on one rank (pytest)"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test_render_hostile.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("mpi hostile: dsh-render with a given cost model, and out of memory on one rank (pytest)"
                       PROPERTIES TIMEOUT 300 LABELS "hostile;mpi"
                       ENVIRONMENT "DSH_RENDER=$<TARGET_FILE:dsh-render>;MPIEXEC=${MPIEXEC_EXECUTABLE}")
endif()
