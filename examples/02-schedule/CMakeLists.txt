cmake_minimum_required(VERSION 3.21)
if(PROJECT_IS_TOP_LEVEL OR NOT DEFINED PROJECT_NAME)
  project(dsh-plan LANGUAGES CXX)
endif()
if(NOT TARGET dsh::json OR NOT TARGET dsh::scene)
  find_package(dsh CONFIG REQUIRED COMPONENTS json scene)
endif()
find_package(CLI11 CONFIG REQUIRED)

# The explorer page (dsh-plan --html) is explorer.html, compiled in as a raw
# string; editing it reruns this step. configure_file rewrites the header only
# when the page changed, so a reconfigure does not rebuild dsh-plan.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/explorer.html)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/explorer.html DSH_EXPLORER_PAGE)
string(FIND "${DSH_EXPLORER_PAGE}" ")dsh_page\"" DSH_EXPLORER_CLASH)
if(NOT DSH_EXPLORER_CLASH EQUAL -1)
  message(FATAL_ERROR "explorer.html contains the raw-string delimiter )dsh_page\"")
endif()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/explorer_page.hpp.in
     "// Generated from examples/02-schedule/explorer.html; do not edit.\n#pragma once\n"
     "inline constexpr const char* explorer_page = R\"dsh_page(${DSH_EXPLORER_PAGE})dsh_page\";\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/explorer_page.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/explorer_page.hpp COPYONLY)

add_executable(dsh-plan dsh_plan.cpp)
target_include_directories(dsh-plan PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(dsh-plan PRIVATE dsh::json dsh::scene CLI11::CLI11)
if(TARGET dsh_warnings)
  target_link_libraries(dsh-plan PRIVATE dsh_warnings)
endif()
# The page is one string literal of about 30 kB, longer than ISO C++'s minimum.
target_compile_options(dsh-plan PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wno-overlength-strings>)

# dsh-check: a schedule from anywhere against its layout (the same validator).
add_executable(dsh-check dsh_check.cpp)
target_link_libraries(dsh-check PRIVATE dsh::json CLI11::CLI11)
if(TARGET dsh_warnings)
  target_link_libraries(dsh-check PRIVATE dsh_warnings)
endif()

# Installed beside the headers (bin/), so that a project's CI that finds dsh
# also finds dsh-check: find_program(DSH_CHECK dsh-check HINTS ${dsh_DIR}/../../../bin).
if(NOT DEFINED DSH_BUILD_TOOLS OR DSH_BUILD_TOOLS)
  include(GNUInstallDirs)
  install(TARGETS dsh-plan dsh-check RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
