# Runs CMD with ARGS (a ;-list) and fails unless it exits with EXPECTED.
execute_process(COMMAND ${CMD} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL EXPECTED)
  message(FATAL_ERROR "expected exit ${EXPECTED}, got ${rc}\nstdout:\n${out}\nstderr:\n${err}")
endif()
