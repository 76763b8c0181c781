// The XDMF companion file: a Temporal Collection of Uniform grids, one per snapshot,
// pointing at the datasets in the .h5 file (by basename, so the pair can be moved).
//
// Which readers this targets, and why the markup is what it is. Checked against
// ParaView 5.11: pvpython's OpenDataFile picks "Xdmf3ReaderS" for .xmf, and the GUI also
// offers the legacy "XDMF Reader" (Xdmf2). The file must load the same in both, so it
// uses only what both read correctly:
//   * Xdmf Version="2.0" markup (the Xdmf3 readers read it too).
//   * Plain Format="HDF" DataItems whose Dimensions equal the dataset's shape exactly.
//     The Xdmf3 readers ignore HyperSlab and Function DataItems ("Skipping unrecognized
//     array type"), and the Xdmf2 reader crashes when Dimensions are smaller than the
//     dataset, so nothing is sliced out of a larger array or computed.
//   * Polyvertex topology with an explicit connectivity DataItem (0..n-1): without it
//     the Xdmf3 readers produce points but no cells, and ParaView then draws nothing.
//     The array is stored once per distinct n as /xdmf/connectivity_<n> and shared.
//   * Geometry: 3-D "XYZ" on /snapshots/K/position; 2-D "XY" on the same (both readers
//     add z = 0). 1-D: Xdmf2 has no "X" geometry and the Xdmf3 readers do not read
//     "X_Y_Z", so the writer stores an extra n x 3 dataset /xdmf/position_xyz/K with
//     y = z = 0 and the geometry is "XYZ" on that.
//   * velocity: 3-D and 2-D a Node "Vector" on /snapshots/K/velocity (for n x 2 the
//     Xdmf2 reader pads the third component with 0, Xdmf3 keeps two components); 1-D a
//     Node "Scalar" (the x component).
//   * n = 0 is written with the same markup over zero-length datasets: the Xdmf3 readers
//     give an empty time step; the Xdmf2 reader logs an error for that step only and
//     reads the other steps normally.
#include "xdmf.hpp"

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include "output_files.hpp"
#include "sphark/io/hdf5_output.hpp"

namespace sphark::io {

std::string xdmf_path_for(const std::string& h5_path) {
  std::filesystem::path p(h5_path);
  p.replace_extension(".xmf");
  return p.string();
}

namespace detail {

std::string snapshot_name(std::size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu", index);
  return buf;
}

std::string snapshot_group_path(std::size_t index) { return "/snapshots/" + snapshot_name(index); }

std::string connectivity_dataset_path(std::size_t n) {
  return std::string(xdmf_group_path) + "/connectivity_" + std::to_string(n);
}

std::string padded_position_dataset_path(std::size_t index) {
  return std::string(xdmf_padded_position_group_path) + "/" + snapshot_name(index);
}

namespace {

// Shortest text that reads back as the same double.
std::string format_double(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

// Escapes text for use inside an XML element or a double-quoted attribute.
std::string xml_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

struct ItemWriter {
  std::string& out;
  const std::string& file;  // escaped basename

  // <DataItem> for a whole HDF5 dataset of the given shape.
  void data_item(const std::string& dims, bool integer, const std::string& dataset,
                 const char* indent) {
    out += indent;
    out += "<DataItem Dimensions=\"";
    out += dims;
    out += integer ? "\" NumberType=\"Int\"" : "\" NumberType=\"Float\"";
    out += " Precision=\"8\" Format=\"HDF\">";
    out += file;
    out += ':';
    out += dataset;
    out += "</DataItem>\n";
  }

  void attribute(const char* name, const char* type, const std::string& dims, bool integer,
                 const std::string& dataset) {
    out += "        <Attribute Name=\"";
    out += name;
    out += "\" AttributeType=\"";
    out += type;
    out += "\" Center=\"Node\">\n";
    data_item(dims, integer, dataset, "          ");
    out += "        </Attribute>\n";
  }
};

}  // namespace

std::string render_xdmf_grid(const std::string& h5_basename, int dimension, const XdmfGrid& grid) {
  const std::string file = xml_escape(h5_basename);
  const std::string group = snapshot_group_path(grid.index);
  const std::string n = std::to_string(grid.n);
  const std::string nd = n + " " + std::to_string(dimension);

  std::string out;
  out.reserve(2048);
  ItemWriter w{out, file};
  out += "      <Grid Name=\"" + snapshot_name(grid.index) + "\" GridType=\"Uniform\">\n";
  out += "        <Time Value=\"" + format_double(grid.time) + "\"/>\n";
  out += "        <Information Name=\"step\" Value=\"" + std::to_string(grid.step) + "\"/>\n";
  out += "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n + "\">\n";
  w.data_item(n, true, connectivity_dataset_path(grid.n), "          ");
  out += "        </Topology>\n";
  if (dimension == 1) {
    out += "        <Geometry GeometryType=\"XYZ\">\n";
    w.data_item(n + " 3", false, padded_position_dataset_path(grid.index), "          ");
  } else {
    out += dimension == 2 ? "        <Geometry GeometryType=\"XY\">\n"
                          : "        <Geometry GeometryType=\"XYZ\">\n";
    w.data_item(nd, false, group + "/position", "          ");
  }
  out += "        </Geometry>\n";
  w.attribute("velocity", dimension == 1 ? "Scalar" : "Vector", nd, false, group + "/velocity");
  w.attribute("density", "Scalar", n, false, group + "/density");
  w.attribute("internal_energy", "Scalar", n, false, group + "/internal_energy");
  w.attribute("pressure", "Scalar", n, false, group + "/pressure");
  w.attribute("mass", "Scalar", n, false, group + "/mass");
  w.attribute("id", "Scalar", n, true, group + "/id");
  out += "      </Grid>\n";
  return out;
}

std::string render_xdmf_document(const std::string& rendered_grids) {
  std::string out;
  out.reserve(rendered_grids.size() + 512);
  out += "<?xml version=\"1.0\" ?>\n";
  out += "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  out += "<Xdmf Version=\"2.0\">\n";
  out += "  <Domain>\n";
  out += "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  out += rendered_grids;
  out += "    </Grid>\n";
  out += "  </Domain>\n";
  out += "</Xdmf>\n";
  return out;
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw std::runtime_error("sphark::io: cannot create XDMF file '" + path + "'");
  f.write(text.data(), static_cast<std::streamsize>(text.size()));
  f.flush();
  if (!f) {
    f.close();
    remove_file(path);
    throw std::runtime_error("sphark::io: cannot write XDMF file '" + path + "'");
  }
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = temporary_path_for(path);
  write_text_file(tmp, text);
  try {
    rename_into_place(tmp, path, true);
  } catch (...) {
    remove_file(tmp);
    throw;
  }
}

}  // namespace detail
}  // namespace sphark::io
