// Physical validation of dem scenes: each bad value is refused with its field named, the value
// shown and the allowed range stated.
#include "engine/scene/dem_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "engine/scene/presets.h"

namespace segscale {
namespace {

DemScene l2() {
  return dem_preset("L2", "paper").value();
}

struct BadCase {
  const char* field;
  std::function<void(DemScene&)> mutate;
};

TEST(DemSceneValidate, RejectsEachBadFieldByName) {
  const std::vector<BadCase> cases = {
      {"length_m", [](DemScene& s) { s.length_m = -0.03; }},
      {"width_m", [](DemScene& s) { s.width_m = 0; }},
      {"height_m", [](DemScene& s) { s.height_m = NAN; }},
      {"small_diameter_m", [](DemScene& s) { s.small_diameter_m = 0; }},
      {"large_diameter_m", [](DemScene& s) { s.large_diameter_m = INFINITY; }},
      {"polydispersity", [](DemScene& s) { s.polydispersity = 1.0; }},
      {"polydispersity", [](DemScene& s) { s.polydispersity = -0.1; }},
      {"density_kgm3", [](DemScene& s) { s.density_kgm3 = -1; }},
      {"kn_npm", [](DemScene& s) { s.kn_npm = 0; }},
      {"kt_npm", [](DemScene& s) { s.kt_npm = -5; }},
      {"gamma_n", [](DemScene& s) { s.gamma_n = -1; }},
      {"friction", [](DemScene& s) { s.friction = -0.5; }},
      {"p0_pa", [](DemScene& s) { s.p0_pa = -1600; }},
      {"dt_s", [](DemScene& s) { s.dt_s = 0; }},
      {"dt_s", [](DemScene& s) { s.dt_s = -1e-6; }},
      {"duration_s", [](DemScene& s) { s.duration_s = 0; }},
      {"sample_every_s", [](DemScene& s) { s.sample_every_s = 0; }},
      {"fill_fraction", [](DemScene& s) { s.fill_fraction = 0.9; }},
      {"small_fraction",
       [](DemScene& s) {
         s.intruder = Intruder::kNone;
         s.small_fraction = 1.5;
       }},
      {"small_fraction",
       [](DemScene& s) {
         s.intruder = Intruder::kNone;
         s.small_fraction = -0.1;
       }},
  };
  for (const auto& c : cases) {
    auto s = l2();
    c.mutate(s);
    const auto problems = validate(s);
    ASSERT_FALSE(problems.empty()) << c.field;
    EXPECT_EQ(problems[0].field, c.field);
    EXPECT_NE(problems[0].message.find(c.field), std::string::npos) << problems[0].message;
    EXPECT_FALSE(problems[0].allowed.empty()) << c.field;
  }
}

TEST(DemSceneValidate, ReportsEveryProblemAtOnce) {
  auto s = l2();
  s.length_m = -1;
  s.kn_npm = -1;
  s.duration_s = -1;
  EXPECT_EQ(validate(s).size(), 3u);
}

TEST(DemSceneValidate, IntruderMustFitTheCell) {
  auto s = l2();
  s.large_diameter_m = 9e-3;  // 9 mm intruder in a 10 mm wide periodic cell
  const auto p = validate(s);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(p[0].field, "width_m");
  EXPECT_NE(p[0].message.find("minimum-image"), std::string::npos);

  auto t = l2();
  t.intruder_start_z_frac = 0.99;  // centre 1.5 mm below the lid, radius 1.5 mm: touches it
  const auto q = validate(t);
  ASSERT_FALSE(q.empty());
  EXPECT_EQ(q[0].field, "intruder_start_z_frac");
}

TEST(DemSceneValidate, SmallMustNotExceedLarge) {
  auto s = l2();
  s.small_diameter_m = 4e-3;
  const auto p = validate(s);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(p[0].field, "small_diameter_m");
}

TEST(DemSceneValidate, RefusesAbsurdParticleCounts) {
  auto s = l2();
  s.small_diameter_m = 1e-5;  // ~2e10 particles
  const auto p = validate(s);
  ASSERT_FALSE(p.empty());
  EXPECT_NE(p[0].message.find("particles"), std::string::npos);
}

TEST(DemSceneValidate, MeanCubeFactor) {
  // Uniform d in [0.8, 1.2]: <d^3> = (1.2^4 - 0.8^4) / 1.6 = 1.04.
  EXPECT_NEAR(mean_cube_factor(0.2), 1.04, 1e-12);
  EXPECT_EQ(mean_cube_factor(0), 1.0);
}

}  // namespace
}  // namespace segscale
