// Text helpers of the XDMF sidecars (particles.xdmf, fields.xdmf): XML escaping of names, the
// file name a sidecar refers to (the .h5 file beside it) and the sidecar's own path.
#pragma once
#include <string>

namespace sbdem {

// s with & < > " ' written as XML entities.
inline std::string xml_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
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
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// The last component of a path ("DIR/particles.h5" -> "particles.h5").
inline std::string base_name(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The XDMF sidecar of an HDF5 file: "DIR/NAME.h5" -> "DIR/NAME.xdmf" (a path not ending in
// .h5 gets .xdmf appended).
inline std::string sidecar_path(const std::string& h5_path) {
  const std::string ext = ".h5";
  if (h5_path.size() > ext.size() && h5_path.ends_with(ext))
    return h5_path.substr(0, h5_path.size() - ext.size()) + ".xdmf";
  return h5_path + ".xdmf";
}

}  // namespace sbdem
