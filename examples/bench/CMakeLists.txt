cmake_minimum_required(VERSION 3.21)
if(PROJECT_IS_TOP_LEVEL OR NOT DEFINED PROJECT_NAME)
  project(dsh-bench LANGUAGES CXX)
endif()
if(NOT TARGET dsh::dsh)
  find_package(dsh CONFIG REQUIRED OPTIONAL_COMPONENTS scene mpi)
endif()
if(TARGET dsh::scene)
  add_executable(dsh-bench-core bench_core.cpp)
  target_link_libraries(dsh-bench-core PRIVATE dsh::scene)
  if(TARGET dsh_warnings)
    target_link_libraries(dsh-bench-core PRIVATE dsh_warnings)
  endif()
  # The same kernels built for this machine's CPU (AVX2, F16C where it has
  # them) beside the portable build above (SSE2): both print their SIMD path.
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native DSH_HAVE_MARCH_NATIVE)
  if(DSH_HAVE_MARCH_NATIVE)
    add_executable(dsh-bench-core-native bench_core.cpp)
    target_link_libraries(dsh-bench-core-native PRIVATE dsh::scene)
    target_compile_options(dsh-bench-core-native PRIVATE -march=native)
    if(TARGET dsh_warnings)
      target_link_libraries(dsh-bench-core-native PRIVATE dsh_warnings)
    endif()
  endif()
endif()

if(TARGET dsh::mpi AND TARGET dsh::scene)
  add_executable(dsh-bench-mpi bench_mpi.cpp)
  target_link_libraries(dsh-bench-mpi PRIVATE dsh::mpi dsh::scene)
  if(TARGET dsh_warnings)
    target_link_libraries(dsh-bench-mpi PRIVATE dsh_warnings)
  endif()
endif()

add_executable(dsh-bench-numerics bench_numerics.cpp)
target_link_libraries(dsh-bench-numerics PRIVATE dsh::dsh)
if(TARGET dsh_warnings)
  target_link_libraries(dsh-bench-numerics PRIVATE dsh_warnings)
endif()

# dsh-bench-frames / dsh-bench-icet (bench_frames.cpp) are defined in
# ../04-volume-render/CMakeLists.txt: they need what dsh-render needs.

# build/bin/dsh-bench: the one benchmark command (examples/bench/dsh_bench.py).
if(NOT DSH_SMPI)
  find_package(Python3 COMPONENTS Interpreter)
  if(Python3_Interpreter_FOUND)
    file(CONFIGURE OUTPUT ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/dsh-bench
         CONTENT "#!/bin/sh\nexec \"${Python3_EXECUTABLE}\" \"${CMAKE_CURRENT_SOURCE_DIR}/dsh_bench.py\" \"$@\"\n")
    file(CHMOD ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/dsh-bench PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
         GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  endif()
endif()
