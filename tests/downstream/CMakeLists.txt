# A project outside lpm's tree that uses an installed lpm through find_package, as a C++
# user would: it links the dynamics alone (no HDF5, no CHOLMOD) and runs a few steps.
cmake_minimum_required(VERSION 3.25)
project(lpm_downstream LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(lpm 0.1 REQUIRED)
add_executable(downstream main.cpp)
target_link_libraries(downstream PRIVATE lpm::dynamics)
