# A project that takes dsh with FetchContent instead of an installed package
# (examples/06-property-ci/README.md) and runs dsh::testing's property on a
# compositor of its own. DSH_SOURCE_DIR: where dsh is (a git URL in real use).
cmake_minimum_required(VERSION 3.21)
project(dsh-consumer-fetchcontent LANGUAGES CXX)
include(FetchContent)
FetchContent_Declare(dsh SOURCE_DIR ${DSH_SOURCE_DIR})
FetchContent_MakeAvailable(dsh)
if(TARGET dsh-plan OR TARGET dsh-unit)
  message(FATAL_ERROR "dsh as a subproject built its tools or tests")
endif()
add_executable(consumer-fetchcontent main.cpp)
target_link_libraries(consumer-fetchcontent PRIVATE dsh::testing)
