# A renderer team's compositor (binary_swap.hpp, plain MPI) proved right by
# dsh's property in its CI: builds inside dsh's tree or on its own against an
# installed dsh (find_package), like any project's would.
cmake_minimum_required(VERSION 3.21)
if(PROJECT_IS_TOP_LEVEL OR NOT DEFINED PROJECT_NAME)
  project(dsh-property-ci LANGUAGES CXX)
  enable_testing()
endif()
if(NOT TARGET dsh::testing OR NOT TARGET dsh::json)
  find_package(dsh CONFIG REQUIRED COMPONENTS testing json)
endif()
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI REQUIRED COMPONENTS CXX)

add_executable(property-bswap property_test.cpp)
add_executable(property-bswap-planted property_test.cpp)
target_compile_definitions(property-bswap-planted PRIVATE PLANTED_BUG_STAGE=1)  # the copy with the order swap
foreach(t property-bswap property-bswap-planted)
  target_compile_features(${t} PRIVATE cxx_std_20)
  target_link_libraries(${t} PRIVATE dsh::testing dsh::json MPI::MPI_CXX)
  if(TARGET dsh_warnings)
    target_link_libraries(${t} PRIVATE dsh_warnings)
  endif()
endforeach()

# dsh-check (examples/02-schedule): its target inside dsh's tree; else the
# installed one beside the package (bin/ of its prefix), or -DDSH_CHECK=PATH.
if(TARGET dsh-check)
  set(DSH_CHECK_COMMAND $<TARGET_FILE:dsh-check>)
else()
  find_program(DSH_CHECK dsh-check HINTS ${dsh_DIR}/../../../bin)
  set(DSH_CHECK_COMMAND ${DSH_CHECK})
endif()

# The correct compositor passes at n = 1..5.
foreach(np RANGE 1 5)
  add_test(NAME "property-ci: binary swap passes the property at n = ${np}"
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS} $<TARGET_FILE:property-bswap> ${MPIEXEC_POSTFLAGS})
  set_tests_properties("property-ci: binary swap passes the property at n = ${np}" PROPERTIES TIMEOUT 300)
endforeach()
# The planted bug fails with a readable, shrunk report; the schedule it ran
# fails dsh-check, which names the planted stage. (expect_failure.cmake asserts both.)
foreach(np 3 4)
  add_test(NAME "property-ci: the planted order swap fails with the shrunk layout and pixel at n = ${np}"
           COMMAND ${CMAKE_COMMAND} -DMPIEXEC=${MPIEXEC_EXECUTABLE} -DNP=${np} -DPROGRAM=$<TARGET_FILE:property-bswap-planted>
                   -DCORRECT=$<TARGET_FILE:property-bswap> -DDSH_CHECK=${DSH_CHECK_COMMAND} -DSTAGE=1
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/planted-${np} -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
  set_tests_properties("property-ci: the planted order swap fails with the shrunk layout and pixel at n = ${np}"
                       PROPERTIES TIMEOUT 300)
endforeach()
