# `distinct ingest --sigma 1.5 --no-normalize` on a fresh database: the parameter set it makes
# carries those descriptor parameters (printed by SQL for the test's regular expression).
file(REMOVE ${DB} ${DB}-wal ${DB}-shm)
execute_process(COMMAND ${CLI} init ${DB} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "init failed")
endif()
execute_process(COMMAND ${CLI} ingest ${DB} ${MESH} -n 4 --sigma 1.5 --no-normalize RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ingest --sigma failed")
endif()
execute_process(COMMAND ${CLI} sql ${DB} "SELECT parameters FROM parameter_sets" -f csv OUTPUT_VARIABLE out RESULT_VARIABLE rc)
message("${out}")
