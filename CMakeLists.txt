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
# Distributed runs on PETSc and MPI (engine/distributed/, docs/ARCHITECTURE.md): Debian's
# petsc-dev, found by pkg-config (tools/install-deps.sh --mpi installs it).
option(LPM_WITH_MPI "Build the distributed engine on PETSc and MPI (lpm::distributed)" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CHOLMOD REQUIRED)          # SuiteSparse; cmake/FindCHOLMOD.cmake
find_package(Lua54 REQUIRED)            # cmake/FindLua54.cmake
find_package(PkgConfig REQUIRED)
if(LPM_WITH_MPI)
  # The distributed build writes its run files collectively: parallel HDF5 (Debian's
  # libhdf5-openmpi-dev, the one PETSc links too), found by its pkg-config file first:
  # FindHDF5 test-compiles with the h5pcc wrapper, whose script fails in a build directory
  # whose path has a space, and its fallback search does not look for the parallel library.
  find_package(MPI REQUIRED COMPONENTS C CXX)
  pkg_check_modules(HDF5_OPENMPI QUIET hdf5-openmpi)
  if(HDF5_OPENMPI_FOUND)
    set(HDF5_C_LIBRARIES ${HDF5_OPENMPI_LINK_LIBRARIES})
    set(HDF5_C_INCLUDE_DIRS ${HDF5_OPENMPI_INCLUDE_DIRS})
    set(HDF5_IS_PARALLEL TRUE)
  else()
    set(HDF5_PREFER_PARALLEL TRUE)
    find_package(HDF5 REQUIRED COMPONENTS C)
  endif()
else()
  find_package(HDF5 REQUIRED COMPONENTS C)
endif()
find_package(PNG REQUIRED)               # the tests decode the snapshots
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)  # PNG snapshots (engine/io/snapshot.cpp)
pkg_check_modules(FFTW REQUIRED IMPORTED_TARGET fftw3)    # random fields (engine/model/random_field.cpp)
find_package(doctest REQUIRED)
find_path(READLINE_INCLUDE_DIR readline/readline.h REQUIRED)
find_library(READLINE_LIBRARY readline REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unknown-pragmas
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)  # GCC 12 false positives in Eigen AVX-512 code

# --- engine: one library per folder, each with its own dependencies ---------
#   lpm::core      types, threads, sparse products         Eigen, OpenMP
#   lpm::model     lattice, material, operators, forces    + core
#   lpm::dynamics  the time step, crack tracking, stable dt + model
#   lpm::matrix    K(D), modes, static solves              + dynamics, CHOLMOD
#   lpm::io        run files, checkpoints, operator export + matrix, HDF5, Cairo
# lpm::engine is all of them.
function(lpm_engine_library name)
  file(GLOB sources CONFIGURE_DEPENDS engine/${name}/*.cpp)
  add_library(lpm_${name} STATIC ${sources})
  add_library(lpm::${name} ALIAS lpm_${name})
  set_target_properties(lpm_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME lpm_${name})
  target_include_directories(lpm_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>)
endfunction()
foreach(lib core model dynamics matrix io)
  lpm_engine_library(${lib})
endforeach()
if(LPM_WITH_MPI)
  pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc>=3.18)
  lpm_engine_library(distributed)
  #   lpm::distributed  a body's part, its halo, reductions, KSP solves  + matrix, PETSc, MPI
  target_link_libraries(lpm_distributed PUBLIC lpm_matrix PkgConfig::PETSC MPI::MPI_CXX)
  target_compile_definitions(lpm_distributed PUBLIC LPM_WITH_MPI=1)
endif()
target_link_libraries(lpm_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
if(LPM_NATIVE)
  # Public: Eigen's alignment and vector width are part of the ABI, so every user of the
  # engine's headers (scripting, tests, a find_package project) must compile the same way.
  target_compile_options(lpm_core PUBLIC -march=native)
endif()
target_compile_definitions(lpm_core PUBLIC LPM_VERSION="${PROJECT_VERSION}"
                           # lets tests assert that a time step allocates nothing
                           EIGEN_RUNTIME_NO_MALLOC)
target_link_libraries(lpm_model PUBLIC lpm_core)
# FFTW is private as Cairo is below (no header shows it; the install names the library file).
target_link_libraries(lpm_model PRIVATE $<BUILD_INTERFACE:PkgConfig::FFTW>
                      "$<INSTALL_INTERFACE:${FFTW_LINK_LIBRARIES}>")
# The factored B and B^T products (directional.cpp) and the bond-order passes
# (bond_scatter.cpp) sum exactly as the CSR kernel (spmv.cpp) does, bit for bit: none may be
# contracted into fused multiply-adds.
set_source_files_properties(engine/core/spmv.cpp engine/model/directional.cpp engine/model/bond_scatter.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_link_libraries(lpm_dynamics PUBLIC lpm_model)
target_link_libraries(lpm_matrix PUBLIC lpm_dynamics ${CHOLMOD_LIBRARIES})
target_include_directories(lpm_matrix SYSTEM PUBLIC ${CHOLMOD_INCLUDE_DIRS})
target_link_libraries(lpm_io PUBLIC lpm_matrix ${HDF5_C_LIBRARIES})
# Cairo is private (no header shows it), but lpm_io is static, so its users still link
# libcairo: the install names the library file rather than the pkg-config target, which an
# installed lpmConfig does not define.
target_link_libraries(lpm_io PRIVATE $<BUILD_INTERFACE:PkgConfig::CAIRO>
                      "$<INSTALL_INTERFACE:${CAIRO_LINK_LIBRARIES}>")
target_include_directories(lpm_io SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
if(LPM_WITH_MPI)
  if(NOT HDF5_IS_PARALLEL)
    message(FATAL_ERROR "LPM_WITH_MPI needs parallel HDF5 (libhdf5-openmpi-dev; tools/install-deps.sh --mpi)")
  endif()
  # lpm uses MPI's C API only. Without these, every C++ file that includes mpi.h (parallel
  # HDF5's headers do) pulls in Open MPI's C++ bindings, which need libmpi_cxx at link time:
  # a target that links lpm_io but not MPI::MPI_CXX (test_engine) failed to link.
  target_compile_definitions(lpm_io PUBLIC LPM_HDF5_PARALLEL=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(lpm_io PUBLIC MPI::MPI_C)
endif()
add_library(lpm_engine INTERFACE)
add_library(lpm::engine ALIAS lpm_engine)
set_target_properties(lpm_engine PROPERTIES EXPORT_NAME engine)
target_link_libraries(lpm_engine INTERFACE lpm_io)

# --- scripting: Lua 5.4 front end and the `lpm` executable --------------------
file(GLOB LPM_SCRIPTING_SOURCES CONFIGURE_DEPENDS scripting/*.cpp)
list(FILTER LPM_SCRIPTING_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(lpm_scripting STATIC ${LPM_SCRIPTING_SOURCES})
target_include_directories(lpm_scripting SYSTEM PUBLIC ${LUA54_INCLUDE_DIRS} ${READLINE_INCLUDE_DIR})
target_link_libraries(lpm_scripting PUBLIC lpm_engine ${LUA54_LIBRARIES} ${READLINE_LIBRARY})
if(LPM_WITH_MPI)  # lpm run under mpirun (scripting/distributed.cpp)
  target_link_libraries(lpm_scripting PUBLIC lpm_distributed)
endif()
# lpm ensemble's plot script: the source tree's in a build, the installed copy otherwise.
set_source_files_properties(scripting/ensemble.cpp PROPERTIES COMPILE_DEFINITIONS
  "LPM_ENSEMBLE_PLOT_SOURCE=\"${PROJECT_SOURCE_DIR}/tools/plot_ensemble.py\";LPM_ENSEMBLE_PLOT_INSTALLED=\"${CMAKE_INSTALL_PREFIX}/share/lpm/plot_ensemble.py\"")
add_executable(lpm scripting/main.cpp)
target_link_libraries(lpm PRIVATE lpm_scripting)

# --- install: bin/lpm, the engine libraries and headers, lib/cmake/lpm ----------
# A C++ project then uses find_package(lpm) and links lpm::core, lpm::model,
# lpm::dynamics, lpm::matrix, lpm::io or lpm::engine (tests/downstream does).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS lpm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES tools/plot_ensemble.py DESTINATION share/lpm)
install(TARGETS lpm_core lpm_model lpm_dynamics lpm_matrix lpm_io lpm_engine EXPORT lpmTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
if(LPM_WITH_MPI)
  install(DIRECTORY engine/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/engine FILES_MATCHING PATTERN "*.hpp")
else()  # engine/distributed/ needs PETSc and MPI, which this build did not find
  install(DIRECTORY engine/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/engine FILES_MATCHING PATTERN "*.hpp"
          PATTERN "distributed" EXCLUDE)
endif()
install(EXPORT lpmTargets NAMESPACE lpm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lpm)
configure_package_config_file(cmake/lpmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/lpmConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lpm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lpmConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lpmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/lpmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lpm)

# --- tests ---------------------------------------------------------------------
enable_testing()
add_subdirectory(tests)

# --- benchmarks (not part of ctest) ----------------------------------------------
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
