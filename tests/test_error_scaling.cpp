// The expected errors of `sbdem info` and the target of a run (error_scaling.hpp):
//   * the demo scene's band bin holds about 30 particles (measured: 25-29 at the band centre,
//     n_particles of fields.h5) and its window is rotation_degrees - start_degrees;
//   * the scaling C / sqrt(W N) and its inverse (the window for a target);
//   * a run's target: from its own stated error (W (rel/target)^2) or, while that is NaN, from
//     the scaling at the bin's particle count; reached only on a stated error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "sbdem/app/error_scaling.hpp"
#include "sbdem/io/scene_file.hpp"

namespace {

using namespace sbdem;

std::string source_dir() {
  if (const char* dir = std::getenv("SBDEM_SOURCE_DIR")) return dir;
  return std::filesystem::path(__FILE__).parent_path().parent_path().string();
}

TEST(ErrorScaling, DemoWindowAndParticlesPerBin) {
  const Scene s = read_scene_file(source_dir() + "/inputs/demo.toml");
  const DerivedParameters d = derive_parameters(s);
  EXPECT_NEAR(averaging_window_degrees(s, d), 40.0 - 30.0, 1e-3);  // whole steps
  const double n = band_particles_per_bin(s, d);
  EXPECT_NEAR(n, 29.6, 0.5);
  const Scene longer = read_scene_file(source_dir() + "/inputs/demo.toml",
                                       {"time.rotation_degrees=150", "averaging.dr=0.0044"});
  const DerivedParameters dl = derive_parameters(longer);
  EXPECT_NEAR(averaging_window_degrees(longer, dl), 120.0, 1e-3);
  // 42 mm in 10 radial bins instead of 19
  EXPECT_NEAR(band_particles_per_bin(longer, dl), 1.9 * n, 1e-9 * n);
}

TEST(ErrorScaling, ExpectedErrorsAndTheWindowForATarget) {
  const ExpectedErrors e = expected_errors(120.0, 29.6);
  EXPECT_NEAR(e.rel_mu, kErrorScaleMu / std::sqrt(120.0 * 29.6), 1e-12);
  EXPECT_NEAR(e.rel_mu, 0.033, 0.002);  // the demo's stated band mu error at 150 degrees
  EXPECT_NEAR(e.rel_p, kErrorScaleP / std::sqrt(120.0 * 29.6), 1e-12);
  EXPECT_NEAR(e.nu, kErrorScaleNu / std::sqrt(120.0 * 29.6), 1e-12);
  EXPECT_NEAR(expected_errors(window_for_rel_error(0.02, 29.6), 29.6).rel_mu, 0.02, 1e-12);
  EXPECT_EQ(expected_errors(0.0, 29.6).rel_mu, 0.0);
}

TEST(ErrorScaling, TargetFromTheStatedErrorOrTheScaling) {
  BandCentre b;
  b.found = true;
  b.mu = 0.2, b.mu_stderr = 0.008, b.n_particles = 30.0;  // 4 % after 60 degrees
  ErrorTarget t = error_target(b, 0.02, 60.0);
  EXPECT_NEAR(t.rel_error, 0.04, 1e-12);
  EXPECT_FALSE(t.reached);
  EXPECT_NEAR(t.window_needed_degrees, 240.0, 1e-9);  // 60 (4/2)^2
  EXPECT_NE(progress_target(t).find("4% now"), std::string::npos) << progress_target(t);
  b.mu_stderr = 0.003;
  t = error_target(b, 0.02, 200.0);
  EXPECT_TRUE(t.reached);
  EXPECT_NE(progress_target(t).find("reached"), std::string::npos);
  b.mu_stderr = std::nan("");  // flagged: the scaling, never below the window so far
  t = error_target(b, 0.02, 20.0);
  EXPECT_FALSE(t.reached);
  EXPECT_TRUE(std::isnan(t.rel_error));
  EXPECT_NEAR(t.window_needed_degrees, window_for_rel_error(0.02, 30.0), 1e-9);
  b.mu_neff = 8.0;  // 8 independent samples in 20 degrees: 32 need 80 degrees
  t = error_target(b, 0.2, 20.0);
  EXPECT_NEAR(t.window_needed_degrees, 80.0, 1e-9);
  b.mu_neff = std::nan("");
  const Json j = error_target_json(t);
  EXPECT_TRUE(j["rel_error_mu"].is_number());  // NaN in memory, null in the file
  EXPECT_EQ(j["reached"], false);
  EXPECT_EQ(progress_target(error_target(b, 0.0, 20.0)), "");  // no target
}

}  // namespace
