# The build keeps the layers (ARCHITECTURE.md, "The build graph"): scratch copies of real
# stage files, each compiled with exactly its stage's view of the headers, once as they are
# (must build) and once with one include the layer table forbids (must not). The three rules
# once broken are probed, and the CLI's "public headers only". Not part of the default build:
# the test `layering_refuses_forbidden_include` builds them (check.cmake).
set(probe_dir ${CMAKE_CURRENT_BINARY_DIR}/src)
file(MAKE_DIRECTORY ${probe_dir})
set(DISTINCT_LAYERING_PROBES "" CACHE INTERNAL "")

# distinct_layering_probe(NAME STAGE_TARGET OWN_VIEW SOURCE FORBIDDEN_INCLUDE [LIBS ...])
function(distinct_layering_probe name stage_target own_view source forbidden)
  cmake_parse_arguments(P "" "" "LIBS" ${ARGN})
  file(READ ${source} text)
  file(WRITE ${probe_dir}/${name}_allowed.cpp "${text}")
  file(WRITE ${probe_dir}/${name}_forbidden.cpp "#include \"${forbidden}\"  // forbidden by the layer table\n${text}")
  foreach(kind allowed forbidden)
    add_library(layering_${name}_${kind} OBJECT EXCLUDE_FROM_ALL ${probe_dir}/${name}_${kind}.cpp)
    target_link_libraries(layering_${name}_${kind} PRIVATE ${stage_target} ${P_LIBS})
    target_include_directories(layering_${name}_${kind} PRIVATE ${own_view})
    target_compile_features(layering_${name}_${kind} PRIVATE cxx_std_20)
  endforeach()
  set(DISTINCT_LAYERING_PROBES ${DISTINCT_LAYERING_PROBES} "${name}|${forbidden}" CACHE INTERNAL "")
endfunction()

set(engine ${PROJECT_SOURCE_DIR}/engine)
set(layers ${PROJECT_BINARY_DIR}/engine/layers)
# distinction -> retrieval (rank_key and strict_dcg lived in retrieval/)
distinct_layering_probe(distinction_uses_retrieval distinct_distinction ${layers}/own/distinction
  ${engine}/distinction/measures.cpp retrieval/retriever.h)
# store -> sqlfn (the store registered the SQL functions itself)
distinct_layering_probe(store_uses_sqlfn distinct_store ${layers}/own/store
  ${engine}/store/sqlite.cpp distinct/sql_functions.h LIBS SQLite::SQLite3)
# sqlfn -> store internals (it opened its own detail::Connection)
distinct_layering_probe(sqlfn_uses_store_internals distinct_sqlfn ${layers}/own/sqlfn
  ${engine}/sqlfn/retrieve.cpp store/sqlite.h LIBS SQLite::SQLite3)
# a pure stage -> the store
distinct_layering_probe(retrieval_uses_store distinct_retrieval ${layers}/own/retrieval
  ${engine}/retrieval/paired.cpp store/tables.h)
# the CLI -> engine internals (mpi_runner.cpp included util/clock.h)
add_library(layering_cli_view INTERFACE)
target_include_directories(layering_cli_view INTERFACE ${DISTINCT_CLI_VIEW} ${PROJECT_SOURCE_DIR}/cli)
target_link_libraries(layering_cli_view INTERFACE distinct CLI11::CLI11)
distinct_layering_probe(cli_uses_engine_internals layering_cli_view ${PROJECT_SOURCE_DIR}/cli
  ${PROJECT_SOURCE_DIR}/cli/remove.cpp util/clock.h)

add_test(NAME layering_refuses_forbidden_include
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} "-DPROBES=${DISTINCT_LAYERING_PROBES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check.cmake)
# It runs the build tool in this build tree: alone, so no other test's build overlaps it.
set_tests_properties(layering_refuses_forbidden_include PROPERTIES RUN_SERIAL TRUE)

add_test(NAME architecture_graph
  COMMAND ${CMAKE_COMMAND} -DDOC=${PROJECT_SOURCE_DIR}/ARCHITECTURE.md -DGRAPH=${PROJECT_BINARY_DIR}/engine/layers/graph.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/graph_check.cmake)
