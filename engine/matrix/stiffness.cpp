#include "engine/matrix/stiffness.hpp"

#include <Eigen/QR>
#include <algorithm>

namespace lpm {

namespace {

// [A; B] for row-major matrices with the same column count: CSR arrays concatenated.
SpMat stack_rows(const SpMat& A, const SpMat& B) {
  LPM_ASSERT(A.cols() == B.cols() && A.isCompressed() && B.isCompressed());
  SpMat S(A.rows() + B.rows(), A.cols());
  const Index na = A.nonZeros(), nb = B.nonZeros();
  S.resizeNonZeros(na + nb);
  std::copy(A.outerIndexPtr(), A.outerIndexPtr() + A.rows(), S.outerIndexPtr());
  for (Index r = 0; r <= B.rows(); ++r)
    S.outerIndexPtr()[A.rows() + r] = static_cast<int>(na) + B.outerIndexPtr()[r];
  std::copy(A.innerIndexPtr(), A.innerIndexPtr() + na, S.innerIndexPtr());
  std::copy(B.innerIndexPtr(), B.innerIndexPtr() + nb, S.innerIndexPtr() + na);
  std::copy(A.valuePtr(), A.valuePtr() + na, S.valuePtr());
  std::copy(B.valuePtr(), B.valuePtr() + nb, S.valuePtr() + na);
  return S;
}

}  // namespace

Vec bond_weights(const Operators& ops, const Arr& D) {
  Vec w = 2.0 * ops.k;
  if (D.size() > 0) w.array() *= 1.0 - 0.5 * (ops.Ct * D.matrix()).array();
  return w;
}

Vec site_weights(const Operators& ops, const Arr& D) {
  return D.size() > 0 ? Vec(ops.T * (1.0 - D)) : Vec::Constant(ops.particles, ops.T);
}

SpMat stiffness_matrix(const Operators& ops, const Arr& D) {
  const bool damaged = D.size() > 0;
  LPM_REQUIRE(!damaged || D.size() == ops.particles, "damage has ", D.size(), " entries, expected ",
              ops.particles, " (one per particle)");
  LPM_REQUIRE(!damaged || ((D >= 0.0).all() && (D <= 1.0).all()),
              "damage values must lie in [0, 1]");
  // K = H^T W H with H = [B; C B] (the maps u -> dl and u -> S of Eq. 3) and
  // W = diag(2 k (1 - D_b), T (1 - D)), D_b = (C^T D)_b / 2: one sparse product (faster than
  // two products and a sum). Column-major for the product, where Eigen is quickest.
  using ColMat = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
  const bool nonlocal = ops.T != 0.0;
  const Index rows = ops.bonds + (nonlocal ? ops.particles : 0);
  Vec w(rows);
  w.head(ops.bonds) = bond_weights(ops, D);
  if (nonlocal) w.tail(ops.particles) = site_weights(ops, D);
  const ColMat H = nonlocal ? ColMat(stack_rows(ops.B, SpMat(ops.C * ops.B))) : ColMat(ops.B);
  const ColMat WH = w.asDiagonal() * H;
  const ColMat Ht = H.transpose();
  SpMat K = Ht * WH;
  K.makeCompressed();
  return K;
}

Vec mass_vector(const Operators& ops) { return Vec::Constant(ops.dofs, ops.mass); }

RigidFrame rigid_frame(const Vec& X, int dim) {
  LPM_REQUIRE(dim == 2 || dim == 3, "dimension ", dim, " must be 2 or 3");
  LPM_REQUIRE(X.size() % dim == 0 && X.size() > 0, "positions have ", X.size(),
              " entries, not a multiple of ", dim);
  const Index N = X.size() / dim;
  RigidFrame f;
  f.centroid = Eigen::VectorXd::Zero(dim);
  for (Index I = 0; I < N; ++I) f.centroid += X.segment(I * dim, dim);
  f.centroid /= static_cast<double>(N);
  f.size = 0.0;
  for (Index I = 0; I < N; ++I)
    f.size = std::max(f.size, (X.segment(I * dim, dim) - f.centroid).norm());
  if (f.size == 0.0) f.size = 1.0;  // a single particle: no rotation to scale
  return f;
}

Eigen::MatrixXd rigid_body_motions(const Vec& X, int dim, const std::vector<Index>& dofs) {
  const RigidFrame frame = rigid_frame(X, dim);
  const Eigen::VectorXd& centroid = frame.centroid;
  const double size = frame.size;
  const Index N = X.size() / dim;
  const Index rows = dofs.empty() ? N * dim : static_cast<Index>(dofs.size());
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(rows, dim == 2 ? 3 : 6);
  for (Index row = 0; row < rows; ++row) {
    const Index d = dofs.empty() ? row : dofs[row];
    LPM_REQUIRE(d >= 0 && d < N * dim, "dof ", d, " out of range [0, ", N * dim, ")");
    const Index I = d / dim;
    const int a = static_cast<int>(d % dim);
    const Eigen::VectorXd r = (X.segment(I * dim, dim) - centroid) / size;
    R(row, a) = 1.0;  // translation along a
    if (dim == 2) {   // e_z x r = (-r_y, r_x)
      R(row, 2) = a == 0 ? -r[1] : r[0];
    } else {  // (e_k x r)_a: e_k x r = e_i r_j - e_j r_i... with (k, i, j) cyclic
      for (int k = 0; k < 3; ++k) {
        const int i = (k + 1) % 3, j = (k + 2) % 3;
        R(row, 3 + k) = a == i ? -r[j] : a == j ? r[i] : 0.0;
      }
    }
  }
  return R;
}

Eigen::MatrixXd rigid_body_modes(const Vec& X, int dim) {
  const Eigen::MatrixXd R = rigid_body_motions(X, dim);
  // Translations and rotations about the centroid are orthogonal to each other; QR makes the
  // rotations orthonormal among themselves too (they are not in a non-cubic body).
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(R);
  return qr.householderQ() * Eigen::MatrixXd::Identity(R.rows(), R.cols());
}

}  // namespace lpm
