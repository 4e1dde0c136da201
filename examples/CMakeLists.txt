# Examples, numbered by topic. Each also builds on its own against an
# installed dsh (find_package), like a user's project would.
add_subdirectory(01-quickstart)
if(TARGET dsh::json AND TARGET dsh::scene)
  add_subdirectory(02-schedule)
endif()
if(TARGET dsh::mpi)
  add_subdirectory(03-mpi-minimal)
  if(TARGET dsh::json AND TARGET dsh::scene)
    add_subdirectory(04-volume-render)
  endif()
endif()
add_subdirectory(bench)
