// The XDMF sidecar of particles.h5 (particles.xdmf), rewritten whole after every snapshot:
// one temporal collection of uniform grids, one per snapshot, each a Polyvertex topology
// (the id view as connectivity), the position view as geometry and one attribute per other
// element, all plain HDF DataItems referring to the snapshot's views /xdmf/NAME_T (mass: its
// dataset). Why views: ParaView 5.11's Xdmf3 readers (pvpython's default for .xdmf) read 0
// points from HyperSlab DataItems of the (T, N[, 3]) series; the legacy XDMF reader reads
// either.
#include "xdmf.hpp"

#include "../xml_text.hpp"
#include "layout.hpp"
#include "sbdem/core/text.hpp"

namespace sbdem::h5md_io {

namespace {

// A plain HDF DataItem: the XDMF view of snapshot t of an element (mass: its dataset).
std::string xdmf_item(const std::string& h5_name, const ElementSpec& e, std::int64_t t,
                      std::int64_t n, const std::string& pad) {
  const std::string dims = std::to_string(n) + (e.ncomp > 1 ? " 3" : "");
  const char* number = e.type == Number::f64 ? "Float" : e.type == Number::i64 ? "Int" : "Char";
  const int precision = e.type == Number::i8 ? 1 : 8;
  const std::string ref = e.storage == Storage::fixed ? element_path(e, "") : view_path(e, t);
  return pad + "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number + "\" Precision=\"" +
         std::to_string(precision) + "\" Format=\"HDF\">" + xml_escape(h5_name) + ":" + ref +
         "</DataItem>\n";
}

std::string xdmf_grid(const std::string& h5_name, std::int64_t t, std::int64_t n,
                      std::pair<std::int64_t, double> step_time) {
  const std::string pad = "          ";
  std::string g =
      "      <Grid Name=\"step_" + std::to_string(step_time.first) + "\" GridType=\"Uniform\">\n";
  g += "        <Time Value=\"" + shortest(step_time.second) + "\"/>\n";
  // Row n is the particle with id n, so the id view is also the connectivity 0..N-1 (the
  // Xdmf3 readers make no cells from a Polyvertex topology without one).
  g += "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + std::to_string(n) +
       "\" NodesPerElement=\"1\">\n" + xdmf_item(h5_name, kElements[kId], t, n, pad) +
       "        </Topology>\n";
  g += "        <Geometry GeometryType=\"XYZ\">\n" +
       xdmf_item(h5_name, kElements[kPosition], t, n, pad) + "        </Geometry>\n";
  for (std::size_t k = 1; k < kNumElements; ++k) {
    const ElementSpec& e = kElements[k];
    g += std::string("        <Attribute Name=\"") + e.name + "\" AttributeType=\"" +
         (e.ncomp > 1 ? "Vector" : "Scalar") + "\" Center=\"Node\">\n" +
         xdmf_item(h5_name, e, t, n, pad) + "        </Attribute>\n";
  }
  return g + "      </Grid>\n";
}

}  // namespace

std::string xdmf_document(const std::string& h5_name, std::int64_t n,
                          const std::vector<std::pair<std::int64_t, double>>& history) {
  const auto n_snap = static_cast<std::int64_t>(history.size());
  std::string doc = "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  doc += "<Xdmf Version=\"3.0\">\n  <Domain>\n";
  doc += "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::int64_t t = 0; t < n_snap; ++t)
    doc += xdmf_grid(h5_name, t, n, history[static_cast<std::size_t>(t)]);
  return doc + "    </Grid>\n  </Domain>\n</Xdmf>\n";
}

}  // namespace sbdem::h5md_io
