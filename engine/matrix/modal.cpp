#include "engine/matrix/modal.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "engine/matrix/cholesky.hpp"
#include "engine/dynamics/spectral.hpp"

namespace lpm {

namespace {

using Dense = Eigen::MatrixXd;
using ApplyBlock = std::function<void(const Dense&, Dense&)>;

// Removes the components along the orthonormal columns of Q from the columns of W (twice:
// one classical Gram-Schmidt pass loses orthogonality at the level of cond x eps).
void project_out(const Eigen::Ref<const Dense>& Q, Eigen::Ref<Dense> W, Dense* coeff = nullptr) {
  if (Q.cols() == 0) return;
  for (int pass = 0; pass < 2; ++pass) {
    const Dense C = Q.transpose() * W;
    W.noalias() -= Q * C;
    if (coeff) {
      if (pass == 0)
        *coeff = C;
      else
        *coeff += C;
    }
  }
}

struct Ritz {
  Vec values;     // largest first
  Dense vectors;  // orthonormal
  int steps = 0;
  bool converged = false;
};

// The `count` largest eigenpairs of the symmetric operator apply on the orthogonal complement
// of span(deflate), by block Lanczos with full reorthogonalisation and Rayleigh-Ritz on the
// whole basis. Converged when |A y - theta y| <= tol |theta| for each wanted pair, from the
// identity A V = V H + Q B E^T of the block recurrence.
Ritz block_lanczos_largest(const ApplyBlock& apply, Index n, const Dense& deflate, int count,
                           int block, int max_steps, double tol, std::uint64_t seed) {
  const Index room = n - deflate.cols();
  LPM_REQUIRE(count >= 1 && count <= room, "asked for ", count, " eigenpairs of an operator with ",
              room, " free directions");
  block = std::clamp<int>(block, 1, static_cast<int>(room));
  const int cap = static_cast<int>(std::min<Index>(room, std::max(max_steps, count + block)));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss;
  Dense V(n, cap);
  Dense H = Dense::Zero(cap, cap);

  // Orthonormalises the columns of W against deflate, V's first k columns and each other;
  // a column that vanishes (the Krylov space is exhausted in it) is replaced by a random
  // direction. Returns the coefficient block B with W_projected = Q B.
  auto orthonormalize = [&](Dense& W, Index k, Dense& B) {
    project_out(deflate, W);
    project_out(V.leftCols(k), W);
    B = Dense::Zero(W.cols(), W.cols());
    for (Index c = 0; c < W.cols(); ++c) {
      const double before = W.col(c).norm();
      Dense coeff;
      project_out(W.leftCols(c), W.col(c), &coeff);
      B.col(c).head(c) = coeff.col(0);
      double r = W.col(c).norm();
      if (!(r > 1e-10 * before) || r == 0.0) {
        for (Index i = 0; i < n; ++i) W(i, c) = gauss(rng);
        project_out(deflate, W.col(c));
        project_out(V.leftCols(k), W.col(c));
        project_out(W.leftCols(c), W.col(c));
        B(c, c) = 0.0;  // the recurrence did not produce this direction
        W.col(c) /= W.col(c).norm();
      } else {
        B(c, c) = r;
        W.col(c) /= r;
      }
    }
  };

  Dense W(n, block), B;
  for (Index i = 0; i < n; ++i)
    for (int c = 0; c < block; ++c) W(i, c) = gauss(rng);
  orthonormalize(W, 0, B);
  Index k = 0;  // basis size
  Ritz out;
  Dense AV(n, block);
  while (true) {
    const int b = static_cast<int>(std::min<Index>(block, cap - k));
    V.middleCols(k, b) = W.leftCols(b);
    apply(V.middleCols(k, b), AV);
    AV.conservativeResize(n, b);
    project_out(deflate, AV);  // exact arithmetic keeps the complement; round-off does not
    // H(0:k+b, k:k+b) = V^T A V_new, then the remainder of A V_new is the next block.
    Dense C;
    project_out(V.leftCols(k + b), AV, &C);
    H.block(0, k, k + b, b) = C;
    H.block(k, 0, b, k + b) = C.transpose();
    k += b;
    orthonormalize(AV, k, B);
    W = AV;
    // Rayleigh-Ritz on the basis; residual of pair i: |B s_i(last block)|.
    const Dense Hk = 0.5 * (H.topLeftCorner(k, k) + H.topLeftCorner(k, k).transpose());
    Eigen::SelfAdjointEigenSolver<Dense> es(Hk);
    const int want = static_cast<int>(std::min<Index>(count, k));
    bool all = want == count;
    for (int i = 0; i < want && all; ++i) {
      const Index col = k - 1 - i;  // ascending order: the largest are last
      const double theta = es.eigenvalues()[col];
      const double res = (B * es.eigenvectors().col(col).tail(b)).norm();
      all = res <= tol * std::abs(theta);
    }
    if (all || k + 1 > cap || k == room) {
      out.converged = all;
      out.steps = static_cast<int>(k);
      out.values.resize(want);
      out.vectors.resize(n, want);
      for (int i = 0; i < want; ++i) {
        out.values[i] = es.eigenvalues()[k - 1 - i];
        out.vectors.col(i) = V.leftCols(k) * es.eigenvectors().col(k - 1 - i);
      }
      return out;
    }
  }
}

double mean_diagonal_ratio(const SpMat& K, const Vec& mass) {
  double sum = 0.0;
  for (Index i = 0; i < K.rows(); ++i) sum += K.coeff(i, i) / mass[i];
  return sum / static_cast<double>(K.rows());
}

double max_diagonal_ratio(const SpMat& K, const Vec& mass) {
  double m = 0.0;
  for (Index i = 0; i < K.rows(); ++i) m = std::max(m, K.coeff(i, i) / mass[i]);
  return m;
}

SpMat shifted(const SpMat& K, const Vec& diag, double sigma) {
  SpMat D(K.rows(), K.cols());
  D.reserve(Eigen::VectorXi::Constant(K.rows(), 1));
  for (Index i = 0; i < K.rows(); ++i) D.insert(i, i) = sigma * diag[i];
  SpMat S = K + D;
  S.makeCompressed();
  return S;
}

void check_inputs(const SpMat& K, const Vec& mass) {
  LPM_REQUIRE(K.rows() == K.cols() && K.rows() > 0, "stiffness matrix is ", K.rows(), " x ",
              K.cols(), ", expected square and non-empty");
  LPM_REQUIRE(mass.size() == K.rows(), "mass vector has ", mass.size(), " entries, expected ",
              K.rows());
  LPM_REQUIRE((mass.array() > 0).all(), "masses must be > 0");
}

// Stopping rule applied to the Ritz pairs of the shift-inverted operator.
int auto_steps(const ModalOptions& o, int count) {
  return o.max_steps > 0 ? o.max_steps : std::max(10 * count, 120);
}

}  // namespace

Modes lowest_modes(const SpMat& K, const Vec& mass, int count, const ModalOptions& options) {
  check_inputs(K, mass);
  const Index n = K.rows();
  LPM_REQUIRE(count >= 1 && count <= n, "mode count ", count, " must be in [1, ", n, "]");
  const Vec msqrt = mass.cwiseSqrt(), minv_sqrt = msqrt.cwiseInverse();
  Modes modes;
  modes.values.resize(count);
  modes.vectors.resize(n, count);
  if (n <= options.dense_limit) {
    // M^-1/2 K M^-1/2 y = lambda y, phi = M^-1/2 y.
    const Dense A = minv_sqrt.asDiagonal() * Dense(K) * minv_sqrt.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Dense> es(0.5 * (A + A.transpose()));
    modes.values = es.eigenvalues().head(count);
    modes.vectors = minv_sqrt.asDiagonal() * es.eigenvectors().leftCols(count);
    modes.method = "dense";
  } else {
    const double sigma = options.shift > 0 ? options.shift : 1e-6 * mean_diagonal_ratio(K, mass);
    CholeskyFactor factor;
    LPM_REQUIRE(factor.factorize(shifted(K, mass, sigma)), "K + sigma M (sigma = ", sigma,
                " 1/s^2) is not positive definite: K has an eigenvalue below -sigma, so it is "
                "not positive semidefinite (use smallest_stiffness_eigenvalue to locate it)");
    // A = M^1/2 (K + sigma M)^-1 M^1/2: mu = 1 / (lambda + sigma).
    Vec x(n), y(n);
    const ApplyBlock apply = [&](const Dense& X, Dense& Y) {
      Y.resize(X.rows(), X.cols());
      for (Index c = 0; c < X.cols(); ++c) {
        x = msqrt.cwiseProduct(X.col(c));
        factor.solve(x, y);
        Y.col(c) = msqrt.cwiseProduct(y);
      }
    };
    const Ritz ritz =
        block_lanczos_largest(apply, n, Dense(n, 0), count, options.block_size,
                              auto_steps(options, count), options.tolerance, options.seed);
    LPM_REQUIRE(ritz.converged, "shift-invert Lanczos did not converge to ", count, " modes in ",
                ritz.steps, " basis vectors (tolerance ", options.tolerance,
                "); raise ModalOptions::max_steps");
    modes.method = detail::concat("shift-invert block Lanczos (CHOLMOD), shift ", sigma, " 1/s^2");
    modes.steps = ritz.steps;
    // Refinement: one Rayleigh-Ritz step with K and M themselves on the Ritz vectors and
    // their corrections (K + sigma M)^-1 (K phi - lambda M phi) (an inverse-iteration step on
    // the residuals, as in LOBPCG). The Lanczos vectors carry the solve's round-off
    // eps cond(K + sigma M) ~ 1e-10 (sigma is small); the corrections are small, so their own
    // round-off is negligible, and the refined residuals are ~1e-12. Rayleigh quotients also
    // give the zero eigenvalues without the cancellation in 1/mu - sigma.
    Dense Phi = minv_sqrt.asDiagonal() * ritz.vectors;
    {
      const Vec lambda = (Phi.transpose() * (K * Phi)).diagonal();  // phi^T M phi = 1
      Dense W = K * Phi - mass.asDiagonal() * Phi * lambda.asDiagonal();
      for (Index c = 0; c < W.cols(); ++c) {
        factor.solve(W.col(c), y);
        const double norm = std::sqrt(y.dot(mass.cwiseProduct(y)));
        W.col(c) = norm > 0 ? Vec(y / norm) : y;  // M-unit: the Gram matrix measures angles
      }
      // An M-orthonormal basis of [Phi, W] by column-pivoted Householder QR of
      // M^1/2 [Phi, W] (orthonormal to round-off whatever the angles), without the directions
      // that lie within 1e-8 of the others (|R_ii| below 1e-8 |R_00|).
      Dense basis(n, 2 * count);
      basis << msqrt.asDiagonal() * Phi, msqrt.asDiagonal() * W;
      Eigen::ColPivHouseholderQR<Dense> qr(basis);
      qr.setThreshold(1e-8);
      const Index rank = qr.rank();
      const Dense Y = qr.householderQ() * Dense::Identity(n, rank);
      const Dense Q = minv_sqrt.asDiagonal() * Y;  // M-orthonormal
      const Dense Kq = Q.transpose() * (K * Q);
      Eigen::SelfAdjointEigenSolver<Dense> rr(0.5 * (Kq + Kq.transpose()));
      modes.values = rr.eigenvalues().head(count);  // ascending
      modes.vectors = Q * rr.eigenvectors().leftCols(count);
    }
  }
  const double dmax = max_diagonal_ratio(K, mass);
  modes.residuals.resize(count);
  for (int i = 0; i < count; ++i) {
    const Vec Mphi = mass.cwiseProduct(modes.vectors.col(i));
    modes.residuals[i] =
        (K * modes.vectors.col(i) - modes.values[i] * Mphi).norm() / (dmax * Mphi.norm());
  }
  return modes;
}

int count_zero_modes(const Modes& modes, double lambda_max, double rel_tol) {
  int zeros = 0;
  for (Index i = 0; i < modes.values.size(); ++i)
    zeros += std::abs(modes.values[i]) < rel_tol * lambda_max;
  return zeros;
}

StiffnessCheck smallest_stiffness_eigenvalue(const SpMat& K, const Eigen::MatrixXd& R,
                                             const ModalOptions& options) {
  const Index n = K.rows();
  check_inputs(K, Vec::Ones(n));
  LPM_REQUIRE(R.rows() == n && R.cols() < n, "rigid-body modes are ", R.rows(), " x ", R.cols(),
              ", expected ", n, " rows and fewer than ", n, " columns");
  StiffnessCheck check;
  check.removed = static_cast<int>(R.cols());
  if (n <= options.dense_limit) {
    // An orthonormal basis of the complement of span(R): the last n - r columns of the full
    // Q of R's QR factorisation. Its eigenvalues are those of K without the rigid modes.
    Eigen::HouseholderQR<Dense> qr(R);
    const Dense Q = qr.householderQ();
    const Dense Qc = Q.rightCols(n - R.cols());
    const Dense Kc = Qc.transpose() * Dense(K) * Qc;
    Eigen::SelfAdjointEigenSolver<Dense> es(0.5 * (Kc + Kc.transpose()), Eigen::EigenvaluesOnly);
    check.smallest = es.eigenvalues()[0];
    Eigen::SelfAdjointEigenSolver<Dense> all(Dense(K), Eigen::EigenvaluesOnly);
    check.largest = all.eigenvalues()[n - 1];
    check.method = "dense";
    return check;
  }
  check.largest =
      largest_eigenvalue([&](const Vec& x, Vec& y) { y = K * x; }, n, 120, options.seed);
  // K + sigma I must be positive definite for Cholesky; when it is not, K has an eigenvalue
  // below -sigma (it is indefinite) and the shift is raised until it is.
  const Vec ones = Vec::Ones(n);
  double sigma = options.shift > 0 ? options.shift : 1e-6 * mean_diagonal_ratio(K, ones);
  CholeskyFactor factor;
  while (!factor.factorize(shifted(K, ones, sigma))) {
    sigma *= 100.0;
    LPM_REQUIRE(sigma < 10.0 * check.largest,
                "K + sigma I is not positive definite even for sigma = ", sigma,
                " N/m: the stiffness matrix is far from positive semidefinite");
  }
  Vec y(n);
  const ApplyBlock apply = [&](const Dense& X, Dense& Y) {
    Y.resize(X.rows(), X.cols());
    for (Index c = 0; c < X.cols(); ++c) {
      factor.solve(X.col(c), y);
      Y.col(c) = y;
    }
  };
  const Ritz ritz = block_lanczos_largest(apply, n, R, 1, std::min(options.block_size, 3),
                                          auto_steps(options, 1), options.tolerance, options.seed);
  LPM_REQUIRE(ritz.converged, "shift-invert Lanczos did not converge in ", ritz.steps,
              " basis vectors (tolerance ", options.tolerance, "); raise ModalOptions::max_steps");
  const Vec phi = ritz.vectors.col(0);
  check.smallest = phi.dot(K * phi) / phi.squaredNorm();  // Rayleigh quotient
  check.method = detail::concat("shift-invert block Lanczos (CHOLMOD), shift ", sigma, " N/m");
  return check;
}

}  // namespace lpm
