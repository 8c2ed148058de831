# The `distinct` command-line tool.
# The gallery's interactive viewer (cli/viewer/: our page and script, three.js vendored from
# npm with its licence) is embedded, so the CLI writes it with no file to find at run time.
include(${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake)
distinct_embed_files(${CMAKE_CURRENT_BINARY_DIR}/embedded_viewer.cpp distinct::cli kViewerFiles
  ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.html ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.js
  ${CMAKE_CURRENT_SOURCE_DIR}/viewer/three/three.min.js ${CMAKE_CURRENT_SOURCE_DIR}/viewer/three/OrbitControls.js
  ${CMAKE_CURRENT_SOURCE_DIR}/viewer/three/LICENSE)
add_executable(distinct_cli main.cpp output.cpp options.cpp describe.cpp generate.cpp init.cpp ingest.cpp classify.cpp
  inspect.cpp remove.cpp sql.cpp recompute.cpp demo.cpp retrieve.cpp eval.cpp eval_output.cpp retrieval_options.cpp eval_budgets.cpp plot.cpp export.cpp icons.cpp simplify.cpp gallery.cpp
  viewer.cpp learn.cpp ${CMAKE_CURRENT_BINARY_DIR}/embedded_viewer.cpp)
# Installed, it finds libdistinct beside it (P/bin -> P/lib), wherever the prefix is moved.
set_target_properties(distinct_cli PROPERTIES OUTPUT_NAME distinct INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(distinct_cli PRIVATE distinct CLI11::CLI11)
# Header-only helpers shared with the engine (util/atomic_file.h: output files never half written).
target_include_directories(distinct_cli PRIVATE ${DISTINCT_CLI_VIEW} ${CMAKE_CURRENT_SOURCE_DIR})
distinct_target_flags(distinct_cli)

# `distinct-mpi`: recompute with the exact profiles over MPI ranks (docs/mpi.md "Recompute over MPI"),
# built where MPI is found (DISTINCT_MPI=AUTO), always (ON: MPI required) or never (OFF).
set(DISTINCT_MPI AUTO CACHE STRING "Build distinct-mpi: AUTO (where MPI is found), ON or OFF")
set_property(CACHE DISTINCT_MPI PROPERTY STRINGS AUTO ON OFF)
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only: not the deprecated C++ bindings
if(NOT DISTINCT_MPI STREQUAL "OFF")
  if(DISTINCT_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI COMPONENTS CXX)
  endif()
endif()
set(DISTINCT_HAVE_MPI ${MPI_CXX_FOUND} PARENT_SCOPE)
if(MPI_CXX_FOUND AND NOT DISTINCT_MPI STREQUAL "OFF")
  add_executable(distinct_mpi mpi/main.cpp mpi/mpi_runner.cpp mpi/mpi_counted.cpp mpi/mpi_search.cpp recompute.cpp output.cpp options.cpp)
  set_target_properties(distinct_mpi PROPERTIES OUTPUT_NAME distinct-mpi INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
  target_link_libraries(distinct_mpi PRIVATE distinct CLI11::CLI11 MPI::MPI_CXX Threads::Threads)
  target_include_directories(distinct_mpi PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${DISTINCT_CLI_VIEW})
  distinct_target_flags(distinct_mpi)
  install(TARGETS distinct_mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  message(STATUS "distinct-mpi: building with MPI ${MPI_CXX_VERSION}")
else()
  message(STATUS "distinct-mpi: not built (DISTINCT_MPI=${DISTINCT_MPI}, MPI found: ${MPI_CXX_FOUND})")
endif()
