cmake_minimum_required(VERSION 3.21)
project(dsh
  VERSION 0.1.0
  DESCRIPTION "Header-only sort-last parallel image compositing (DSH, binary swap, radix-k, direct send, tree)"
  LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(DSH_BUILD_TESTS "Build the dsh tests" ${PROJECT_IS_TOP_LEVEL})
option(DSH_BUILD_EXAMPLES "Build the dsh examples and tools (dsh-plan, benchmarks)" ${PROJECT_IS_TOP_LEVEL})
option(DSH_BUILD_TOOLS "Build and install dsh-plan and dsh-check (examples/02-schedule; needs nlohmann_json, GLM, CLI11)"
       ${PROJECT_IS_TOP_LEVEL})
option(DSH_WITH_MPI "Provide dsh::mpi when MPI is found" ON)
option(DSH_WITH_SCENE "Provide dsh::scene (cameras, block grids) when GLM is found" ON)
# SimGrid build: configure with -DDSH_SMPI=ON -DCMAKE_CXX_COMPILER=smpicxx in a
# separate folder; builds only the MPI programs (tests, 03-mpi-minimal, benchmarks).
option(DSH_SMPI "Build the MPI programs for SimGrid SMPI (compiler smpicxx)" OFF)

if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

# --- dsh::dsh: the pure layer (pixels, over, rects, tiling, planners, engines).
# Needs nothing but a C++20 compiler: no MPI, no GLM. dsh/version.hpp is
# generated from project(VERSION) into the build tree's include folder.
set(DSH_GENERATED_INCLUDE_DIR ${PROJECT_BINARY_DIR}/include)
configure_file(cmake/version.hpp.in ${DSH_GENERATED_INCLUDE_DIR}/dsh/version.hpp @ONLY)
add_library(dsh INTERFACE)
add_library(dsh::dsh ALIAS dsh)
target_include_directories(dsh INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${DSH_GENERATED_INCLUDE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(dsh INTERFACE cxx_std_20)
set_target_properties(dsh PROPERTIES EXPORT_NAME dsh)

# --- dsh::scene: cameras, block grids, visibility order (dsh/scene/*), on GLM.
# GLM is looked up only here, so a build without it still has dsh::dsh.
if(DSH_WITH_SCENE)
  find_package(glm CONFIG)
  if(glm_FOUND)
    add_library(dsh_scene INTERFACE)
    add_library(dsh::scene ALIAS dsh_scene)
    target_link_libraries(dsh_scene INTERFACE dsh::dsh glm::glm)
    set_target_properties(dsh_scene PROPERTIES EXPORT_NAME scene)
  endif()
endif()

# --- dsh::json: JSON I/O of layouts and schedules (dsh/json.hpp).
find_package(nlohmann_json 3 CONFIG)
if(nlohmann_json_FOUND)
  add_library(dsh_json INTERFACE)
  add_library(dsh::json ALIAS dsh_json)
  target_link_libraries(dsh_json INTERFACE dsh::dsh nlohmann_json::nlohmann_json)
  set_target_properties(dsh_json PROPERTIES EXPORT_NAME json)
endif()

# --- dsh::testing: rapidcheck generators and compositor properties
# (dsh/testing.hpp, dsh/testing/*) for anyone's compositor; needs rapidcheck
# and dsh::scene (block grids seen by a camera). Nothing else depends on it.
if(TARGET dsh::scene AND NOT DSH_SMPI)
  find_package(rapidcheck CONFIG QUIET)
  if(rapidcheck_FOUND)
    add_library(dsh_testing INTERFACE)
    add_library(dsh::testing ALIAS dsh_testing)
    target_link_libraries(dsh_testing INTERFACE dsh::scene rapidcheck)
    set_target_properties(dsh_testing PROPERTIES EXPORT_NAME testing)
  endif()
endif()

# --- dsh::mpi: the MPI exchange engine and compositor (dsh/mpi/*).
if(DSH_SMPI)
  # smpicxx provides <mpi.h> and the library; -fno-gnu-unique keeps static
  # members of class templates and inline variables private to each
  # simulated rank.
  find_program(DSH_SMPIRUN smpirun REQUIRED)
  add_library(dsh_mpi INTERFACE)
  add_library(dsh::mpi ALIAS dsh_mpi)
  target_link_libraries(dsh_mpi INTERFACE dsh::dsh)
  target_compile_options(dsh_mpi INTERFACE -fno-gnu-unique)
elseif(DSH_WITH_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    add_library(dsh_mpi INTERFACE)
    add_library(dsh::mpi ALIAS dsh_mpi)
    target_link_libraries(dsh_mpi INTERFACE dsh::dsh MPI::MPI_CXX)
    set_target_properties(dsh_mpi PROPERTIES EXPORT_NAME mpi)
  endif()
endif()

# Warnings for our own targets only (never forced on consumers, never installed).
# Designated initializers that leave members at their defaults are the
# intended style (GCC 12 warns under -Wextra). GCC 12's -Wrestrict misfires
# inside libstdc++'s std::string at -O3 (GCC bug 105329). The SimGrid build
# (smpicxx, SimGrid's own <mpi.h>) keeps only this common set, without -Werror.
add_library(dsh_warnings INTERFACE)
target_compile_options(dsh_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>
  $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
if(NOT DSH_SMPI)
  target_compile_options(dsh_warnings INTERFACE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror>)
endif()

if(DSH_SMPI)
  if(DSH_BUILD_EXAMPLES)
    add_subdirectory(examples/03-mpi-minimal)
    add_subdirectory(examples/04-volume-render)
    add_subdirectory(examples/bench)
  endif()
  enable_testing()
  add_subdirectory(tests)
  return()
endif()

# --- install and package config: find_package(dsh CONFIG [COMPONENTS json mpi scene]).
set(DSH_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dsh)
install(DIRECTORY include/dsh DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${DSH_GENERATED_INCLUDE_DIR}/dsh/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dsh)
install(TARGETS dsh EXPORT dshTargets)
install(EXPORT dshTargets NAMESPACE dsh:: DESTINATION ${DSH_CMAKE_DIR})
if(TARGET dsh_json)
  install(TARGETS dsh_json EXPORT dshJsonTargets)
  install(EXPORT dshJsonTargets NAMESPACE dsh:: DESTINATION ${DSH_CMAKE_DIR})
endif()
if(TARGET dsh_mpi)
  install(TARGETS dsh_mpi EXPORT dshMpiTargets)
  install(EXPORT dshMpiTargets NAMESPACE dsh:: DESTINATION ${DSH_CMAKE_DIR})
endif()
if(TARGET dsh_scene)
  install(TARGETS dsh_scene EXPORT dshSceneTargets)
  install(EXPORT dshSceneTargets NAMESPACE dsh:: DESTINATION ${DSH_CMAKE_DIR})
endif()
if(TARGET dsh_testing)
  install(TARGETS dsh_testing EXPORT dshTestingTargets)
  install(EXPORT dshTestingTargets NAMESPACE dsh:: DESTINATION ${DSH_CMAKE_DIR})
endif()
configure_package_config_file(cmake/dshConfig.cmake.in ${PROJECT_BINARY_DIR}/dshConfig.cmake
  INSTALL_DESTINATION ${DSH_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/dshConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/dshConfig.cmake ${PROJECT_BINARY_DIR}/dshConfigVersion.cmake
  DESTINATION ${DSH_CMAKE_DIR})

if(DSH_BUILD_TESTS)
  enable_testing()  # before the examples: examples/06-property-ci registers its own tests
endif()
if(DSH_BUILD_EXAMPLES)
  add_subdirectory(examples)
elseif(DSH_BUILD_TOOLS AND TARGET dsh::json AND TARGET dsh::scene)
  # The tools alone (installed into bin/), without the other examples and benchmarks.
  find_package(CLI11 CONFIG QUIET)
  if(CLI11_FOUND)
    add_subdirectory(examples/02-schedule)
  else()
    message(STATUS "dsh: CLI11 not found, so dsh-plan and dsh-check are not built (DSH_BUILD_TOOLS)")
  endif()
endif()
if(DSH_BUILD_TESTS)
  add_subdirectory(tests)
endif()
