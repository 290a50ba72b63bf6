cmake_minimum_required(VERSION 3.25)
project(lpm VERSION 0.1.0 LANGUAGES C CXX)

# Release with -O3 unless the user asks otherwise.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(LPM_NATIVE "Compile for the build machine's CPU (-march=native)" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CHOLMOD REQUIRED)          # SuiteSparse; cmake/FindCHOLMOD.cmake
find_package(Lua54 REQUIRED)            # cmake/FindLua54.cmake
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(PNG REQUIRED)
find_package(doctest REQUIRED)
find_path(READLINE_INCLUDE_DIR readline/readline.h REQUIRED)
find_library(READLINE_LIBRARY readline REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unknown-pragmas
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)  # GCC 12 false positives in Eigen AVX-512 code
if(LPM_NATIVE)
  add_compile_options(-march=native)
endif()

# --- engine: the LPM core (no Lua) -------------------------------------------
file(GLOB LPM_ENGINE_SOURCES CONFIGURE_DEPENDS engine/*.cpp)
add_library(lpm_engine STATIC ${LPM_ENGINE_SOURCES})
target_include_directories(lpm_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(lpm_engine SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS} ${CHOLMOD_INCLUDE_DIRS})
target_link_libraries(lpm_engine PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
                      ${HDF5_C_LIBRARIES} ${CHOLMOD_LIBRARIES} PNG::PNG)
target_compile_definitions(lpm_engine PUBLIC LPM_VERSION="${PROJECT_VERSION}"
                           # lets tests assert that a time step allocates nothing
                           EIGEN_RUNTIME_NO_MALLOC)

# --- scripting: Lua 5.4 front end and the `lpm` executable --------------------
file(GLOB LPM_SCRIPTING_SOURCES CONFIGURE_DEPENDS scripting/*.cpp)
list(FILTER LPM_SCRIPTING_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(lpm_scripting STATIC ${LPM_SCRIPTING_SOURCES})
target_include_directories(lpm_scripting SYSTEM PUBLIC ${LUA54_INCLUDE_DIRS} ${READLINE_INCLUDE_DIR})
target_link_libraries(lpm_scripting PUBLIC lpm_engine ${LUA54_LIBRARIES} ${READLINE_LIBRARY})
add_executable(lpm scripting/main.cpp)
target_link_libraries(lpm PRIVATE lpm_scripting)

# --- tests ---------------------------------------------------------------------
enable_testing()
add_subdirectory(tests)

# --- benchmarks (not part of ctest) ----------------------------------------------
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
