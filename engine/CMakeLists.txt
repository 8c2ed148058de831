# The distinct library: one folder per pipeline stage; public headers in include/distinct/.
add_library(distinct SHARED
  util/status.cpp
  mesh/builder.cpp
  mesh/read_off.cpp
  mesh/read_ply.cpp
  mesh/read_obj.cpp
  mesh/load.cpp
  mesh/frame.cpp
  mesh/distance.cpp
  sample/stratified.cpp
  descriptor/gedt.cpp
  descriptor/spherical_harmonics.cpp
  descriptor/hsd.cpp
  descriptor/projection.cpp
  classify/cla.cpp
  retrieval/metrics.cpp
  retrieval/select.cpp
  retrieval/match.cpp
  retrieval/matcher.cpp
  retrieval/predict.cpp
  retrieval/paired.cpp
  retrieval/strict.cpp
  retrieval/saliency.cpp
  retrieval/centroid.cpp
  retrieval/retriever.cpp
  retrieval/fusion.cpp
  retrieval/leave_one_out.cpp
  render/export.cpp
  render/raster.cpp
  render/text.cpp
  simplify/simplify.cpp
  synth/shapes.cpp
  synth/demo.cpp
  util/sha256.cpp
  store/sqlite.cpp
  store/schema.cpp
  store/database.cpp
  store/classify.cpp
  store/ingest.cpp
  store/recompute.cpp
  store/ann_store.cpp
  store/tables.cpp
  store/read.cpp
  store/corpus.cpp
  store/evaluate.cpp
  store/query.cpp
  distinction/profiles.cpp
  distinction/profile_runner.cpp
  distinction/measures.cpp
  distinction/vertex_maps.cpp
  distinction/approximate.cpp
  distinction/pair_cover.cpp
  ann/flann_index.cpp
  ann/flann_stream.cpp
  sqlfn/sql_functions.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_sql.cpp
)
include(${PROJECT_SOURCE_DIR}/cmake/embed_sql.cmake)
distinct_embed_sql(${CMAKE_CURRENT_BINARY_DIR}/embedded_sql.cpp)
add_library(distinct::distinct ALIAS distinct)
set_target_properties(distinct PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
# distinct/version.h, generated beside the headers (installed with them).
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/distinct/version.h @ONLY)
target_include_directories(distinct
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The headers use C++20 (std::span): a consumer gets the standard with the target,
# whatever it sets itself.
target_compile_features(distinct PUBLIC cxx_std_20)
target_link_libraries(distinct PRIVATE Eigen3::Eigen tinyobjloader::tinyobjloader SQLite::SQLite3 PNG::PNG ${DISTINCT_BLAS_LIBRARY}
  ${DISTINCT_LZ4_LIBRARY} Threads::Threads)
# SYSTEM: their headers' own warnings (OpenBLAS's C99 _Complex under clang) are not ours.
target_include_directories(distinct SYSTEM PRIVATE ${DISTINCT_CBLAS_INCLUDE_DIR} ${DISTINCT_FLANN_INCLUDE_DIR})
# EIGEN_FAST_MATH=0: Eigen's vectorized float sqrt would otherwise be an approximation that
# differs from the scalar one, and results would depend on buffer alignment.
target_compile_definitions(distinct PRIVATE EIGEN_NO_DEBUG EIGEN_FAST_MATH=0)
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
set_source_files_properties(ann/flann_index.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
# Vertex maps: without -fno-trapping-math GCC does not if-convert the clamps of the weights'
# exponent, and the weight loop ran scalar (~4x slower). No value changes (FP exceptions are
# never enabled); not -ffast-math, which would fold the exponential's rounding away.
set_source_files_properties(distinction/vertex_maps.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
set_source_files_properties(descriptor/spherical_harmonics.cpp descriptor/projection.cpp retrieval/retriever.cpp PROPERTIES COMPILE_OPTIONS "${DISTINCT_EIGEN_WARNING_FIX}")

# The loadable SQLite extension (sqlfn/extension.cpp): the SQL functions for the sqlite3
# shell and other hosts; installed beside the library, which it finds there ($ORIGIN).
add_library(distinct_sqlite MODULE sqlfn/extension.cpp)
target_link_libraries(distinct_sqlite PRIVATE distinct SQLite::SQLite3)
set_target_properties(distinct_sqlite PROPERTIES PREFIX "lib" OUTPUT_NAME distinct_sqlite INSTALL_RPATH "$ORIGIN")
distinct_target_flags(distinct_sqlite)
install(TARGETS distinct_sqlite LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
