# MPI tests: plain programs (no test framework) so that the very same sources
# build with Open MPI here and with SimGrid's smpicxx (DSH_SMPI=ON).
set(DSH_MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;PRTE_MCA_rmaps_default_mapping_policy=:oversubscribe")

add_executable(dsh-test-mpi-compositor test_compositor.cpp)
add_executable(dsh-test-mpi-errors test_errors.cpp)
add_executable(dsh-test-mpi-frames test_frames.cpp)
foreach(t dsh-test-mpi-compositor dsh-test-mpi-errors dsh-test-mpi-frames)
  target_link_libraries(${t} PRIVATE dsh::mpi dsh_warnings)
endforeach()

if(DSH_SMPI)
  # Simulated clusters: the paper's (Myrinet-2000) and a modern one.
  set(PLATFORMS ${PROJECT_SOURCE_DIR}/examples/bench/platforms)
  foreach(np 64 256)
    add_test(NAME "smpi: compositor n=${np} (paper cluster)"
             COMMAND ${DSH_SMPIRUN} -np ${np} -platform ${PLATFORMS}/paper-myrinet2000.xml
                     -hostfile ${PLATFORMS}/hosts-paper.txt --cfg=smpi/host-speed:1Gf
                     --cfg=smpi/simulate-computation:no --cfg=smpi/coll-selector:mpich --log=root.thres:critical
                     $<TARGET_FILE:dsh-test-mpi-compositor> 1 48 0)
    add_test(NAME "smpi: errors n=${np} (modern cluster)"
             COMMAND ${DSH_SMPIRUN} -np ${np} -platform ${PLATFORMS}/modern-100g.xml
                     -hostfile ${PLATFORMS}/hosts-modern.txt --cfg=smpi/host-speed:1Gf
                     --cfg=smpi/simulate-computation:no --cfg=smpi/coll-selector:mpich --log=root.thres:critical
                     $<TARGET_FILE:dsh-test-mpi-errors>)
    set_tests_properties("smpi: compositor n=${np} (paper cluster)" "smpi: errors n=${np} (modern cluster)"
                         PROPERTIES TIMEOUT 900 ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}")
  endforeach()
else()
  foreach(np 1 2 3 4 5 7 8)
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
  endforeach()
endif()
