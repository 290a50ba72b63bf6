# A project outside lpm's tree that uses an installed lpm through find_package, as a C++
# user would: downstream links the dynamics alone (no HDF5, no CHOLMOD) and runs a few steps;
# downstream_run runs a case with a run file and checkpoints through the run driver (lpm::io).
cmake_minimum_required(VERSION 3.25)
project(lpm_downstream LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(lpm 0.1 REQUIRED)
add_executable(downstream main.cpp)
target_link_libraries(downstream PRIVATE lpm::dynamics)
add_executable(downstream_run run_case.cpp)
target_link_libraries(downstream_run PRIVATE lpm::io)
