# Installs the build tree into a scratch prefix, moves the prefix elsewhere (the install tree
# must hold no path of the build or the source, and be relocatable), then builds and runs
# tests/cli/consumer against it three ways: find_package with no C++ standard set, with C++17
# set (the target must bring the C++20 its headers need), and through pkg-config.
# cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... [-DLINK_FLAGS=...] -P install_test.cmake
# (LINK_FLAGS: e.g. the sanitizer runtime when the library was built with sanitizers)
file(REMOVE_RECURSE ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
  message(STATUS "${out}${err}")
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/staged)
file(RENAME ${WORK_DIR}/staged ${WORK_DIR}/prefix)
# No build or source path anywhere in the installed files (binaries included, their strings,
# when CHECK_BINARIES: a build without debug information).
file(GLOB_RECURSE installed LIST_DIRECTORIES false ${WORK_DIR}/prefix/*)
list(LENGTH installed n)
if(n LESS 5)
  message(FATAL_ERROR "install tree too small: ${installed}")
endif()
set(paths)
foreach(p ${BUILD_DIR} ${SOURCE_DIR} ${WORK_DIR}/staged)
  string(REGEX REPLACE "([][+.*()^$?|\\])" "\\\\\\1" p "${p}")
  list(APPEND paths "${p}")
endforeach()
foreach(f ${installed})
  # Binaries with debug information (-g: RelWithDebInfo, Debug) name their compilation
  # directory by design; they are checked only in builds without it.
  file(READ ${f} magic LIMIT 4 HEX)
  if(magic STREQUAL "7f454c46" AND NOT CHECK_BINARIES)
    continue()
  endif()
  foreach(p ${paths})
    file(STRINGS ${f} hits REGEX "${p}")
    if(hits)
      message(FATAL_ERROR "${f} holds the path ${p}: ${hits}")
    endif()
  endforeach()
endforeach()
foreach(std none 17)
  set(flags)
  if(NOT std STREQUAL "none")
    set(flags -DCMAKE_CXX_STANDARD=${std})
  endif()
  run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/cli/consumer -B ${WORK_DIR}/build-${std} -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix
      -DCMAKE_BUILD_TYPE=Release "-DCMAKE_EXE_LINKER_FLAGS=${LINK_FLAGS}" ${flags})
  run(${CMAKE_COMMAND} --build ${WORK_DIR}/build-${std})
  run(${WORK_DIR}/build-${std}/app)
endforeach()
# The build that later tests use (consumer_on_demo).
file(CREATE_LINK ${WORK_DIR}/build-none ${WORK_DIR}/build SYMBOLIC)
# pkg-config: compile and link by hand with what it says, run.
file(GLOB_RECURSE pc ${WORK_DIR}/prefix/*/distinct.pc)
get_filename_component(pcdir "${pc}" DIRECTORY)
find_program(PKG_CONFIG NAMES pkg-config pkgconf REQUIRED)
execute_process(COMMAND ${CMAKE_COMMAND} -E env PKG_CONFIG_PATH=${pcdir} ${PKG_CONFIG} --cflags --libs distinct
  OUTPUT_VARIABLE pcflags OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT pcflags MATCHES "-std=c\\+\\+20")
  message(FATAL_ERROR "pkg-config distinct: ${rc} '${pcflags}'")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env PKG_CONFIG_PATH=${pcdir} ${PKG_CONFIG} --modversion distinct
  OUTPUT_VARIABLE pcversion OUTPUT_STRIP_TRAILING_WHITESPACE)
separate_arguments(pcflags UNIX_COMMAND "${pcflags}")
string(REGEX MATCH "-L([^ ;]+)" libdir_flag "${pcflags}")
run(c++ ${SOURCE_DIR}/tests/cli/consumer/main.cpp -o ${WORK_DIR}/app-pkgconfig ${pcflags} -Wl,-rpath,${CMAKE_MATCH_1} ${LINK_FLAGS})
run(${WORK_DIR}/app-pkgconfig)
message(STATUS "pkg-config: distinct ${pcversion}")
# The installed command line runs from the moved prefix (its RUNPATH finds the library there,
# not in the build tree) and does real work: a database made, described, listed.
# (OpenMPI's own allocations are not ours to free: no leak report for them under the sanitizers.)
run(${WORK_DIR}/prefix/bin/distinct --version)
if(EXISTS ${WORK_DIR}/prefix/bin/distinct-mpi)
  run(${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0 ${WORK_DIR}/prefix/bin/distinct-mpi --version)
endif()
run(${WORK_DIR}/prefix/bin/distinct generate cup ${WORK_DIR}/cup.off)
run(${WORK_DIR}/prefix/bin/distinct init ${WORK_DIR}/cli.db)
run(${WORK_DIR}/prefix/bin/distinct ingest ${WORK_DIR}/cli.db ${WORK_DIR}/cup.off -n 4 --class cups)
execute_process(COMMAND ${WORK_DIR}/prefix/bin/distinct ls ${WORK_DIR}/cli.db RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "cup")
  message(FATAL_ERROR "the installed distinct from the moved prefix: ${rc} ${out} ${err}")
endif()
message(STATUS "installed CLI from the moved prefix: ok")
# The Python package, where built: imports from the moved prefix and finds its library there
# (no ';' in the code: run() would split the argument there).
if(PYTHON AND EXISTS ${WORK_DIR}/prefix/lib/python3/dist-packages/distinct)
  run(${CMAKE_COMMAND} -E env PYTHONPATH=${WORK_DIR}/prefix/lib/python3/dist-packages ${PYTHON} -c
      "import distinct\nprint('python: distinct', distinct.__version__, 'from', distinct.__file__)\nassert distinct.__file__.startswith('${WORK_DIR}/prefix/')")
endif()
