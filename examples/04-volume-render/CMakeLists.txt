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

# The frame benchmark behind dsh-bench (examples/bench), and with IceT (from
# Debian's paraview packages, unpacked by dsh-bench; DSH_ICET_ROOT = their usr/)
# the same benchmark with IceT side by side.
dsh_render_program(dsh-bench-frames ../bench/bench_frames.cpp)
set(DSH_ICET_ROOT "" CACHE PATH "unpacked usr/ of Debian's paraview + paraview-dev (for dsh-bench-icet)")
if(DSH_ICET_ROOT)
  find_path(ICET_INCLUDE_DIR IceT.h PATHS ${DSH_ICET_ROOT}/include/paraview-5.11/vtkicet/src/include NO_DEFAULT_PATH)
  find_library(ICET_CORE vtkIceTCore-pv5.11 PATHS ${DSH_ICET_ROOT}/lib/x86_64-linux-gnu NO_DEFAULT_PATH)
  find_library(ICET_MPI vtkIceTMPI-pv5.11 PATHS ${DSH_ICET_ROOT}/lib/x86_64-linux-gnu NO_DEFAULT_PATH)
  if(ICET_INCLUDE_DIR AND ICET_CORE AND ICET_MPI)
    dsh_render_program(dsh-bench-icet ../bench/bench_frames.cpp)
    target_compile_definitions(dsh-bench-icet PRIVATE DSH_WITH_ICET)
    target_link_libraries(dsh-bench-icet PRIVATE ${ICET_MPI} ${ICET_CORE})
    target_include_directories(dsh-bench-icet SYSTEM PRIVATE ${ICET_INCLUDE_DIR} ${DSH_ICET_ROOT}/include/paraview-5.11/vtkicet)
    set_target_properties(dsh-bench-icet PROPERTIES BUILD_RPATH ${DSH_ICET_ROOT}/lib/x86_64-linux-gnu)
  else()
    message(WARNING "DSH_ICET_ROOT=${DSH_ICET_ROOT}: IceT headers or libraries not found; no dsh-bench-icet")
  endif()
endif()
