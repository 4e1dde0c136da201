# Installs the build tree into a scratch prefix, then configures, builds and
# runs, with find_package(dsh), what a user's project does:
#   tests/cmake/consumer-base  the base package only; checks it sets nothing else
#   tests/cmake/consumer       COMPONENTS json scene mpi; a plain and an MPI program,
#                              a renderer's frame loop (consumer-renderer), and
#                              every installed header compiled on its own
#   tests/cmake/consumer-fetchcontent  dsh by FetchContent (a subproject), dsh::testing
#   the standalone examples    01-quickstart, 02-schedule, 03-mpi-minimal, and
#                              06-property-ci (COMPONENTS testing json: its property
#                              tests under ctest, with 02-schedule's dsh-check)
# WITH_MPI (the tested build has dsh::mpi), MPIEXEC and CXX_ID come from tests/CMakeLists.txt.
# All of them compile under -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Werror.
file(REMOVE_RECURSE ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
# mpiexec as root, and more ranks than cores.
set(ENV{OMPI_ALLOW_RUN_AS_ROOT} 1)
set(ENV{OMPI_ALLOW_RUN_AS_ROOT_CONFIRM} 1)
set(ENV{OMPI_MCA_rmaps_base_oversubscribe} 1)
set(ENV{PRTE_MCA_rmaps_default_mapping_policy} :oversubscribe)

run(${CMAKE_COMMAND} --install ${DSH_BUILD_DIR} --prefix ${WORK_DIR}/prefix)
# The tools are installed beside the package (06-property-ci finds dsh-check there).
foreach(tool dsh-plan dsh-check)
  if(NOT EXISTS ${WORK_DIR}/prefix/bin/${tool})
    message(FATAL_ERROR "cmake --install did not install ${tool} into bin/")
  endif()
endforeach()
set(projects base:${DSH_SOURCE_DIR}/tests/cmake/consumer-base consumer:${DSH_SOURCE_DIR}/tests/cmake/consumer
             quickstart:${DSH_SOURCE_DIR}/examples/01-quickstart plan:${DSH_SOURCE_DIR}/examples/02-schedule)
if(WITH_MPI)
  list(APPEND projects mpi-minimal:${DSH_SOURCE_DIR}/examples/03-mpi-minimal
                       property-ci:${DSH_SOURCE_DIR}/examples/06-property-ci)
  set(consumer_mpi ON)
else()
  set(consumer_mpi OFF)
endif()
# Every project, examples included, builds as a demanding user's would: with
# GCC's or Clang's strict warnings as errors, and the installed headers not
# treated as system headers (CMAKE_NO_SYSTEM_FROM_IMPORTED), so that a
# warning inside a dsh header fails the build.
# GCC 12's -Wrestrict misfires inside libstdc++'s std::string at -O3 (GCC bug
# 105329, in any code that concatenates strings), so GCC gets -Wno-restrict.
set(strict "")
if(CXX_ID STREQUAL "GNU")
  set(strict "-DCMAKE_CXX_FLAGS=-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Werror -Wno-restrict"
             -DCMAKE_NO_SYSTEM_FROM_IMPORTED=ON)
elseif(CXX_ID STREQUAL "Clang")
  set(strict "-DCMAKE_CXX_FLAGS=-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Werror" -DCMAKE_NO_SYSTEM_FROM_IMPORTED=ON)
endif()
foreach(project IN LISTS projects)
  string(REPLACE ":" ";" parts ${project})
  list(GET parts 0 name)
  list(GET parts 1 source)
  run(${CMAKE_COMMAND} -S ${source} -B ${WORK_DIR}/${name} -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX}
      -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release -DDSH_CONSUMER_MPI=${consumer_mpi}
      ${strict})
  run(${CMAKE_COMMAND} --build ${WORK_DIR}/${name})
endforeach()
run(${WORK_DIR}/base/consumer-base)
run(${WORK_DIR}/consumer/consumer)
if(WITH_MPI)
  foreach(np 1 3)
    run(${MPIEXEC} -n ${np} ${WORK_DIR}/consumer/consumer-mpi)
    run(${MPIEXEC} -n ${np} ${WORK_DIR}/consumer/consumer-renderer)
  endforeach()
endif()
run(${WORK_DIR}/quickstart/dsh-quickstart)
run(${WORK_DIR}/plan/dsh-plan --grid 2x2x2 --screen 64x64 --tiles 2x2 --print-tasks 0)
if(WITH_MPI)
  # The property-CI example as another project's CI runs it: its own ctest.
  get_filename_component(cmake_bin ${CMAKE_COMMAND} DIRECTORY)
  run(${cmake_bin}/ctest --test-dir ${WORK_DIR}/property-ci --output-on-failure)
endif()

# dsh through FetchContent: configured as a subproject from its source.
run(${CMAKE_COMMAND} -S ${DSH_SOURCE_DIR}/tests/cmake/consumer-fetchcontent -B ${WORK_DIR}/fetchcontent -G ${GENERATOR}
    -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=Release -DDSH_SOURCE_DIR=${DSH_SOURCE_DIR}
    -DFETCHCONTENT_BASE_DIR=${WORK_DIR}/fetchcontent-deps ${strict})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/fetchcontent)
run(${WORK_DIR}/fetchcontent/consumer-fetchcontent)
