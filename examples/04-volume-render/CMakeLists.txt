cmake_minimum_required(VERSION 3.21)
if(PROJECT_IS_TOP_LEVEL OR NOT DEFINED PROJECT_NAME)
  project(dsh-render LANGUAGES CXX)
endif()
if(NOT TARGET dsh::mpi OR NOT TARGET dsh::json OR NOT TARGET dsh::scene)
  find_package(dsh CONFIG REQUIRED COMPONENTS mpi json scene)
endif()
find_package(CLI11 CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(OpenMP COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
# niftilib (Debian libnifti2-dev): its CMake export lists tools that are not
# installed, so find the library and headers directly.
find_path(NIFTI_INCLUDE_DIR nifti/nifti2_io.h REQUIRED)
find_library(NIFTI2_LIBRARY nifti2 REQUIRED)
find_library(ZNZ_LIBRARY znz REQUIRED)

function(dsh_render_program target)
  add_executable(${target} ${ARGN})
  target_link_libraries(${target} PRIVATE dsh::mpi dsh::json dsh::scene CLI11::CLI11 PNG::PNG PkgConfig::LIBZIP
                        ${NIFTI2_LIBRARY} ${ZNZ_LIBRARY})
  target_include_directories(${target} SYSTEM PRIVATE ${NIFTI_INCLUDE_DIR} ${NIFTI_INCLUDE_DIR}/nifti)
  # Sample positions must match reference/raycast.py bit for bit: no fused multiply-add.
  target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
  # No OpenMP under SimGrid: simulated ranks are user-level contexts, and
  # OpenMP regions in them cost ~30x their work in real time.
  if(OpenMP_CXX_FOUND AND NOT DSH_SMPI)
    target_link_libraries(${target} PRIVATE OpenMP::OpenMP_CXX)
  endif()
  if(TARGET dsh_warnings)
    target_link_libraries(${target} PRIVATE dsh_warnings)
  endif()
endfunction()

if(NOT DSH_SMPI)  # SimGrid's <mpi.h> redefines exit(), which CLI11 cannot live with
  dsh_render_program(dsh-render main.cpp)
endif()

# The frame benchmark behind dsh-bench (examples/bench), and with IceT the same
# benchmark with IceT side by side. DSH_ICET_ROOT is either an IceT install
# prefix (IceT built from source by dsh-bench, with mpicc natively or smpicc
# for SimGrid: include/IceT.h, lib/libIceTCore.so) or the unpacked usr/ of
# Debian's paraview + paraview-dev.
dsh_render_program(dsh-bench-frames ../bench/bench_frames.cpp)
# Depth compositing of isosurfaces: dsh's z-buffer compositor (and IceT's, below).
dsh_render_program(dsh-bench-zbuffer ../bench/bench_zbuffer.cpp)
set(DSH_ICET_ROOT "" CACHE PATH "IceT install prefix, or unpacked usr/ of Debian's paraview + paraview-dev (for dsh-bench-icet)")
if(NOT "${DSH_ICET_ROOT}" STREQUAL "${DSH_ICET_ROOT_FOUND}")  # a new root: look again
  unset(ICET_INCLUDE_DIR CACHE)
  unset(ICET_CONFIG_DIR CACHE)
  unset(ICET_CORE CACHE)
  unset(ICET_MPI CACHE)
  set(DSH_ICET_ROOT_FOUND "${DSH_ICET_ROOT}" CACHE INTERNAL "")
endif()
if(DSH_ICET_ROOT)
  find_path(ICET_INCLUDE_DIR IceT.h PATHS ${DSH_ICET_ROOT}/include ${DSH_ICET_ROOT}/include/paraview-5.11/vtkicet/src/include
            NO_DEFAULT_PATH)
  find_path(ICET_CONFIG_DIR IceTConfig.h PATHS ${DSH_ICET_ROOT}/include ${DSH_ICET_ROOT}/include/paraview-5.11/vtkicet
            NO_DEFAULT_PATH)
  find_library(ICET_CORE NAMES IceTCore vtkIceTCore-pv5.11 PATHS ${DSH_ICET_ROOT}/lib ${DSH_ICET_ROOT}/lib/x86_64-linux-gnu
               NO_DEFAULT_PATH)
  find_library(ICET_MPI NAMES IceTMPI vtkIceTMPI-pv5.11 PATHS ${DSH_ICET_ROOT}/lib ${DSH_ICET_ROOT}/lib/x86_64-linux-gnu
               NO_DEFAULT_PATH)
  if(ICET_INCLUDE_DIR AND ICET_CONFIG_DIR AND ICET_CORE AND ICET_MPI)
    dsh_render_program(dsh-bench-icet ../bench/bench_frames.cpp)
    target_compile_definitions(dsh-bench-icet PRIVATE DSH_WITH_ICET)
    target_link_libraries(dsh-bench-icet PRIVATE ${ICET_MPI} ${ICET_CORE})
    target_include_directories(dsh-bench-icet SYSTEM PRIVATE ${ICET_INCLUDE_DIR} ${ICET_CONFIG_DIR})
    get_filename_component(icet_lib_dir ${ICET_CORE} DIRECTORY)
    set_target_properties(dsh-bench-icet PROPERTIES BUILD_RPATH ${icet_lib_dir})
    dsh_render_program(dsh-bench-zbuffer-icet ../bench/bench_zbuffer.cpp)
    target_compile_definitions(dsh-bench-zbuffer-icet PRIVATE DSH_WITH_ICET)
    target_link_libraries(dsh-bench-zbuffer-icet PRIVATE ${ICET_MPI} ${ICET_CORE})
    target_include_directories(dsh-bench-zbuffer-icet SYSTEM PRIVATE ${ICET_INCLUDE_DIR} ${ICET_CONFIG_DIR})
    set_target_properties(dsh-bench-zbuffer-icet PROPERTIES BUILD_RPATH ${icet_lib_dir})
  else()
    message(WARNING "DSH_ICET_ROOT=${DSH_ICET_ROOT}: IceT headers or libraries not found; no dsh-bench-icet")
  endif()
endif()
