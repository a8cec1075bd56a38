# Runs CMD with ARGS (a ;-list) and fails unless it exits with EXPECTED and every file in
# EXPECT_FILES (a ;-list, optional) exists afterwards.
execute_process(COMMAND ${CMD} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL EXPECTED)
  message(FATAL_ERROR "expected exit ${EXPECTED}, got ${rc}\nstdout:\n${out}\nstderr:\n${err}")
endif()
foreach(f IN LISTS EXPECT_FILES)
  if(NOT EXISTS "${f}")
    message(FATAL_ERROR "expected file ${f} to exist\nstderr:\n${err}")
  endif()
endforeach()
# Optional: STDOUT_REGEX must match the standard output; MATCH_FILE must exist and match
# MATCH_REGEX.
if(DEFINED STDOUT_REGEX AND NOT out MATCHES "${STDOUT_REGEX}")
  message(FATAL_ERROR "stdout does not match '${STDOUT_REGEX}':\n${out}")
endif()
if(DEFINED MATCH_FILE)
  file(READ "${MATCH_FILE}" content)
  if(NOT content MATCHES "${MATCH_REGEX}")
    message(FATAL_ERROR "${MATCH_FILE} does not match '${MATCH_REGEX}'")
  endif()
endif()
