# Fails unless FILE exists and is exactly SIZE bytes.
file(SIZE ${FILE} actual)
if(NOT actual EQUAL SIZE)
  message(FATAL_ERROR "${FILE}: ${actual} bytes, expected ${SIZE}")
endif()
