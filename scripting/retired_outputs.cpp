#include "scripting/retired_outputs.hpp"

#include <algorithm>
#include <utility>
#include <vector>

namespace lpm::scripting {

namespace {
std::vector<std::pair<int, std::unique_ptr<RunOutput>>>& retired() {
  static std::vector<std::pair<int, std::unique_ptr<RunOutput>>> outputs;
  return outputs;
}
}  // namespace

void retire_output(int simulation_id, std::unique_ptr<RunOutput> output) {
  retired().emplace_back(simulation_id, std::move(output));
}

void close_retired_outputs() {
  auto& outputs = retired();
  std::sort(outputs.begin(), outputs.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [id, output] : outputs) output.reset();  // one collective close after another
  outputs.clear();
}

}  // namespace lpm::scripting
