# Installs the build tree into a scratch prefix, then configures, builds and
# runs tests/cmake/consumer and the standalone examples against it with
# find_package(dsh) — what a user's project does.
file(REMOVE_RECURSE ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
run(${CMAKE_COMMAND} --install ${DSH_BUILD_DIR} --prefix ${WORK_DIR}/prefix)
foreach(project consumer:${DSH_SOURCE_DIR}/tests/cmake/consumer quickstart:${DSH_SOURCE_DIR}/examples/01-quickstart
                plan:${DSH_SOURCE_DIR}/examples/02-schedule)
  string(REPLACE ":" ";" parts ${project})
  list(GET parts 0 name)
  list(GET parts 1 source)
  run(${CMAKE_COMMAND} -S ${source} -B ${WORK_DIR}/${name} -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX}
      -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release)
  run(${CMAKE_COMMAND} --build ${WORK_DIR}/${name})
endforeach()
run(${WORK_DIR}/consumer/consumer)
run(${WORK_DIR}/quickstart/dsh-quickstart)
run(${WORK_DIR}/plan/dsh-plan --grid 2x2x2 --screen 64x64 --tiles 2x2 --print-tasks 0)
