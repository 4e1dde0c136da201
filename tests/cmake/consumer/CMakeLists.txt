# A user's project: finds the installed dsh and builds against dsh::dsh and dsh::json.
cmake_minimum_required(VERSION 3.21)
project(dsh-consumer LANGUAGES CXX)
find_package(dsh 0.1 CONFIG REQUIRED COMPONENTS json scene)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dsh::dsh dsh::json dsh::scene)
if(TARGET dsh::mpi)
  message(STATUS "dsh::mpi is available")
endif()
