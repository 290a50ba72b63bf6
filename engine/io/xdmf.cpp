#include "engine/io/xdmf.hpp"

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/io/output_paths.hpp"

namespace lpm {

namespace {

// XML attribute values and HDF5 paths may hold characters that XML reserves.
std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// The shortest text that reads back as the same double.
std::string format_double(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

void heavy_item(std::ostream& os, const std::string& indent, const std::string& dims,
                const std::string& ref) {
  os << indent << "<DataItem Dimensions=\"" << dims
     << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << ref << "</DataItem>\n";
}

void write_frame(std::ostream& os, const XdmfFrame& frame, const std::string& h5_name, int dim,
                 Index particles, const std::vector<std::string>& particle_fields) {
  const std::string n = std::to_string(particles);
  os << "      <Grid Name=\"frame " << frame.index << "\" GridType=\"Uniform\">\n";
  os << "        <Time Value=\"" << format_double(frame.time) << "\"/>\n";
  os << "        <Information Name=\"step\" Value=\"" << frame.step << "\"/>\n";
  os << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
     << "\" NodesPerElement=\"1\">\n";
  os << "          <DataItem Dimensions=\"" << n
     << "\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">" << h5_name
     << ":/particles/index</DataItem>\n";
  os << "        </Topology>\n";
  os << "        <Geometry GeometryType=\"" << (dim == 2 ? "XY" : "XYZ") << "\">\n";
  heavy_item(os, "          ", n + " " + std::to_string(dim),
             h5_name + ":/particles/reference_position");
  os << "        </Geometry>\n";

  for (const XdmfField& field : frame.fields) {
    if (field.rows != particles || field.cols < 1) continue;
    const std::string name = xml_escape(field.name);
    const std::string dims = field.cols == 1 ? n : n + " " + std::to_string(field.cols);
    os << "        <Attribute Name=\"" << name << "\" AttributeType=\""
       << xdmf_attribute_type(field.cols, dim) << "\" Center=\"Node\">\n";
    heavy_item(os, "          ", dims,
               h5_name + ":/fields/" + std::to_string(frame.index) + "/" + name);
    os << "        </Attribute>\n";
  }
  for (const std::string& field : particle_fields) {
    const std::string name = xml_escape(field);
    os << "        <Attribute Name=\"" << name << "\" AttributeType=\"Scalar\" Center=\"Node\">\n";
    heavy_item(os, "          ", n, h5_name + ":/particles/" + name);
    os << "        </Attribute>\n";
  }
  os << "      </Grid>\n";
}

}  // namespace

std::string xdmf_path_for(const std::string& h5_path) {
  const std::string ext = ".h5";
  if (h5_path.size() > ext.size() &&
      h5_path.compare(h5_path.size() - ext.size(), ext.size(), ext) == 0) {
    return h5_path.substr(0, h5_path.size() - ext.size()) + ".xmf";
  }
  return h5_path + ".xmf";
}

const char* xdmf_attribute_type(int cols, int dim) {
  if (cols == 1) return "Scalar";
  return cols == dim ? "Vector" : "Matrix";
}

void write_xdmf(const std::string& xmf_path, const std::string& h5_path, int dim, Index particles,
                const std::vector<XdmfFrame>& frames,
                const std::vector<std::string>& particle_fields) {
  // The sidecar sits beside the HDF5 file, so the file is referenced by its name alone and
  // the pair can be moved together.
  const std::string h5_name = xml_escape(std::filesystem::path(h5_path).filename().string());

  std::ostringstream os;
  os << "<?xml version=\"1.0\" ?>\n";
  os << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  os << "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n";
  os << "  <Domain>\n";
  os << "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const XdmfFrame& frame : frames)
    write_frame(os, frame, h5_name, dim, particles, particle_fields);
  os << "    </Grid>\n";
  os << "  </Domain>\n";
  os << "</Xdmf>\n";

  // Written beside the end of its links (replaced_file) and renamed over it: a symbolic link
  // is written through, never replaced.
  const std::string target = replaced_file(xmf_path);
  const std::string tmp_path = target + ".tmp";
  {
    std::ofstream file(tmp_path, std::ios::binary | std::ios::trunc);
    if (!file) {
      throw Error(
          detail::concat("cannot write XDMF sidecar '", tmp_path, "': ", std::strerror(errno)));
    }
    file << os.str();
    file.flush();
    if (!file) {
      const std::string reason = std::strerror(errno);
      file.close();
      std::remove(tmp_path.c_str());  // the previous sidecar stays as it was
      throw Error(detail::concat("cannot write XDMF sidecar '", tmp_path, "': ", reason));
    }
  }
  // The rename never replaces what is not a regular file (output_paths.hpp), even one that
  // took the sidecar's place during the run.
  try {
    check_regular_or_absent(xmf_path, "XDMF sidecar");
  } catch (...) {
    std::remove(tmp_path.c_str());
    throw;
  }
  if (std::rename(tmp_path.c_str(), target.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmp_path.c_str());
    throw Error(detail::concat("cannot write XDMF sidecar '", xmf_path, "': ", reason));
  }
}

}  // namespace lpm
