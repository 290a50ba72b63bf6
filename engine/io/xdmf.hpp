// The XDMF 3 sidecar of an output file (docs/output.md): a temporal collection of
// point clouds (Polyvertex) over /particles/reference_position, one grid per field frame,
// so that ParaView opens a run's fields without a plugin. Only light XML: every array stays
// in the HDF5 file and is referenced by path relative to the sidecar.
#pragma once
#include <string>
#include <vector>

#include "engine/core/types.hpp"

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

// How a field of cols columns is shown: "Scalar" (1), "Vector" (dim: ParaView's XDMF reader
// pads 2D vectors to 3 components, its Xdmf3 readers keep 2), else "Matrix" (stress: one
// array whose components keep the file's Voigt order; XDMF's Tensor6 would reorder them).
// Both ParaView reader families read these; neither reads the other's way of splitting a
// dataset into components (HyperSlab items, "|" selections), so fields are not split.
const char* xdmf_attribute_type(int cols, int dim);

// Writes the whole sidecar to xmf_path (through a temporary file renamed over it, so a
// reader never sees half a file). The topology's connectivity is /particles/index (0 .. N-1,
// int32), which ParaView's Xdmf3 readers need to make one vertex cell per particle. Fields
// whose rows differ from particles are left out.
// Throws lpm::Error naming the path when it cannot be written.
// particle_fields: scalar datasets /particles/<name> (a material that varies by particle),
// shown in every frame.
void write_xdmf(const std::string& xmf_path, const std::string& h5_path, int dim, Index particles,
                const std::vector<XdmfFrame>& frames,
                const std::vector<std::string>& particle_fields = {});

}  // namespace lpm
