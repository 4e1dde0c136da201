# A user's project that asks for the base package only (no components): it
# builds against dsh::dsh, and the lookup leaves nothing behind that was not
# asked for — no MPI, GLM or nlohmann_json variables or targets, and no new
# variable or cache entry that is not dsh's own (dsh_*).
cmake_minimum_required(VERSION 3.21)
project(dsh-consumer-base LANGUAGES CXX)

get_cmake_property(variables_before VARIABLES)
get_cmake_property(cache_before CACHE_VARIABLES)
find_package(dsh 0.1 CONFIG REQUIRED)
get_cmake_property(variables_after VARIABLES)
get_cmake_property(cache_after CACHE_VARIABLES)

foreach(v IN LISTS variables_after cache_after)
  if(NOT v IN_LIST variables_before AND NOT v IN_LIST cache_before AND NOT v MATCHES "^(dsh_|variables_before$|cache_before$)")
    message(FATAL_ERROR "find_package(dsh) without components set ${v} = '${${v}}' in the caller's scope")
  endif()
endforeach()
foreach(v MPI_FOUND MPI_CXX_FOUND MPI_CXX_SKIP_MPICXX MPI_CXX_COMPILE_DEFINITIONS glm_FOUND glm_DIR
          nlohmann_json_FOUND nlohmann_json_DIR dsh_json_FOUND dsh_mpi_FOUND dsh_scene_FOUND)
  if(DEFINED ${v})
    message(FATAL_ERROR "find_package(dsh) without components defined ${v}")
  endif()
endforeach()
foreach(t dsh::json dsh::mpi dsh::scene MPI::MPI_CXX glm::glm nlohmann_json::nlohmann_json)
  if(TARGET ${t})
    message(FATAL_ERROR "find_package(dsh) without components created target ${t}")
  endif()
endforeach()

add_executable(consumer-base main.cpp)
target_link_libraries(consumer-base PRIVATE dsh::dsh)
