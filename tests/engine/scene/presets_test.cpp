// Presets reproduce Tables I and II of the paper and every one validates at every scale.
#include "engine/scene/presets.h"

#include <gtest/gtest.h>

namespace segscale {
namespace {

TEST(Presets, EveryPresetValidatesAtEveryScale) {
  ASSERT_EQ(dem_presets().size(), 13u);
  for (const auto& scale : dem_scales()) {
    for (const auto& p : dem_presets()) {
      auto r = dem_preset(p.name, scale.name);
      ASSERT_TRUE(r.is_ok()) << p.name;
      const auto problems = validate(r.value());
      EXPECT_TRUE(problems.empty())
          << p.name << "/" << scale.name << ": " << (problems.empty() ? "" : problems[0].message);
    }
  }
}

TEST(Presets, PaperScaleIsTableTwoExactly) {
  for (const auto& p : dem_presets()) {
    const auto s = dem_preset(p.name, "paper").value();
    EXPECT_EQ(s.length_m, 0.030);
    EXPECT_EQ(s.width_m, 0.010);
    EXPECT_EQ(s.height_m, 0.075);
    EXPECT_EQ(s.kn_npm, 8.1e5);
    EXPECT_EQ(s.kt_npm, 8.6e5);
    EXPECT_EQ(s.gamma_n, 12);
    EXPECT_EQ(s.gamma_t, 12);
    EXPECT_EQ(s.damping, Damping::kPerEffectiveMass);  // MISSION.md section 8
    EXPECT_EQ(s.friction, 0.5);
    EXPECT_EQ(s.density_kgm3, 2500);
    EXPECT_EQ(s.u0_mps, 2.5);
    EXPECT_EQ(s.p0_pa, 1600);
    EXPECT_EQ(s.gravity_mps2, 9.81);
    EXPECT_FALSE(s.dt_auto);
    EXPECT_EQ(s.dt_s, 1e-6);
    EXPECT_EQ(s.polydispersity, 0.2);
  }
}

TEST(Presets, TableOneCases) {
  struct Expect {
    const char* name;
    double ds, dl;
    Intruder intruder;
    double phi;
  };
  const Expect cases[] = {
      {"S1", 0.75e-3, 1.5e-3, Intruder::kSmall, 0},  {"S5", 1.10e-3, 1.5e-3, Intruder::kSmall, 0},
      {"L1", 1.5e-3, 2.25e-3, Intruder::kLarge, 0},  {"L5", 1.5e-3, 6.0e-3, Intruder::kLarge, 0},
      {"M1", 1.5e-3, 3.0e-3, Intruder::kNone, 0.25}, {"M3", 1.5e-3, 3.0e-3, Intruder::kNone, 0.75},
  };
  for (const auto& c : cases) {
    const auto s = dem_preset(c.name, "paper").value();
    EXPECT_DOUBLE_EQ(s.small_diameter_m, c.ds) << c.name;
    EXPECT_DOUBLE_EQ(s.large_diameter_m, c.dl) << c.name;
    EXPECT_EQ(s.intruder, c.intruder) << c.name;
    if (c.intruder == Intruder::kNone) {
      EXPECT_EQ(s.small_fraction, c.phi);
    } else {
      EXPECT_EQ(s.intruder_start_z_frac, c.intruder == Intruder::kSmall ? 0.9 : 0.45);
    }
  }
}

TEST(Presets, PaperCellHoldsAboutSevenThousandBulkParticles) {
  // MISSION.md: about 7,000 bulk particles of 1.5 mm fill the cell (LIGGGHTS reference: 7,346).
  const auto n = dem_preset("L2", "paper").value().estimated_particle_count();
  EXPECT_NEAR(static_cast<double>(n), 7346, 0.01 * 7346);
}

TEST(Presets, QuickKeepsColumnAndDrive) {
  const auto q = dem_preset("L2", "quick").value();
  const auto p = dem_preset("L2", "paper").value();
  EXPECT_EQ(q.height_m, p.height_m);
  EXPECT_EQ(q.u0_mps, p.u0_mps);
  EXPECT_EQ(q.p0_pa, p.p0_pa);
  EXPECT_EQ(q.large_diameter_m, p.large_diameter_m);
  EXPECT_LT(q.estimated_particle_count(), p.estimated_particle_count() / 1.9);
  // Grains stay rigid: kn/(p0 d) far above 1e3 (the rigid limit of dense granular flow).
  EXPECT_GT(q.kn_npm / (q.p0_pa * q.small_diameter_m), 3e3);
}

TEST(Presets, UnknownNamesAreRefusedWithTheAllowedSet) {
  auto r = dem_preset("X1", "paper");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().problems().at(0).field, "preset");
  EXPECT_NE(r.status().message().find("S1..S5"), std::string::npos);
  auto q = dem_preset("L1", "huge");
  ASSERT_FALSE(q.is_ok());
  EXPECT_EQ(q.status().problems().at(0).field, "scale");
}

}  // namespace
}  // namespace segscale
