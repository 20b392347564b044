// fields.h5 writer, generic over FieldsFile (issue 17): CF unit spellings; a synthetic file of
// a scalar, a vector, a tensor and an odd trailing size round-trips exactly through
// write/read (NaN of invalid bins read back as FieldsFile's 0), while the file itself holds
// NaN there with _FillValue, units, long_name and a dimension scale on every axis, the
// coordinate datasets are left out of the fields read back, and fields.xdmf names the grid
// datasets. Files are written in this test's working directory.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <hdf5_hl.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sbdem/io/fields_h5.hpp"

namespace {

using sbdem::FieldDataset;
using sbdem::FieldsFile;

TEST(FieldsH5, CfUnits) {
  EXPECT_EQ(sbdem::cf_units("kg/m^3"), "kg m-3");
  EXPECT_EQ(sbdem::cf_units("1/s"), "s-1");
  EXPECT_EQ(sbdem::cf_units("m/s"), "m s-1");
  EXPECT_EQ(sbdem::cf_units("rad/s"), "rad s-1");
  EXPECT_EQ(sbdem::cf_units("Pa"), "Pa");
  EXPECT_EQ(sbdem::cf_units("1"), "1");
  EXPECT_EQ(sbdem::cf_units("s"), "s");
  EXPECT_EQ(sbdem::cf_units("m^2/s"), "m2 s-1");
  EXPECT_EQ(sbdem::cf_units("N*m/s^2"), "N m s-2");
  EXPECT_EQ(sbdem::cf_units("a/b/c"), "a/b/c");  // not understood: kept as given
}

FieldsFile synthetic() {
  FieldsFile f;
  const std::size_t nr = 3, nz = 4;
  for (std::size_t i = 0; i <= nr; ++i) f.r_edges.push_back(0.01 + 0.002 * static_cast<double>(i));
  for (std::size_t k = 0; k <= nz; ++k) f.z_edges.push_back(0.001 * static_cast<double>(k));
  for (std::size_t i = 0; i < nr; ++i) f.r.push_back(0.5 * (f.r_edges[i] + f.r_edges[i + 1]));
  for (std::size_t k = 0; k < nz; ++k) f.z.push_back(0.5 * (f.z_edges[k] + f.z_edges[k + 1]));
  f.valid.assign(nr * nz, 1);
  f.valid[0] = f.valid[7] = 0;
  auto field = [&](const std::string& name, std::vector<std::size_t> trailing, const char* unit) {
    FieldDataset d{name, {nr, nz}, {}, unit, "test field " + name};
    d.shape.insert(d.shape.end(), trailing.begin(), trailing.end());
    std::size_t per = 1;
    for (std::size_t t : trailing) per *= t;
    for (std::size_t b = 0; b < nr * nz; ++b)
      for (std::size_t c = 0; c < per; ++c)
        d.values.push_back(f.valid[b] ? 1.0 + static_cast<double>(b) + 0.1 * static_cast<double>(c)
                                      : 0.0);
    f.fields.push_back(d);
  };
  field("density", {}, "kg/m^3");
  field("velocity", {3}, "m/s");
  field("stress", {3, 3}, "Pa");
  field("pair", {2}, "1");
  f.string_attrs = {{"scene", "[scene]"}};
  f.number_attrs = {{"dt_s", 1e-5}};
  f.integer_attrs = {{"n_samples", 7}};
  return f;
}

std::string string_attr(hid_t obj, const char* name) {
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  if (a < 0) return "(missing)";
  const hid_t t = H5Aget_type(a);
  std::string s(H5Tget_size(t), '\0');
  const hid_t mem = H5Tcopy(H5T_C_S1);
  H5Tset_size(mem, s.size());
  H5Aread(a, mem, s.data());
  H5Tclose(mem);
  H5Tclose(t);
  H5Aclose(a);
  return s.c_str();
}

TEST(FieldsH5, CfLayoutAndExactRoundTrip) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const FieldsFile f = synthetic();
  sbdem::write_fields_h5("synthetic_fields.h5", f);
  const FieldsFile g = sbdem::read_fields_h5("synthetic_fields.h5");
  ASSERT_EQ(g.fields.size(), f.fields.size()) << "the coordinate datasets are not fields";
  for (const FieldDataset& d : f.fields) {
    const FieldDataset* e = g.find(d.name);
    ASSERT_NE(e, nullptr) << d.name;
    EXPECT_EQ(e->shape, d.shape) << d.name;
    EXPECT_EQ(e->values, d.values) << d.name << ": 0 again in the invalid bins";
    EXPECT_EQ(e->unit, d.unit);
  }
  EXPECT_EQ(g.valid, f.valid);
  EXPECT_EQ(g.r, f.r);

  const hid_t file = H5Fopen("synthetic_fields.h5", H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  EXPECT_EQ(string_attr(file, "Conventions"), "CF-1.8");
  for (const char* name : {"density", "velocity", "stress", "pair", "valid"}) {
    const hid_t d = H5Dopen2(file, (std::string("/fields/") + name).c_str(), H5P_DEFAULT);
    ASSERT_GE(d, 0) << name;
    const hid_t space = H5Dget_space(d);
    const int rank = H5Sget_simple_extent_ndims(space);
    for (int axis = 0; axis < rank; ++axis)
      EXPECT_EQ(H5DSget_num_scales(d, static_cast<unsigned>(axis)), 1) << name << " axis " << axis;
    EXPECT_NE(string_attr(d, "units"), "(missing)") << name;
    EXPECT_NE(string_attr(d, "long_name"), "(missing)") << name;
    if (std::string(name) != "valid") {
      std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
      H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
      const std::size_t per = v.size() / f.valid.size();
      for (std::size_t e = 0; e < v.size(); ++e)
        EXPECT_EQ(std::isnan(v[e]), f.valid[e / per] == 0) << name << " element " << e;
      double fill = 0.0;
      const hid_t a = H5Aopen(d, "_FillValue", H5P_DEFAULT);
      ASSERT_GE(a, 0) << name;
      H5Aread(a, H5T_NATIVE_DOUBLE, &fill);
      H5Aclose(a);
      EXPECT_TRUE(std::isnan(fill)) << name;
    }
    H5Sclose(space);
    H5Dclose(d);
  }
  EXPECT_EQ(string_attr(H5Dopen2(file, "/fields/density", H5P_DEFAULT), "units"), "kg m-3");
  for (const char* scale : {"/fields/r", "/fields/z", "/fields/component", "/fields/component2",
                            "/fields/dim_2", "/grid/r", "/grid/z_edges"}) {
    const hid_t d = H5Dopen2(file, scale, H5P_DEFAULT);
    EXPECT_GT(d >= 0 ? H5DSis_scale(d) : -1, 0) << scale;
    if (d >= 0) H5Dclose(d);
  }
  H5Fclose(file);

  std::ifstream in(sbdem::fields_xdmf_path("synthetic_fields.h5"));
  std::stringstream xdmf;
  xdmf << in.rdbuf();
  const std::string x = xdmf.str();
  EXPECT_NE(x.find("TopologyType=\"2DSMesh\" Dimensions=\"4 5\""), std::string::npos) << x;
  EXPECT_NE(x.find("synthetic_fields.h5:/fields/stress</DataItem>"), std::string::npos);
  EXPECT_NE(x.find("AttributeType=\"Tensor\""), std::string::npos);
  EXPECT_NE(x.find("AttributeType=\"Vector\""), std::string::npos);
  EXPECT_EQ(x.find(":/fields/pair<"), std::string::npos) << "2 components: no XDMF attribute type";
}

}  // namespace
