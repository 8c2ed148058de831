# A downstream project using the installed package, built by tests/install_test.cmake.
cmake_minimum_required(VERSION 3.25)
project(distinct_consumer LANGUAGES CXX)
find_package(distinct 0.1 REQUIRED)
add_executable(app main.cpp)
target_link_libraries(app distinct::distinct)
set_target_properties(app PROPERTIES CXX_STANDARD 20)
