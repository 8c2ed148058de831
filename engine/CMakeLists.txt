# The distinct library: one object library per pipeline stage folder, linked into the one
# installed libdistinct (ARCHITECTURE.md, "The build graph"). A stage sees only what it links:
# its own folder (private headers included), and of each stage it links the public headers it
# owns (engine/include/distinct/) and the internal headers it offers the stages above it.
# Each stage's view is a folder of links made at configure time (build/engine/layers/), so
# an include of a header the stage may not use is "No such file" at compile time; the test
# `layering_refuses_forbidden_include` (tests/layering/) shows it.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(DISTINCT_LAYERS ${CMAKE_CURRENT_BINARY_DIR}/layers)
file(REMOVE_RECURSE ${DISTINCT_LAYERS})
set(DISTINCT_STAGES "" CACHE INTERNAL "")

# distinct_stage(NAME SOURCES ... [PUBLIC h ...] [OFFERS h ...] [USES stage ...] [LIBS lib ...])
#   PUBLIC: the headers of engine/include/distinct/ this stage owns;
#   OFFERS: its internal headers (engine/NAME/) other stages may include;
#   USES:   the stages below it whose PUBLIC and OFFERS headers it sees (transitively);
#   LIBS:   external libraries it compiles against.
function(distinct_stage name)
  cmake_parse_arguments(S "" "" "SOURCES;PUBLIC;OFFERS;USES;LIBS" ${ARGN})
  set(offer ${DISTINCT_LAYERS}/offer/${name})
  set(own ${DISTINCT_LAYERS}/own/${name})
  file(MAKE_DIRECTORY ${offer}/distinct ${offer}/${name} ${own})
  foreach(h IN LISTS S_PUBLIC)
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/include/distinct/${h} ${offer}/distinct/${h} SYMBOLIC)
  endforeach()
  foreach(h IN LISTS S_OFFERS)
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${name}/${h} ${offer}/${name}/${h} SYMBOLIC)
  endforeach()
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${name} ${own}/${name} SYMBOLIC)
  add_library(distinct_${name} OBJECT ${S_SOURCES})
  target_include_directories(distinct_${name} INTERFACE $<BUILD_INTERFACE:${offer}> PRIVATE ${own} ${offer})
  set(uses "")
  foreach(u IN LISTS S_USES)
    list(APPEND uses distinct_${u})
  endforeach()
  target_link_libraries(distinct_${name} PUBLIC ${uses} PRIVATE ${S_LIBS})
  target_compile_features(distinct_${name} PUBLIC cxx_std_20)
  target_compile_definitions(distinct_${name} PRIVATE EIGEN_NO_DEBUG EIGEN_FAST_MATH=0)
  distinct_target_flags(distinct_${name})
  set(DISTINCT_STAGES ${DISTINCT_STAGES} ${name} CACHE INTERNAL "")
  # One line of the build graph (ARCHITECTURE.md shows it; the test architecture_graph compares).
  list(JOIN S_USES " " uses_text)
  list(JOIN S_LIBS " " libs_text)
  if(uses_text STREQUAL "")
    set(uses_text "-")
  endif()
  if(NOT libs_text STREQUAL "")
    set(libs_text " + ${libs_text}")
  endif()
  set_property(GLOBAL APPEND_STRING PROPERTY DISTINCT_GRAPH "distinct_${name}: ${uses_text}${libs_text}\n")
endfunction()
set_property(GLOBAL PROPERTY DISTINCT_GRAPH "")

# The version header is generated and every stage may read it.
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/distinct/version.h @ONLY)

distinct_stage(util
  SOURCES util/status.cpp util/sha256.cpp
  PUBLIC status.h
  OFFERS atomic_file.h blas.h clock.h failure.h huge_pages.h norms.h parallel.h random.h sha256.h text.h vec3d.h)
# SYSTEM: their headers' own warnings (OpenBLAS's C99 _Complex under clang) are not ours.
target_include_directories(distinct_util SYSTEM INTERFACE ${DISTINCT_CBLAS_INCLUDE_DIR})
target_include_directories(distinct_util PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
distinct_stage(mesh
  SOURCES mesh/builder.cpp mesh/read_off.cpp mesh/read_ply.cpp mesh/read_obj.cpp mesh/load.cpp mesh/frame.cpp mesh/distance.cpp
  PUBLIC mesh.h USES util LIBS tinyobjloader::tinyobjloader)
distinct_stage(sample SOURCES sample/stratified.cpp PUBLIC sample.h USES mesh)
distinct_stage(descriptor
  SOURCES descriptor/gedt.cpp descriptor/spherical_harmonics.cpp descriptor/hsd.cpp descriptor/projection.cpp
  PUBLIC descriptor.h projection.h OFFERS parameters.h USES sample LIBS Eigen3::Eigen)
distinct_stage(classify SOURCES classify/cla.cpp PUBLIC classification.h USES util)
# FLANN (header-only use) is ann's alone.
add_library(distinct_flann INTERFACE)
target_include_directories(distinct_flann SYSTEM INTERFACE ${DISTINCT_FLANN_INCLUDE_DIR})
# faiss (Debian's static libfaiss, with OpenMP) for the ivfpq index: ann's alone.
distinct_stage(ann SOURCES ann/flann_index.cpp ann/flann_stream.cpp ann/merge.cpp ann/ivfpq.cpp ann/params.cpp PUBLIC ann.h
  USES util LIBS distinct_flann faiss OpenMP::OpenMP_CXX)
distinct_stage(distinction
  SOURCES distinction/metrics.cpp distinction/strict.cpp distinction/profiles.cpp distinction/profile_runner.cpp
          distinction/measures.cpp distinction/vertex_maps.cpp distinction/approximate.cpp distinction/pair_cover.cpp
          distinction/reuse_plan.cpp distinction/counted.cpp
  PUBLIC distinction.h metrics.h profile_runner.h OFFERS pair_cover.h relevant_ranks.h reuse_plan.h strict.h USES ann sample)
distinct_stage(retrieval
  SOURCES retrieval/select.cpp retrieval/match.cpp retrieval/matcher.cpp retrieval/predict.cpp retrieval/paired.cpp
          retrieval/saliency.cpp retrieval/centroid.cpp retrieval/retriever.cpp retrieval/fusion.cpp
          retrieval/leave_one_out.cpp retrieval/nearest.cpp
  PUBLIC retrieval.h evaluation.h OFFERS retriever.h nearest.h USES distinction descriptor LIBS Eigen3::Eigen)
distinct_stage(render SOURCES render/export.cpp render/raster.cpp render/views.cpp render/picture.cpp render/text.cpp PUBLIC render.h USES mesh LIBS PNG::PNG)
distinct_stage(simplify SOURCES simplify/simplify.cpp PUBLIC simplify.h USES mesh)
distinct_stage(synth SOURCES synth/shapes.cpp synth/demo.cpp PUBLIC synth.h USES mesh)
distinct_stage(store
  SOURCES store/sqlite.cpp store/schema.cpp store/database.cpp store/sql_query.cpp store/classify.cpp store/ingest.cpp store/ingest_inputs.cpp store/ingest_write.cpp store/recompute.cpp store/recompute_exact.cpp store/recompute_stream.cpp store/recompute_reuse.cpp store/recompute_approx.cpp store/recompute_write.cpp
          store/ann_store.cpp store/tables.cpp store/tables_profiles.cpp store/tables_runs.cpp store/read.cpp store/corpus.cpp store/evaluate.cpp store/query.cpp store/query_run.cpp store/target_sets.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/embedded_sql.cpp
  PUBLIC store.h store_reads.h store_rows.h store_work.h OFFERS hooks.h USES classify retrieval LIBS SQLite::SQLite3)
distinct_stage(sqlfn
  SOURCES sqlfn/scalar.cpp sqlfn/vtab.cpp sqlfn/similar_regions.cpp sqlfn/retrieve.cpp sqlfn/register.cpp
  PUBLIC sql_functions.h USES store LIBS SQLite::SQLite3)
include(${PROJECT_SOURCE_DIR}/cmake/embed_sql.cmake)
distinct_embed_sql(${CMAKE_CURRENT_BINARY_DIR}/embedded_sql.cpp)

get_property(graph GLOBAL PROPERTY DISTINCT_GRAPH)
file(WRITE ${DISTINCT_LAYERS}/graph.txt "${graph}")

add_library(distinct SHARED)
foreach(stage IN LISTS DISTINCT_STAGES)
  target_sources(distinct PRIVATE $<TARGET_OBJECTS:distinct_${stage}>)
endforeach()
add_library(distinct::distinct ALIAS distinct)
set_target_properties(distinct PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR} LINKER_LANGUAGE CXX)
target_include_directories(distinct
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The headers use C++20 (std::span): a consumer gets the standard with the target,
# whatever it sets itself.
target_compile_features(distinct PUBLIC cxx_std_20)
target_link_libraries(distinct PRIVATE tinyobjloader::tinyobjloader SQLite::SQLite3 PNG::PNG ${DISTINCT_BLAS_LIBRARY}
  ${DISTINCT_LZ4_LIBRARY} faiss OpenMP::OpenMP_CXX Threads::Threads)
distinct_target_flags(distinct)
# GCC 12 reports a false (maybe-)uninitialized inside its own AVX-512 intrinsics when inlining
# Eigen's packet code (Eigen issue 2558); silence only that, only where Eigen is used.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(DISTINCT_EIGEN_WARNING_FIX -Wno-maybe-uninitialized -Wno-uninitialized CACHE INTERNAL "")
else()
  set(DISTINCT_EIGEN_WARNING_FIX "" CACHE INTERNAL "")
endif()
# Neighbour lists are merged with points added later, their distances recomputed with
# FLANN's L2 functor: the bits must be those FLANN's search computed, so no FMA contraction
# (which the compiler may apply differently where the functor is inlined).
set_source_files_properties(ann/flann_index.cpp ann/merge.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
# Vertex maps: without -fno-trapping-math GCC does not if-convert the clamps of the weights'
# exponent, and the weight loop ran scalar (~4x slower). No value changes (FP exceptions are
# never enabled); not -ffast-math, which would fold the exponential's rounding away.
set_source_files_properties(distinction/vertex_maps.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
set_source_files_properties(descriptor/spherical_harmonics.cpp descriptor/projection.cpp retrieval/retriever.cpp PROPERTIES COMPILE_OPTIONS "${DISTINCT_EIGEN_WARNING_FIX}")

# What the CLI may see besides the public headers: util/atomic_file.h (ARCHITECTURE.md).
set(DISTINCT_CLI_VIEW ${DISTINCT_LAYERS}/cli)
file(MAKE_DIRECTORY ${DISTINCT_CLI_VIEW}/util)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/util/atomic_file.h ${DISTINCT_CLI_VIEW}/util/atomic_file.h SYMBOLIC)
set(DISTINCT_CLI_VIEW ${DISTINCT_CLI_VIEW} PARENT_SCOPE)

# The loadable SQLite extension (sqlfn/extension.cpp): the SQL functions for the sqlite3
# shell and other hosts; installed beside the library, which it finds there ($ORIGIN).
add_library(distinct_sqlite MODULE sqlfn/extension.cpp)
target_link_libraries(distinct_sqlite PRIVATE distinct SQLite::SQLite3)
set_target_properties(distinct_sqlite PROPERTIES PREFIX "lib" OUTPUT_NAME distinct_sqlite INSTALL_RPATH "$ORIGIN")
distinct_target_flags(distinct_sqlite)
install(TARGETS distinct_sqlite LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
