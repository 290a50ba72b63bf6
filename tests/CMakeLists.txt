# One doctest executable per source directory (engine/ with its folders, scripting/, cases/);
# tests/ mirrors the source tree.
# Labels: "unit" (default ctest run), "stress" (reduced set in CI); "stress_long" and
# "verification" are long runs that CI does not run.
add_library(lpm_doctest_main STATIC doctest_main.cpp)
target_link_libraries(lpm_doctest_main PUBLIC doctest::doctest lpm_engine)

file(GLOB_RECURSE LPM_ENGINE_TESTS CONFIGURE_DEPENDS engine/*.cpp)
list(FILTER LPM_ENGINE_TESTS EXCLUDE REGEX ".*/engine/distributed/.*")  # below, with MPI
if(LPM_ENGINE_TESTS)
add_executable(test_engine ${LPM_ENGINE_TESTS})
# These compare the engine's products with Eigen's bit for bit: compiled, like the engine's
# kernels (spmv.cpp, directional.cpp), without fused multiply-adds, so that a CPU whose tuning
# makes GCC fuse Eigen's row loop does not change the reference.
set_source_files_properties(engine/core/test_spmv.cpp engine/model/test_directional.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_link_libraries(test_engine PRIVATE lpm_doctest_main lpm_engine PNG::PNG)
add_test(NAME engine COMMAND test_engine --test-suite-exclude=stress,stress_long,verification)
set_tests_properties(engine PROPERTIES LABELS "unit")

add_test(NAME engine_stress COMMAND test_engine --test-suite=stress)
set_tests_properties(engine_stress PROPERTIES LABELS "stress")
add_test(NAME engine_stress_long COMMAND test_engine --test-suite=stress_long --no-skip)
set_tests_properties(engine_stress_long PROPERTIES LABELS "stress_long")
add_test(NAME engine_verification COMMAND test_engine --test-suite=verification)
set_tests_properties(engine_verification PROPERTIES LABELS "verification")
endif()

file(GLOB LPM_SCRIPTING_TESTS CONFIGURE_DEPENDS scripting/*.cpp)
if(LPM_SCRIPTING_TESTS AND TARGET lpm_scripting)
  add_executable(test_scripting ${LPM_SCRIPTING_TESTS})
  target_link_libraries(test_scripting PRIVATE lpm_doctest_main lpm_scripting PNG::PNG)
  target_compile_definitions(test_scripting PRIVATE
    LPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" LPM_BINARY="$<TARGET_FILE:lpm>")
  add_test(NAME scripting COMMAND test_scripting --test-suite-exclude=stress)
  set_tests_properties(scripting PROPERTIES LABELS "unit" WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # The long property run (tests/scripting/test_property.cpp) in the stress set.
  add_test(NAME scripting_stress COMMAND test_scripting --test-suite=stress)
  set_tests_properties(scripting_stress PROPERTIES LABELS "stress" WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endif()

# The benchmark cases run through the lpm executable (tests/cases mirrors cases/): reduced
# runs in the default set, the paper's sizes under the label verification.
file(GLOB LPM_CASE_TESTS CONFIGURE_DEPENDS cases/*.cpp)
if(LPM_CASE_TESTS AND TARGET lpm)
  add_executable(test_cases ${LPM_CASE_TESTS})
  target_link_libraries(test_cases PRIVATE lpm_doctest_main lpm_scripting)
  target_compile_definitions(test_cases PRIVATE
    LPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" LPM_BINARY="$<TARGET_FILE:lpm>")
  add_dependencies(test_cases lpm)
  add_test(NAME cases COMMAND test_cases --test-suite=cases,cases_energy,cases_default,strip)
  set_tests_properties(cases PROPERTIES LABELS "unit")
  add_test(NAME cases_full COMMAND test_cases --test-suite=cases_full,strip_full)
  set_tests_properties(cases_full PROPERTIES LABELS "verification" TIMEOUT 7200)
endif()

# Idle OpenMP threads sleep instead of spinning: with more threads than free cores (ctest -j,
# a loaded machine) spinning at barriers makes 2-thread tests ~10x slower.
get_property(lpm_tests DIRECTORY PROPERTY TESTS)
set_tests_properties(${lpm_tests} PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=passive")

# An installed lpm used by another project through find_package (tests/downstream).
add_test(NAME downstream COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
         -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/downstream -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/downstream
         -P ${CMAKE_CURRENT_SOURCE_DIR}/downstream/run.cmake)
set_tests_properties(downstream PROPERTIES LABELS "unit")

# Distributed runs (LPM_WITH_MPI): the same doctest executable on 1, 2 and 4 processes
# (--oversubscribe: more processes than the 2 cores of CI), label "mpi".
if(LPM_WITH_MPI)
  file(GLOB LPM_DISTRIBUTED_TESTS CONFIGURE_DEPENDS engine/distributed/*.cpp)
  add_executable(test_distributed ${LPM_DISTRIBUTED_TESTS})
  target_link_libraries(test_distributed PRIVATE doctest::doctest lpm_distributed lpm_io)
  foreach(n 1 2 4)
    add_test(NAME mpi_${n} COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${n}
             --oversubscribe ${MPIEXEC_PREFLAGS} $<TARGET_FILE:test_distributed> ${MPIEXEC_POSTFLAGS})
    # One thread per process: the processes share the 2 cores.
    set_tests_properties(mpi_${n} PROPERTIES LABELS "mpi" TIMEOUT 900
                         ENVIRONMENT "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=passive;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
  endforeach()
  # lpm run under mpirun: the cases' run files against the serial ones (tests/scripting/
  # distributed mirrors scripting/distributed.cpp); it starts lpm and mpirun itself.
  if(TARGET lpm)
    add_executable(test_mpirun scripting/distributed/test_mpirun.cpp)
    target_link_libraries(test_mpirun PRIVATE doctest::doctest ${HDF5_C_LIBRARIES} MPI::MPI_C)
    target_include_directories(test_mpirun SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
    target_compile_definitions(test_mpirun PRIVATE LPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      LPM_BINARY="$<TARGET_FILE:lpm>" LPM_MPIRUN="${MPIEXEC_EXECUTABLE}")
    add_dependencies(test_mpirun lpm)
    add_test(NAME mpirun COMMAND test_mpirun)
    set_tests_properties(mpirun PROPERTIES LABELS "mpi" TIMEOUT 900 WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
endif()
