# Tests (doctest via ctest) and benchmark programs (tests/bench, run by hand; see README).
add_executable(centroid_retrieval bench/centroid_retrieval.cpp)
target_link_libraries(centroid_retrieval PRIVATE distinct Threads::Threads)
distinct_target_flags(centroid_retrieval)
