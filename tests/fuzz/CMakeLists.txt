# dsh's libFuzzer targets: a project of their own, built with Clang
# (-fsanitize=fuzzer,address,undefined), one target per parser of bytes that
# come from outside: layout, schedule and scene JSON; .npy, .npz and NIfTI
# volume headers; wire messages with their run headers, and gather messages.
# .ci/fuzz configures, builds and runs it; tests/fuzz/run_fuzz.cmake is the
# short run ctest makes.
cmake_minimum_required(VERSION 3.21)
project(dsh_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "dsh fuzz targets need Clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

# dsh's own targets (dsh::dsh, dsh::json, dsh::scene, dsh::mpi), as a
# project that adds dsh as a subdirectory gets them.
get_filename_component(DSH_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
set(DSH_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(DSH_BUILD_EXAMPLES OFF CACHE BOOL "" FORCE)
add_subdirectory("${DSH_ROOT}" dsh EXCLUDE_FROM_ALL)
foreach(t dsh::json dsh::scene dsh::mpi)
  if(NOT TARGET ${t})
    message(FATAL_ERROR "dsh fuzz targets need ${t} (nlohmann-json3-dev, libglm-dev, libopenmpi-dev: .ci/setup.sh)")
  endif()
endforeach()
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_path(NIFTI_INCLUDE_DIR nifti/nifti2_io.h REQUIRED)
find_library(NIFTI2_LIBRARY nifti2 REQUIRED)
find_library(ZNZ_LIBRARY znz REQUIRED)

set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
# Every target, and the seed writer without libFuzzer's main.
function(dsh_fuzz_target name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE "${DSH_ROOT}/examples/04-volume-render" "${CMAKE_CURRENT_SOURCE_DIR}")
  target_include_directories(${name} SYSTEM PRIVATE ${NIFTI_INCLUDE_DIR} ${NIFTI_INCLUDE_DIR}/nifti)
  target_link_libraries(${name} PRIVATE dsh::json dsh::scene dsh::mpi PkgConfig::LIBZIP
                                        ${NIFTI2_LIBRARY} ${ZNZ_LIBRARY})
  target_compile_options(${name} PRIVATE ${sanitize})
  target_link_options(${name} PRIVATE ${sanitize})
endfunction()

foreach(t layout_json schedule_json scene_json npy npz nifti wire)
  dsh_fuzz_target(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
dsh_fuzz_target(make_seeds make_seeds.cpp)
