# A downstream project using the installed package, built by tests/install_test.cmake.
cmake_minimum_required(VERSION 3.25)
project(distinct_consumer LANGUAGES CXX)
find_package(distinct 0.1 REQUIRED)
add_executable(app main.cpp)
# No C++ standard set here (install_test.cmake also configures it with C++17): the target
# distinct::distinct carries the C++20 its headers need.
target_link_libraries(app distinct::distinct)
