// Export of the model in matrix form for analysis outside lpm (scipy, MATLAB, Julia):
// Matrix Market text files for one matrix or vector, and one HDF5 file with every operator
// in CSR form as scipy.sparse.csr_matrix((data, indices, indptr), shape=shape) reads it:
//   /B, /C, /P, /K  groups with datasets data (f64), indices (i32), indptr (i64), shape (i64[2])
//                   and the attribute format = "csr"
//   /mass           diagonal of M per dof [kg];   /k  bond stiffness k1 or k2 per bond [N/m]
//   /damage         the D that K = K(D) was assembled with
//   /position       reference positions, particles x dim [m] (when given)
//   attributes      T [N/m], dim, particles, bonds, dofs, voigt, particle_mass [kg]
// Row conventions are those of operators.hpp: dofs particle-major (x1, y1, x2, ...), P's rows
// component-major (row c * particles + I).
#pragma once
#include <string>

#include "engine/model/operators.hpp"
#include "engine/core/types.hpp"

namespace lpm {

// "%%MatrixMarket matrix coordinate real general", 1-based, every stored entry, values in
// the shortest form that reads back to the same double. Throws lpm::Error naming the path
// when it cannot be written.
void write_matrix_market(const std::string& path, const SpMat& A);
// "%%MatrixMarket matrix array real general", one column.
void write_matrix_market(const std::string& path, const Vec& v);

// D empty: undamaged. reference_position empty: no /position.
void write_operators_hdf5(const std::string& path, const Operators& ops, const Arr& D = Arr(),
                          const Vec& reference_position = Vec());

}  // namespace lpm
