# distinct: distinctive regions of 3D surfaces (Shilane & Funkhouser, ACM TOG 2007).
cmake_minimum_required(VERSION 3.25)
project(distinct VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DISTINCT_NATIVE "Optimise for this machine's CPU (-march=native)" ON)
option(DISTINCT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DISTINCT_WERROR "Treat warnings as errors" ON)
option(DISTINCT_BUILD_TESTS "Build tests and benchmarks" ON)
option(DISTINCT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; see tests/fuzz/README.md)" OFF)

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tinyobjloader REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
# libpng (its simplified write API) for rendered images: the reference PNG encoder, with real
# compression, rather than a writer of our own.
find_package(PNG REQUIRED)
# OpenBLAS: the fastest single-precision matrix product on these machines (cblas_sgemm),
# for the exact all-pairs descriptor distances.
find_library(DISTINCT_BLAS_LIBRARY NAMES openblas REQUIRED)
find_path(DISTINCT_CBLAS_INCLUDE_DIR cblas.h PATH_SUFFIXES openblas-pthread openblas x86_64-linux-gnu/openblas-pthread
  REQUIRED)
find_package(Threads REQUIRED)
# faiss (libfaiss-dev) for the ivfpq index of --approx (docs/scale.md "Which index library"):
# it reaches FLANN's agreement with exact several times faster from ~2,000 meshes.
find_package(faiss CONFIG REQUIRED)
find_package(OpenMP REQUIRED)
# FLANN (header-only use) for the approximate nearest-neighbour index; its saved indexes are
# LZ4-compressed and its CMake/pkg-config files do not add lz4 (reference/libraries.md).
find_path(DISTINCT_FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)
find_library(DISTINCT_LZ4_LIBRARY NAMES lz4 REQUIRED)

# Project-wide warning and optimisation flags, applied privately to each of our targets
# (never exported to consumers of the installed package).
function(distinct_target_flags target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
    $<$<BOOL:${DISTINCT_WERROR}>:-Werror>)
  if(DISTINCT_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
  # GCC 12 at -O3 reports impossible overlaps inside std::string concatenation (GCC PR 105651,
  # fixed in 13); the warning is wrong there, so it is off for that compiler only.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  # Sanitizer builds compile at -O1 with line tables only (-g1), whatever the build type: their
  # reports keep file and line, and the build takes about half the time of -O2 -g.
  if(DISTINCT_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
      -fno-sanitize-recover=undefined -O1 -g1)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(DISTINCT_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

add_subdirectory(engine)
add_subdirectory(cli)

# The Python module (python/, `import distinct`): built where pybind11 and a Python with its
# development files are found (DISTINCT_PYTHON=AUTO), always (ON) or never (OFF). In sanitizer
# builds its tests preload the sanitizer runtime into the (uninstrumented) interpreter
# (tests/CMakeLists.txt). Debian's interpreter by default: the python3 first on PATH may be
# another build without numpy.
set(DISTINCT_PYTHON AUTO CACHE STRING "Build the Python module: AUTO (where pybind11 is found), ON or OFF")
set_property(CACHE DISTINCT_PYTHON PROPERTY STRINGS AUTO ON OFF)
set(DISTINCT_HAVE_PYTHON OFF)
if(NOT DISTINCT_PYTHON STREQUAL "OFF")
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  if(DISTINCT_PYTHON STREQUAL "ON")
    find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
    find_package(pybind11 CONFIG REQUIRED)
  else()
    find_package(Python 3 COMPONENTS Interpreter Development.Module)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
    set(DISTINCT_HAVE_PYTHON ON)
    message(STATUS "Python module: building for ${Python_EXECUTABLE} (pybind11 ${pybind11_VERSION})")
  else()
    message(STATUS "Python module: not built (pybind11 found: ${pybind11_FOUND}, Python found: ${Python_FOUND})")
  endif()
endif()

if(DISTINCT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Installed package: find_package(distinct) + target_link_libraries(app distinct::distinct).
include(CMakePackageConfigHelpers)
install(TARGETS distinct EXPORT distinctTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS distinct_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY engine/include/distinct DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/engine/include/distinct/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/distinct)
# pkg-config, relocatable: the prefix is found from the .pc file's own directory.
file(RELATIVE_PATH DISTINCT_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" DISTINCT_PC_TO_PREFIX "${DISTINCT_PC_TO_PREFIX}")
configure_file(cmake/distinct.pc.in ${PROJECT_BINARY_DIR}/distinct.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/distinct.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
install(EXPORT distinctTargets NAMESPACE distinct:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/distinct)
configure_package_config_file(cmake/distinctConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/distinctConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/distinct)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/distinctConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/distinctConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/distinctConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/distinct)
