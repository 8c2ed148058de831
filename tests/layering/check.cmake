# Builds each layering probe (CMakeLists.txt here): the scratch copy as it is must build; the
# copy with the forbidden include must fail, and for that include ("No such file"), not for
# anything else.
foreach(probe IN LISTS PROBES)
  string(REPLACE "|" ";" parts "${probe}")
  list(GET parts 0 name)
  list(GET parts 1 header)
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${BUILD_DIR} --target layering_${name}_allowed
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name}: the unmodified copy does not build, so the probe proves nothing:\n${out}${err}")
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${BUILD_DIR} --target layering_${name}_forbidden
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0)
    message(FATAL_ERROR "${name}: the build accepted #include \"${header}\", which the layer table forbids")
  endif()
  string(FIND "${out}${err}" "${header}: No such file" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "${name}: the build failed, but not for the forbidden include \"${header}\":\n${out}${err}")
  endif()
  message(STATUS "${name}: #include \"${header}\" refused (No such file); the copy without it builds")
endforeach()
