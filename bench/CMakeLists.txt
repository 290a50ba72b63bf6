# Benchmarks: not part of ctest. `cmake --build <dir> --target bench` builds the programs,
# runs them (and LAMMPS, when `lmp` is installed) through tools/bench_report.py, writes
# <dir>/bench/results.jsonl and regenerates docs/performance.md and docs/stability.md.
# The programs can also be built alone: --target lpm_bench lpm_bench_convergence lpm_bench_stability.
foreach(prog lpm_bench lpm_bench_convergence)
  add_executable(${prog} ${prog}.cpp)
  target_link_libraries(${prog} PRIVATE lpm_engine)
  target_include_directories(${prog} PRIVATE ${PROJECT_SOURCE_DIR})
endforeach()
# The stability figures of docs/stability.md are the ones the stress tests check: the same
# test file, built alone and run with -s so that its MESSAGE lines print.
add_executable(lpm_bench_stability ${PROJECT_SOURCE_DIR}/tests/doctest_main.cpp
                                   ${PROJECT_SOURCE_DIR}/tests/engine/dynamics/test_stability.cpp)
target_link_libraries(lpm_bench_stability PRIVATE doctest::doctest lpm_engine)
target_include_directories(lpm_bench_stability PRIVATE ${PROJECT_SOURCE_DIR}/tests/engine/dynamics)

# Strong scaling of distributed runs (docs/scaling.md, tools/scaling_report.py).
if(LPM_WITH_MPI)
  add_executable(lpm_bench_distributed lpm_bench_distributed.cpp)
  target_link_libraries(lpm_bench_distributed PRIVATE lpm_distributed)
  target_include_directories(lpm_bench_distributed PRIVATE ${PROJECT_SOURCE_DIR})
endif()

find_program(LPM_LAMMPS lmp)
find_program(LPM_MPIRUN mpirun)
find_package(Python3 COMPONENTS Interpreter)
set(LPM_BENCH_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy and matplotlib for the report")
set(LPM_BENCH_ARGS "" CACHE STRING "Extra arguments to tools/bench_report.py (e.g. --quick)")
separate_arguments(_lpm_bench_args UNIX_COMMAND "${LPM_BENCH_ARGS}")

add_custom_target(bench
  COMMAND ${LPM_BENCH_PYTHON} ${PROJECT_SOURCE_DIR}/tools/bench_report.py
          --bin-dir $<TARGET_FILE_DIR:lpm_bench>
          --out-dir ${CMAKE_CURRENT_BINARY_DIR}
          --docs-dir ${PROJECT_SOURCE_DIR}/docs
          --cases-dir ${PROJECT_SOURCE_DIR}/cases
          --lpm $<IF:$<TARGET_EXISTS:lpm>,$<TARGET_FILE_DIR:lpm_bench>/../lpm,none>
          --lammps "$<IF:$<BOOL:${LPM_LAMMPS}>,${LPM_LAMMPS},none>"
          --mpirun "$<IF:$<BOOL:${LPM_MPIRUN}>,${LPM_MPIRUN},none>"
          ${_lpm_bench_args}
  DEPENDS lpm_bench lpm_bench_convergence lpm_bench_stability
  WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
  USES_TERMINAL
  COMMENT "Running the benchmarks (docs/performance.md, docs/stability.md)")
if(TARGET lpm)
  add_dependencies(bench lpm)  # the Kalthoff-Winkler timing runs cases/kalthoff_winkler.lua
endif()
