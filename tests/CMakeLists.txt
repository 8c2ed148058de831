# Tests (doctest via ctest) and benchmark programs (tests/bench, run by hand; see README).
add_executable(centroid_retrieval bench/centroid_retrieval.cpp)
target_link_libraries(centroid_retrieval PRIVATE distinct Threads::Threads)
distinct_target_flags(centroid_retrieval)
add_executable(bench_describe bench/bench_describe.cpp)
target_link_libraries(bench_describe PRIVATE distinct Threads::Threads)
distinct_target_flags(bench_describe)

# Core tests: need nothing outside the repository.
find_package(doctest REQUIRED)
include(doctest)
add_executable(distinct_tests test_main.cpp mesh_test.cpp sample_test.cpp descriptor_test.cpp retrieval_test.cpp)
target_link_libraries(distinct_tests PRIVATE distinct doctest::doctest Eigen3::Eigen)
target_include_directories(distinct_tests PRIVATE ${PROJECT_SOURCE_DIR}/engine)
distinct_target_flags(distinct_tests)
doctest_discover_tests(distinct_tests)
