#include "engine/core/serial_halo.hpp"

namespace lpm {

std::vector<double> SerialHalo::all_gather(const double* owned, int width) const {
  return std::vector<double>(owned, owned + n_ * width);
}

std::vector<double> SerialHalo::gather_per_process(const double* values, int n) const {
  return std::vector<double>(values, values + n);
}

}  // namespace lpm
