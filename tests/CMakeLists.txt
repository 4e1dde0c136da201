# dsh tests. Everything is registered with ctest; `ctest --test-dir build` runs it all.
if(DSH_SMPI)
  # SimGrid build: only the MPI programs (Catch2/rapidcheck do not link into SMPI's shared objects).
  add_subdirectory(mpi)
  return()
endif()
# The unit and property tests build layouts from block grids and cameras.
foreach(target dsh::json dsh::scene)
  if(NOT TARGET ${target})
    message(FATAL_ERROR "DSH_BUILD_TESTS needs ${target} (nlohmann_json for dsh::json, GLM for dsh::scene); "
                        "install it or configure with -DDSH_BUILD_TESTS=OFF")
  endif()
endforeach()
find_package(Catch2 2 CONFIG REQUIRED)
find_package(rapidcheck CONFIG REQUIRED)
include(Catch)
find_package(Python3 COMPONENTS Interpreter REQUIRED)

# GMP (exact rationals for the over-operator tests); Debian libgmp-dev has no CMake config.
find_path(GMPXX_INCLUDE_DIR gmpxx.h REQUIRED)
find_library(GMPXX_LIBRARY gmpxx REQUIRED)
find_library(GMP_LIBRARY gmp REQUIRED)

add_library(dsh_test_support INTERFACE)
target_include_directories(dsh_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${GMPXX_INCLUDE_DIR})
target_link_libraries(dsh_test_support INTERFACE dsh::json dsh::scene Catch2::Catch2 ${GMPXX_LIBRARY} ${GMP_LIBRARY} dsh_warnings)

add_library(dsh_catch_main OBJECT support/catch_main.cpp)
target_link_libraries(dsh_catch_main PRIVATE Catch2::Catch2)

# --- unit tests: one file per header
file(GLOB DSH_UNIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(dsh-unit ${DSH_UNIT_SOURCES} $<TARGET_OBJECTS:dsh_catch_main>)
target_link_libraries(dsh-unit PRIVATE dsh_test_support)
catch_discover_tests(dsh-unit TEST_PREFIX "unit: " PROPERTIES TIMEOUT 300)

# --- property tests (rapidcheck; seeds printed on failure, RC_PARAMS="seed=..." reproduces)
add_executable(dsh-property property/test_properties.cpp $<TARGET_OBJECTS:dsh_catch_main>)
target_link_libraries(dsh-property PRIVATE dsh_test_support dsh::testing rapidcheck_catch rapidcheck)
catch_discover_tests(dsh-property TEST_PREFIX "property: " PROPERTIES TIMEOUT 600 ENVIRONMENT "RC_PARAMS=max_success=1000")

# --- kernels built for an instruction set beyond the portable build's: each
# must give the portable kernels' bits. With F16C (x86 -mf16c) the rgba16f
# block conversions use hardware instructions; with AVX2 (-mavx2) the integer
# rgba8 over blends eight pixels a step. A test whose CPU lacks the
# instructions says so and compares nothing.
include(CheckCXXCompilerFlag)
function(dsh_add_isa_test isa source)
  string(TOUPPER ${isa} upper)
  check_cxx_compiler_flag(-m${isa} DSH_HAVE_M${upper})
  if(DSH_HAVE_M${upper})
    add_executable(dsh-unit-${isa} ${source} $<TARGET_OBJECTS:dsh_catch_main>)
    target_compile_options(dsh-unit-${isa} PRIVATE -m${isa})
    target_link_libraries(dsh-unit-${isa} PRIVATE dsh_test_support)
    catch_discover_tests(dsh-unit-${isa} TEST_PREFIX "unit ${isa}: " PROPERTIES TIMEOUT 300)
  endif()
endfunction()
dsh_add_isa_test(f16c f16c/test_half_f16c.cpp)
dsh_add_isa_test(avx2 avx2/test_over_rgba8_avx2.cpp)

# --- every public header compiles on its own, twice included. One translation
# unit per header; FORBID lists "MACRO:what" pairs, and a header after which
# MACRO is defined pulled in `what`.
function(dsh_add_header_check target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "HEADERS;FORBID")
  set(sources)
  foreach(header IN LISTS arg_HEADERS)
    string(MAKE_C_IDENTIFIER ${header} name)
    set(source ${CMAKE_CURRENT_BINARY_DIR}/headers/${name}.cpp)
    set(content "#include <${header}>\n#include <${header}>\n")
    foreach(forbidden IN LISTS arg_FORBID)
      string(REPLACE ":" ";" forbidden ${forbidden})
      list(GET forbidden 0 macro)
      list(GET forbidden 1 what)
      string(APPEND content "#ifdef ${macro}\n#error ${header} pulled in ${what}\n#endif\n")
    endforeach()
    file(GENERATE OUTPUT ${source} CONTENT "${content}")
    list(APPEND sources ${source})
  endforeach()
  add_library(${target} OBJECT ${sources})
endfunction()

file(GLOB_RECURSE DSH_PUBLIC_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}/include CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/include/dsh/*.hpp)
list(FILTER DSH_PUBLIC_HEADERS EXCLUDE REGEX "^dsh/(mpi|detail|testing)/|^dsh/testing\\.hpp$")
list(APPEND DSH_PUBLIC_HEADERS dsh/version.hpp)  # generated into the build tree
set(DSH_SCENE_HEADERS ${DSH_PUBLIC_HEADERS})
list(FILTER DSH_SCENE_HEADERS INCLUDE REGEX "^dsh/scene(/|\\.hpp$)")
list(FILTER DSH_PUBLIC_HEADERS EXCLUDE REGEX "^dsh/scene(/|\\.hpp$)")

# The pure headers (dsh::dsh, and dsh/json.hpp) without MPI and without GLM:
# poisoned <mpi.h> and <glm/glm.hpp> come first on the include path, the check
# links dsh::json only (no glm::glm), and any other GLM header is caught by
# GLM_VERSION (glm/detail/setup.hpp, included by every GLM header), since a
# system GLM sits on the compiler's default include path.
dsh_add_header_check(dsh-header-check HEADERS ${DSH_PUBLIC_HEADERS} FORBID OMPI_MPI_H:MPI GLM_VERSION:GLM)
target_include_directories(dsh-header-check BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/headers/poison
                           ${CMAKE_CURRENT_SOURCE_DIR}/headers/poison-glm)
target_link_libraries(dsh-header-check PRIVATE dsh::json dsh_warnings)
add_test(NAME "headers: every pure header compiles alone without MPI and without GLM"
         COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target dsh-header-check)
set_tests_properties("headers: every pure header compiles alone without MPI and without GLM" PROPERTIES TIMEOUT 600)

# dsh/scene/* (dsh::scene): with GLM, still without MPI.
dsh_add_header_check(dsh-scene-header-check HEADERS ${DSH_SCENE_HEADERS} FORBID OMPI_MPI_H:MPI)
target_include_directories(dsh-scene-header-check BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/headers/poison)
target_link_libraries(dsh-scene-header-check PRIVATE dsh::scene dsh_warnings)
add_test(NAME "headers: every dsh/scene header compiles alone with GLM, without MPI"
         COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target dsh-scene-header-check)
set_tests_properties("headers: every dsh/scene header compiles alone with GLM, without MPI" PROPERTIES TIMEOUT 600)

# dsh/testing.hpp and dsh/testing/* (dsh::testing): with rapidcheck and GLM; only
# dsh/testing/mpi.hpp may pull in MPI.
if(TARGET dsh::testing)
  file(GLOB DSH_TESTING_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}/include CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/include/dsh/testing/*.hpp)
  list(FILTER DSH_TESTING_HEADERS EXCLUDE REGEX "mpi\\.hpp$")
  dsh_add_header_check(dsh-testing-header-check HEADERS dsh/testing.hpp ${DSH_TESTING_HEADERS} FORBID OMPI_MPI_H:MPI)
  target_include_directories(dsh-testing-header-check BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/headers/poison)
  target_link_libraries(dsh-testing-header-check PRIVATE dsh::testing dsh_warnings)
  if(TARGET dsh::mpi)
    dsh_add_header_check(dsh-testing-mpi-header-check HEADERS dsh/testing/mpi.hpp)
    target_link_libraries(dsh-testing-mpi-header-check PRIVATE dsh::testing dsh::mpi dsh_warnings)
    set(dsh_testing_mpi_check --target dsh-testing-mpi-header-check)
  endif()
  add_test(NAME "headers: every dsh/testing header compiles alone (rapidcheck, GLM; MPI only in testing/mpi.hpp)"
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target dsh-testing-header-check ${dsh_testing_mpi_check})
  set_tests_properties("headers: every dsh/testing header compiles alone (rapidcheck, GLM; MPI only in testing/mpi.hpp)"
    PROPERTIES TIMEOUT 600)
endif()

# --- MPI: the exchange engine and compositor over real Open MPI, and every
# MPI header compiles on its own.
if(TARGET dsh::mpi)
  add_subdirectory(mpi)
  file(GLOB DSH_MPI_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}/include CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/dsh/mpi/*.hpp)
  dsh_add_header_check(dsh-mpi-header-check HEADERS ${DSH_MPI_HEADERS})
  target_link_libraries(dsh-mpi-header-check PRIVATE dsh::mpi dsh_warnings)
  # The same MPI programs under SimGrid at 64 and 256 simulated ranks, in their own build folder.
  find_program(DSH_SMPICXX smpicxx)
  find_program(DSH_SMPIRUN_PROGRAM smpirun)
  if(DSH_SMPICXX AND DSH_SMPIRUN_PROGRAM)
    add_test(NAME "smpi: MPI tests built with smpicxx, 64 and 256 simulated ranks"
             COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}/smpi
                     -DGENERATOR=${CMAKE_GENERATOR} -P ${CMAKE_CURRENT_SOURCE_DIR}/mpi/run_smpi.cmake)
    set_tests_properties("smpi: MPI tests built with smpicxx, 64 and 256 simulated ranks" PROPERTIES TIMEOUT 1800)
  endif()
endif()

# --- the kernels vectorize at -O2 and -O3 (GCC's vectorizer report + the assembly)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_test(NAME "vectorize: over and conversion kernels at -O2 and -O3"
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/vectorize/check_vectorized.py
                   ${CMAKE_CXX_COMPILER} ${PROJECT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/vectorize/kernels.cpp)
  set_tests_properties("vectorize: over and conversion kernels at -O2 and -O3" PROPERTIES TIMEOUT 300)
endif()

# --- fuzzing: every libFuzzer target (tests/fuzz) for a short fixed budget,
# built with Clang in a folder of its own; .ci/fuzz is the longer soak.
find_program(DSH_FUZZ_CXX NAMES clang++-14 clang++)
if(DSH_FUZZ_CXX AND TARGET dsh::json AND TARGET dsh::scene AND TARGET dsh::mpi)
  add_test(NAME "fuzz: every libFuzzer target 10 s (JSON, volume headers, wire and gather messages)"
           COMMAND ${CMAKE_COMMAND} -E env DSH_FUZZ_CXX=${DSH_FUZZ_CXX}
                   ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh ${CMAKE_CURRENT_BINARY_DIR}/fuzz 10)
  set_tests_properties("fuzz: every libFuzzer target 10 s (JSON, volume headers, wire and gather messages)"
                       PROPERTIES TIMEOUT 900)
else()
  message(STATUS "dsh: fuzz test left out: no clang++ (.ci/setup.sh installs clang-14 and libclang-rt-14-dev)")
endif()

# --- the installed package works with find_package (and the examples build against it)
if(TARGET dsh::mpi)
  set(DSH_CONSUMER_WITH_MPI ON)
else()
  set(DSH_CONSUMER_WITH_MPI OFF)
endif()
add_test(NAME "cmake: find_package(dsh) consumer builds and runs"
         COMMAND ${CMAKE_COMMAND} -DDSH_BUILD_DIR=${PROJECT_BINARY_DIR} -DDSH_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake-consumer -DGENERATOR=${CMAKE_GENERATOR}
                 -DCXX=${CMAKE_CXX_COMPILER} -DCXX_ID=${CMAKE_CXX_COMPILER_ID} -DWITH_MPI=${DSH_CONSUMER_WITH_MPI} -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/run_consumer_test.cmake)
set_tests_properties("cmake: find_package(dsh) consumer builds and runs" PROPERTIES TIMEOUT 900)

# --- dsh-plan from the command line, and its DSH schedules against the Python rules
if(TARGET dsh-plan)
  add_test(NAME "cli: dsh-plan and dsh-check (errors, JSON and its schemas, SVG, explain, DSH rules vs reference/dsh_plan.py)"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/cli
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("cli: dsh-plan and dsh-check (errors, JSON and its schemas, SVG, explain, DSH rules vs reference/dsh_plan.py)" PROPERTIES
    TIMEOUT 600 ENVIRONMENT "DSH_PLAN=$<TARGET_FILE:dsh-plan>;DSH_CHECK=$<TARGET_FILE:dsh-check>")
endif()

# --- the explorer page (dsh-plan --html) in headless Chromium: the walkthrough's
# three pages, and n = 1024; screenshots land in tests/artefacts
if(TARGET dsh-plan)
  add_test(NAME "browser: dsh-plan --html explorer in headless Chromium (slider, pixel and rank clicks vs explain_pixel)"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -s -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/browser
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("browser: dsh-plan --html explorer in headless Chromium (slider, pixel and rank clicks vs explain_pixel)"
    PROPERTIES TIMEOUT 600
    ENVIRONMENT "DSH_PLAN=$<TARGET_FILE:dsh-plan>;DSH_ARTEFACTS=${CMAKE_CURRENT_BINARY_DIR}/artefacts")
endif()

# --- the NumPy oracle, and dsh-render against it (pixel-exact tests)
add_test(NAME "reference: NumPy oracle and compare.py"
         COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/reference/tests
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties("reference: NumPy oracle and compare.py" PROPERTIES TIMEOUT 600)
if(TARGET dsh-render)
  # Data the test reads and never downloads: .ci/fetch-test-data.sh fetches it (.ci/test runs it first).
  set(DSH_TEST_DATA ${PROJECT_SOURCE_DIR}/.cache/test-data CACHE PATH "Test data folder filled by .ci/fetch-test-data.sh")
  add_test(NAME "render: dsh-render vs the oracle, n = 1..8, every method and wire format"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/render/test_render.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("render: dsh-render vs the oracle, n = 1..8, every method and wire format" PROPERTIES
    TIMEOUT 1800 ENVIRONMENT "DSH_RENDER=$<TARGET_FILE:dsh-render>;MPIEXEC=${MPIEXEC_EXECUTABLE};DSH_TEST_DATA=${DSH_TEST_DATA}")
  add_test(NAME "render: isosurfaces by depth, grid and interleaved slabs, equal the oracle bit for bit, n = 1..8"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/render/test_isosurface.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("render: isosurfaces by depth, grid and interleaved slabs, equal the oracle bit for bit, n = 1..8"
    PROPERTIES TIMEOUT 1200
    ENVIRONMENT "DSH_RENDER=$<TARGET_FILE:dsh-render>;MPIEXEC=${MPIEXEC_EXECUTABLE};DSH_TEST_DATA=${DSH_TEST_DATA}")
endif()

if(TARGET dsh-mpi-minimal)
  add_test(NAME "examples: dsh-mpi-minimal (padded frame buffer, bounding-rect view) gives the right image at n = 3"
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/mpi/check_mpi_minimal.py ${MPIEXEC_EXECUTABLE}
                   $<TARGET_FILE:dsh-mpi-minimal>)
endif()

# --- the README's usage example is the quickstart example, verbatim, and runs
add_test(NAME "readme: usage example is examples/01-quickstart/main.cpp"
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme/check_readme.py
                 ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/examples/01-quickstart/main.cpp)
if(TARGET dsh-quickstart)
  add_test(NAME "examples: quickstart runs" COMMAND dsh-quickstart)
  set_tests_properties("examples: quickstart runs" PROPERTIES PASS_REGULAR_EXPRESSION "stages, [0-9]+ messages, max alpha difference [0-9.e+-]+ <= [0-9.e+-]+")
endif()
if(TARGET dsh-bench-core)
  add_test(NAME "examples: dsh-bench-core --quick runs" COMMAND dsh-bench-core --quick)
  set_tests_properties("examples: dsh-bench-core --quick runs" PROPERTIES TIMEOUT 300)
endif()
# analyze.py's tables and floor and dsh_bench.py's snapshot on synthetic runs (no MPI run).
add_test(NAME "bench: analyze.py tables, floor and snapshot on synthetic runs"
         COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/examples/bench/test_analyze.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties("bench: analyze.py tables, floor and snapshot on synthetic runs" PROPERTIES TIMEOUT 300)

# --- the docs work in a fresh clone: every relative link and image in README.md,
# docs/ and examples/*/README.md is a file git tracks (not ignored output such as
# results/), anchors name headings, and no figure is quoted for "this machine".
find_package(Git QUIET)
if(GIT_FOUND)
  set(DSH_GIT ${GIT_EXECUTABLE})
else()
  set(DSH_GIT git)
endif()
add_test(NAME "docs: every link in README and docs resolves to a tracked file"
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_links.py --root ${PROJECT_SOURCE_DIR} --git ${DSH_GIT})
add_test(NAME "docs: the link checker catches broken links, anchors and machine wording"
         COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/docs
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties("docs: every link in README and docs resolves to a tracked file"
                     "docs: the link checker catches broken links, anchors and machine wording"
                     PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)

# ======================================================================
# --- hostile input (issue 10): tests/hostile, ctest label "hostile".
# A seeded generator of hostile layouts, schedules, JSON, scenes and volumes
# runs with a fixed seed here; DSH_HOSTILE_SOAK=N runs N times as many cases
# (a soak, outside CI) and DSH_HOSTILE_SEED=S moves the seed. The scale cases
# assert results only: their timeouts are what fails the old, per-pixel
# validator (minutes) and their address-space limit its gigabytes.
# ======================================================================
file(GLOB DSH_HOSTILE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hostile/*.cpp)
add_executable(dsh-hostile ${DSH_HOSTILE_SOURCES} $<TARGET_OBJECTS:dsh_catch_main>)
target_include_directories(dsh-hostile PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hostile)
target_link_libraries(dsh-hostile PRIVATE dsh_test_support)
catch_discover_tests(dsh-hostile TEST_PREFIX "hostile: " PROPERTIES TIMEOUT 120 LABELS hostile)
set(DSH_HOSTILE_PY_ENV "DSH_PLAN=$<TARGET_FILE:dsh-plan>")
if(TARGET dsh-render)
  list(APPEND DSH_HOSTILE_PY_ENV "DSH_RENDER=$<TARGET_FILE:dsh-render>" "MPIEXEC=${MPIEXEC_EXECUTABLE}")
endif()
if(TARGET dsh-plan)
  add_test(NAME "hostile: dsh-plan and dsh-render on hostile files (seeded generator)"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/hostile
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties("hostile: dsh-plan and dsh-render on hostile files (seeded generator)" PROPERTIES
    TIMEOUT 900 LABELS hostile ENVIRONMENT "${DSH_HOSTILE_PY_ENV}")
endif()
