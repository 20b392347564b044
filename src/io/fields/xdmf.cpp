// The XDMF sidecar of fields.h5 (fields.xdmf), so that ParaView opens the (r, z) maps: one
// uniform grid, a structured 2-D mesh of the bin corners listed inline, and one cell
// attribute per grid dataset of /fields (and valid), each a plain HDF DataItem naming the
// dataset in the .h5 file.
#include "../xml_text.hpp"
#include "grid.hpp"
#include "sbdem/core/text.hpp"

namespace sbdem::fields_io {

namespace {

std::string hdf_item(const std::string& dims, const char* number, int precision,
                     const std::string& ref) {
  return "        <DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number +
         "\" Precision=\"" + std::to_string(precision) + "\" Format=\"HDF\">" + xml_escape(ref) +
         "</DataItem>\n";
}

// The mesh of the bins: a structured 2-D mesh (2DSMesh) whose node (i, k) is at x = r_edges[i],
// y = z_edges[k], listed inline. The arrays are r-major (r the slow index), and a 2DCoRectMesh
// or 2DRectMesh of them would put r on ParaView's z axis and z on its y axis (both XDMF
// readers of ParaView 5.11 map a 2-D mesh so); explicit node coordinates keep the maps as
// drawn, r across and z up.
std::string xdmf_mesh(const FieldsFile& f) {
  const std::size_t nr = f.r_edges.size(), nz = f.z_edges.size();
  std::string xy;
  for (const double r : f.r_edges)
    for (const double z : f.z_edges) {
      if (!xy.empty()) xy += ' ';
      xy += shortest(r);
      xy += ' ';
      xy += shortest(z);
    }
  return "      <Topology TopologyType=\"2DSMesh\" Dimensions=\"" + std::to_string(nr) + " " +
         std::to_string(nz) + "\"/>\n      <Geometry GeometryType=\"XY\">\n" +
         "        <DataItem Dimensions=\"" + std::to_string(nr * nz) +
         " 2\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" + xy + "</DataItem>\n" +
         "      </Geometry>\n";
}

// One cell attribute per grid dataset of /fields: Scalar, Vector (3) or Tensor (9 = 3 x 3).
std::string xdmf_attribute(const std::string& h5_name, const std::string& name,
                           const std::vector<std::size_t>& shape, bool is_byte) {
  std::size_t comps = 1;
  for (std::size_t d = 2; d < shape.size(); ++d) comps *= shape[d];
  const char* type = comps == 1   ? "Scalar"
                     : comps == 3 ? "Vector"
                     : comps == 9 ? "Tensor"
                                  : nullptr;
  if (type == nullptr) return "";
  std::string dims = std::to_string(shape[0]) + " " + std::to_string(shape[1]);
  if (comps > 1) dims.append(" ").append(std::to_string(comps));
  return "      <Attribute Name=\"" + xml_escape(name) + "\" AttributeType=\"" + type +
         "\" Center=\"Cell\">\n" +
         hdf_item(dims, is_byte ? "UChar" : "Float", is_byte ? 1 : 8,
                  h5_name + ":/fields/" + name) +
         "      </Attribute>\n";
}

}  // namespace

std::string xdmf_document(const std::string& h5_name, const FieldsFile& f) {
  std::string doc = "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  doc += "<!-- sbdem toroidal averages of " + xml_escape(h5_name) +
         ": cells are the (r, z) bins (r along x, z along y), cell data the datasets of "
         "/fields; components in the cylindrical basis (r, theta, z) -->\n";
  doc += "<Xdmf Version=\"3.0\">\n  <Domain>\n    <Grid Name=\"fields\" GridType=\"Uniform\">\n";
  doc += xdmf_mesh(f);
  for (const FieldDataset& d : f.fields)
    if (on_grid(d.shape, f)) doc += xdmf_attribute(h5_name, d.name, d.shape, false);
  doc += xdmf_attribute(h5_name, "valid", {f.r.size(), f.z.size()}, true);
  return doc + "    </Grid>\n  </Domain>\n</Xdmf>\n";
}

}  // namespace sbdem::fields_io
