# A user's project: finds the installed dsh with its components (dsh::testing's
# headers among the ones compiled alone) and builds a program on dsh::dsh,
# dsh::json and dsh::scene, and (DSH_CONSUMER_MPI, when
# the tested build has dsh::mpi) an MPI program on dsh::mpi.
cmake_minimum_required(VERSION 3.21)
project(dsh-consumer LANGUAGES CXX)
option(DSH_CONSUMER_MPI "Ask for the mpi component and build consumer-mpi" ON)

set(components json scene testing)  # testing: the installed headers include dsh/testing/*
if(DSH_CONSUMER_MPI)
  list(APPEND components mpi)
endif()
find_package(dsh 0.1 CONFIG REQUIRED COMPONENTS ${components})
set(components_targets dsh::dsh)
foreach(c IN LISTS components)
  list(APPEND components_targets dsh::${c})
endforeach()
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
  # A renderer's frame loop: GL readbacks and bounding-rect float buffers,
  # a screen and background that change, checked pixel by pixel.
  add_executable(consumer-renderer renderer_main.cpp)
  target_link_libraries(consumer-renderer PRIVATE dsh::mpi)
endif()

# Every installed public header compiled on its own, as a consumer includes it
# (the test sets the warnings and CMAKE_NO_SYSTEM_FROM_IMPORTED): one
# translation unit per header.
get_target_property(dsh_include dsh::dsh INTERFACE_INCLUDE_DIRECTORIES)
file(GLOB_RECURSE headers RELATIVE ${dsh_include} ${dsh_include}/dsh/*.hpp)
list(FILTER headers EXCLUDE REGEX "^dsh/detail/")
if(NOT DSH_CONSUMER_MPI)
  list(FILTER headers EXCLUDE REGEX "^dsh/mpi/")
endif()
if(NOT headers)
  message(FATAL_ERROR "no headers under ${dsh_include}/dsh")
endif()
set(header_sources)
foreach(header IN LISTS headers)
  string(MAKE_C_IDENTIFIER ${header} name)
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/headers/${name}.cpp CONTENT "#include <${header}>\n")
  list(APPEND header_sources ${CMAKE_CURRENT_BINARY_DIR}/headers/${name}.cpp)
endforeach()
add_library(consumer-headers OBJECT ${header_sources})
target_link_libraries(consumer-headers PRIVATE ${components_targets})
