// The XDMF 3 sidecar of an output file (docs/output.md): a temporal collection of
// point clouds (Polyvertex) over /particles/reference_position, one grid per field frame,
// so that ParaView opens a run's fields without a plugin. Only light XML: every array stays
// in the HDF5 file and is referenced by path relative to the sidecar.
#pragma once
#include <string>
#include <vector>

#include "engine/types.hpp"

namespace lpm {

struct XdmfField {
  std::string name;
  Index rows = 0;
  int cols = 1;
};

struct XdmfFrame {
  int index = 0;  // the k of /fields/<k>
  double time = 0.0;
  Index step = 0;
  std::vector<XdmfField> fields;
};

// "run.h5" -> "run.xmf"; a path without the ".h5" extension gets ".xmf" appended.
std::string xdmf_path_for(const std::string& h5_path);

// How a field of cols components is shown: 1 -> a scalar; in 3D, 3 -> a Vector; otherwise
// one scalar per component, named <name>_<suffix> (x, y | xx, yy, xy in 2D; xx, yy, zz, yz,
// xz, xy in 3D; 0, 1, ... for other widths). ParaView has no 2-component vector and XDMF's
// Tensor6 orders components xx, xy, xz, yy, yz, zz, unlike our Voigt order, so neither is used.
std::vector<std::string> xdmf_component_names(const std::string& name, int cols, int dim);

// Writes the whole sidecar to xmf_path (through a temporary file renamed over it, so a
// reader never sees half a file). Fields whose rows differ from particles are left out.
// Throws lpm::Error naming the path when it cannot be written.
void write_xdmf(const std::string& xmf_path, const std::string& h5_path, int dim,
                Index particles, const std::vector<XdmfFrame>& frames);

}  // namespace lpm
