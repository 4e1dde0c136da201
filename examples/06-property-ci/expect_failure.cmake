# The planted bug must be caught, readably, twice:
#  1. the property fails (exit 1) and rank 0's report names the shrunk layout,
#     the differing pixel and its contributors;
#  2. the schedule the buggy compositor ran fails dsh-check (exit 1), which
#     names the planted stage; the correct compositor's schedule passes.
# -DMPIEXEC -DNP -DPROGRAM -DCORRECT -DDSH_CHECK -DSTAGE -DWORK
set(ENV{OMPI_ALLOW_RUN_AS_ROOT} 1)
set(ENV{OMPI_ALLOW_RUN_AS_ROOT_CONFIRM} 1)
set(ENV{OMPI_MCA_rmaps_base_oversubscribe} 1)
set(ENV{PRTE_MCA_rmaps_default_mapping_policy} :oversubscribe)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/planted ${WORK}/correct)

execute_process(COMMAND ${MPIEXEC} -n ${NP} ${PROGRAM} --write-schedule ${WORK}/planted
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "the planted bug was not caught: exit status ${rc}, expected 1")
endif()
foreach(words "Falsifiable after" "layout: screen " "differs from the front-to-back composite" "contributors front to back:"
              "expected (" "got      (")
  string(FIND "${out}${err}" "${words}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the failure report lacks \"${words}\"")
  endif()
endforeach()

if(NOT DSH_CHECK)
  message(FATAL_ERROR "no dsh-check: build examples/02-schedule and configure with -DDSH_CHECK=PATH")
endif()
execute_process(COMMAND ${DSH_CHECK} --layout ${WORK}/planted/layout.json --schedule ${WORK}/planted/schedule.json
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "dsh-check did not reject the planted schedule: exit status ${rc}")
endif()
string(REGEX MATCH "INVALID: [^\n]*stage ${STAGE},[^\n]*" line "${out}")
if(line STREQUAL "")
  message(FATAL_ERROR "dsh-check's verdict does not name stage ${STAGE}")
endif()
string(FIND "${out}" "rule broken: " at)
if(at EQUAL -1)
  message(FATAL_ERROR "dsh-check's report lacks the rule broken")
endif()

execute_process(COMMAND ${MPIEXEC} -n ${NP} ${CORRECT} --write-schedule ${WORK}/correct
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the correct compositor failed: ${out}${err}")
endif()
execute_process(COMMAND ${DSH_CHECK} --layout ${WORK}/correct/layout.json --schedule ${WORK}/correct/schedule.json
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "dsh-check rejected the correct compositor's schedule: ${out}${err}")
endif()
message(STATUS "${out}")
