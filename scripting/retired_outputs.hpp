// Under mpirun a run file closes collectively (parallel HDF5), so it must not close when Lua
// happens to collect its simulation (the processes' collectors need not agree): the
// simulation hands its output here, and close_retired_outputs() closes them all, in the order
// of the simulations' ids, where every process is (the end of the script, scripting/main.cpp).
#pragma once
#include <memory>

#include "engine/io/run_output.hpp"

namespace lpm::scripting {

void retire_output(int simulation_id, std::unique_ptr<RunOutput> output);
void close_retired_outputs();

}  // namespace lpm::scripting
