// Shared types and the two kinds of checks (deal.II's AssertThrow vs Assert):
// LPM_REQUIRE guards user input and is always on; LPM_ASSERT guards invariants in debug builds.
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cassert>
#include <sstream>
#include <stdexcept>
#include <string>

namespace lpm {

using Index = Eigen::Index;
using Vec = Eigen::VectorXd;
using Arr = Eigen::ArrayXd;
// Row-major so that y = A x runs in parallel in Eigen (each row is independent), and the
// transpose is stored as its own row-major matrix for the same reason.
using SpMat = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

// An error caused by the user's input or by the run itself (instability); its message is
// meant to be read by the user as it is.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {
template <class... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  os.precision(6);
  (os << ... << args);
  return os.str();
}
}  // namespace detail

}  // namespace lpm

#define LPM_REQUIRE(cond, ...)                                         \
  do {                                                                 \
    if (!(cond)) throw ::lpm::Error(::lpm::detail::concat(__VA_ARGS__)); \
  } while (0)
#define LPM_ASSERT(cond) assert(cond)
