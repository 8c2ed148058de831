# The Python module (issue 21): build/python/distinct/ is an importable package
# (PYTHONPATH=build/python), installed with the library under Python's site-packages layout
# (lib/python3/dist-packages/distinct). Built against Debian's interpreter by default
# (/usr/bin/python3, which the Debian numpy and pytest packages serve).
# NO_EXTRAS: no link-time optimisation (its serial-LTRANS note is a build warning).
pybind11_add_module(distinct_python MODULE NO_EXTRAS module.cpp support.cpp database_reads.cpp database_work.cpp)
set_target_properties(distinct_python PROPERTIES OUTPUT_NAME _distinct
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/distinct
  # Finds libdistinct beside it in the build tree and in the install tree.
  BUILD_RPATH "$<TARGET_FILE_DIR:distinct>" INSTALL_RPATH "$ORIGIN/../../../../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(distinct_python PRIVATE distinct::distinct)
distinct_target_flags(distinct_python)
configure_file(distinct/__init__.py ${PROJECT_BINARY_DIR}/python/distinct/__init__.py COPYONLY)
configure_file(_version.py.in ${PROJECT_BINARY_DIR}/python/distinct/_version.py @ONLY)
set(DISTINCT_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING "Where `cmake --install` puts the distinct package")
install(TARGETS distinct_python LIBRARY DESTINATION ${DISTINCT_PYTHON_INSTALL_DIR}/distinct)
install(FILES ${PROJECT_BINARY_DIR}/python/distinct/__init__.py ${PROJECT_BINARY_DIR}/python/distinct/_version.py
  DESTINATION ${DISTINCT_PYTHON_INSTALL_DIR}/distinct)
