# A user's project: finds the installed dsh with its components and builds a
# program on dsh::dsh, dsh::json and dsh::scene, and (DSH_CONSUMER_MPI, when
# the tested build has dsh::mpi) an MPI program on dsh::mpi.
cmake_minimum_required(VERSION 3.21)
project(dsh-consumer LANGUAGES CXX)
option(DSH_CONSUMER_MPI "Ask for the mpi component and build consumer-mpi" ON)

set(components json scene)
if(DSH_CONSUMER_MPI)
  list(APPEND components mpi)
endif()
find_package(dsh 0.1 CONFIG REQUIRED COMPONENTS ${components})
foreach(c IN LISTS components)
  if(NOT dsh_${c}_FOUND OR NOT TARGET dsh::${c})
    message(FATAL_ERROR "find_package(dsh COMPONENTS ${components}): dsh_${c}_FOUND = '${dsh_${c}_FOUND}'")
  endif()
endforeach()
# The config sets MPI_CXX_SKIP_MPICXX only around its MPI lookup.
if(DEFINED MPI_CXX_SKIP_MPICXX)
  message(FATAL_ERROR "find_package(dsh COMPONENTS mpi) left MPI_CXX_SKIP_MPICXX = '${MPI_CXX_SKIP_MPICXX}' behind")
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dsh::dsh dsh::json dsh::scene)
# dsh/version.hpp must agree with the package version find_package read.
target_compile_definitions(consumer PRIVATE DSH_PACKAGE_VERSION_MAJOR=${dsh_VERSION_MAJOR}
                                            DSH_PACKAGE_VERSION_MINOR=${dsh_VERSION_MINOR}
                                            DSH_PACKAGE_VERSION_PATCH=${dsh_VERSION_PATCH})

if(DSH_CONSUMER_MPI)
  add_executable(consumer-mpi mpi_main.cpp)
  target_link_libraries(consumer-mpi PRIVATE dsh::mpi)
endif()
