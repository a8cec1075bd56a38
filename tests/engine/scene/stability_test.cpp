// The stability report against the figures of MISSION.md section 7 (which follow from
// m = rho pi d^3/6, omega = sqrt(kn/m_eff), m_t = 2/7 m_eff) and against its own criterion.
#include "engine/scene/stability.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/scene/presets.h"

namespace segscale {
namespace {

struct Row {
  double d1_mm, d2_mm;  // d2 = 0: wall particle
  double m_eff, omega_dt, tc_over_dt, omega_t_dt, zeta_abs, dt_gamma_over_m, zeta_pem;
};

// MISSION.md section 7, as printed (2 to 3 significant figures).
constexpr Row kTable[] = {
    {1.2, 1.2, 1.13e-6, 0.85, 3.7, 1.63, 6.3, 10.6, 7e-6},
    {1.5, 1.5, 2.21e-6, 0.61, 5.2, 1.17, 4.5, 5.4, 1e-5},
    {0.6, 1.2, 2.51e-7, 1.80, 1.75, 3.46, 13.3, 47.7, 3e-6},
    {0.6, 0.0, 2.83e-7, 1.69, 1.86, 3.26, 12.5, 42.4, 4e-6},
    {3.0, 3.0, 1.77e-5, 0.21, 14.7, 0.41, 1.6, 0.68, 3e-5},
};

// The table rounds to the last printed digit; the tolerance is half a unit of it plus a
// little, expressed relative to the value (the coarsest row, 7e-6, has one digit).
void expect_printed(double computed, double printed, int sig, const std::string& what) {
  const double unit = std::pow(10.0, std::floor(std::log10(std::abs(printed))) - (sig - 1));
  EXPECT_NEAR(computed, printed, 0.51 * unit + 1e-3 * std::abs(printed)) << what;
}

int sig_digits(double printed) {
  // Counts the printed significant digits of the table entries above.
  for (int s = 1; s <= 3; ++s) {
    const double unit = std::pow(10.0, std::floor(std::log10(printed)) - (s - 1));
    if (std::abs(std::round(printed / unit) * unit - printed) < 1e-9 * printed) return s;
  }
  return 3;
}

TEST(Stability, ReproducesMissionTable) {
  auto paper = dem_preset("L2", "paper").value();
  for (const auto& row : kTable) {
    const ContactClass cls{"row", row.d1_mm * 1e-3, row.d2_mm * 1e-3};
    const std::string tag = std::to_string(row.d1_mm) + "-" + std::to_string(row.d2_mm);
    auto abs_scene = paper;
    abs_scene.damping = Damping::kAbsolute;
    const auto fa = contact_figures(cls, abs_scene, 1e-6);
    auto pem_scene = paper;
    pem_scene.damping = Damping::kPerEffectiveMass;
    const auto fp = contact_figures(cls, pem_scene, 1e-6);
    expect_printed(fa.m_eff_kg, row.m_eff, sig_digits(row.m_eff), tag + " m_eff");
    expect_printed(fa.omega_dt, row.omega_dt, sig_digits(row.omega_dt), tag + " omega_dt");
    expect_printed(fa.tc_over_dt, row.tc_over_dt, sig_digits(row.tc_over_dt), tag + " tc/dt");
    ASSERT_TRUE(fa.omega_t_dt.has_value());
    expect_printed(*fa.omega_t_dt, row.omega_t_dt, sig_digits(row.omega_t_dt), tag + " omega_t");
    expect_printed(fa.zeta, row.zeta_abs, sig_digits(row.zeta_abs), tag + " zeta abs");
    expect_printed(fa.damping_dt_over_m, row.dt_gamma_over_m, sig_digits(row.dt_gamma_over_m),
                   tag + " dt gamma/m");
    expect_printed(fp.zeta, row.zeta_pem, 1, tag + " zeta per-mass");
    // Per-effective-mass contacts are nearly elastic: e ~ 0.99998 (MISSION.md section 8).
    EXPECT_GT(fp.restitution, 0.9999) << tag;
  }
}

TEST(Stability, AbsoluteDampingAtPaperDtIsRefusedWithAWorkingDt) {
  auto s = dem_preset("L2", "paper").value();
  s.damping = Damping::kAbsolute;
  const auto r = analyse_stability(s);
  EXPECT_FALSE(r.runnable);
  ASSERT_FALSE(r.problems.empty());
  EXPECT_NE(r.problems.front().find("normal spring-dashpot"), std::string::npos);
  ASSERT_GT(r.dt_recommended_s, 0);
  EXPECT_LT(r.dt_recommended_s, 1e-6);
  s.dt_s = r.dt_recommended_s;
  const auto again = analyse_stability(s);
  EXPECT_TRUE(again.runnable) << (again.problems.empty() ? "" : again.problems.front());
  for (const auto& c : again.contacts) {
    EXPECT_LE(c.stability_normal, kMaxStabilityNumber);
    EXPECT_LE(*c.stability_tangential, kMaxStabilityNumber);
    EXPECT_GE(c.tc_over_dt, kMinStepsPerCollision);
  }
}

TEST(Stability, PaperPresetsRefuseOnlySmallIntrudersBelowTheLimit) {
  // S1..S4 put a 0.75-1.0 mm intruder against 1.2 mm bulk: omega_t dt = 2.6 .. 1.9, past or
  // within 10 % of the explicit limit 2. Everything else runs at the paper's dt = 1e-6 s.
  for (const auto& p : dem_presets()) {
    const auto r = analyse_stability(dem_preset(p.name, "paper").value());
    const bool refused = p.name == "S1" || p.name == "S2" || p.name == "S3" || p.name == "S4";
    EXPECT_EQ(r.runnable, !refused) << p.name;
    if (refused) {
      ASSERT_FALSE(r.problems.empty());
      EXPECT_NE(r.problems.front().find("tangential spring of intruder"), std::string::npos)
          << r.problems.front();
    }
  }
}

TEST(Stability, AutoMakesEveryPresetRunnable) {
  for (const auto& scale : {"paper", "quick"}) {
    for (const auto& p : dem_presets()) {
      for (const auto damping : {Damping::kPerEffectiveMass, Damping::kAbsolute}) {
        auto s = dem_preset(p.name, scale).value();
        s.damping = damping;
        s.dt_auto = true;
        const auto r = analyse_stability(s);
        EXPECT_TRUE(r.runnable) << p.name << " " << scale;
        EXPECT_EQ(r.dt_s, r.dt_recommended_s);
        EXPECT_EQ(with_resolved_dt(s).dt_s, r.dt_recommended_s);
        // The recommendation is the largest two-digit dt that passes: 2 % more must fail
        // (rounding to two significant digits moves it by at most 10 %).
        s.dt_auto = false;
        s.dt_s = r.dt_recommended_s * 1.1001;
        EXPECT_FALSE(analyse_stability(s).runnable) << p.name << " " << scale;
      }
    }
  }
}

TEST(Stability, NoTangentialSpringWithoutFriction) {
  auto s = dem_preset("S1", "paper").value();
  const double with_friction = analyse_stability(s).dt_recommended_s;
  s.friction = 0;
  const auto r = analyse_stability(s);
  for (const auto& c : r.contacts) {
    EXPECT_FALSE(c.omega_t_dt.has_value());
    EXPECT_FALSE(c.stability_tangential.has_value());
  }
  // Without the tangential mode only the normal collision limits the 0.75 mm intruder: it is
  // still refused at 1e-6 s (t_c/dt = 2.3 < 3), for that reason alone, and a larger dt passes.
  EXPECT_FALSE(r.runnable);
  for (const auto& p : r.problems) EXPECT_EQ(p.find("tangential"), std::string::npos) << p;
  EXPECT_GT(r.dt_recommended_s, with_friction);
}

TEST(Stability, ClassesCoverEveryPairing) {
  const auto mix = contact_classes(dem_preset("M2", "paper").value());
  auto has = [&](const std::vector<ContactClass>& v, double d1, double d2) {
    for (const auto& c : v) {
      if (std::abs(c.diameter1_m - d1) < 1e-12 && std::abs(c.diameter2_m - d2) < 1e-12) return true;
    }
    return false;
  };
  EXPECT_TRUE(has(mix, 1.2e-3, 2.4e-3));  // small-large at the polydispersity minimum
  EXPECT_TRUE(has(mix, 1.2e-3, 0));       // smallest against a wall particle
  EXPECT_TRUE(has(mix, 3.6e-3, 3.6e-3));  // heaviest pair
  const auto s1 = contact_classes(dem_preset("S1", "paper").value());
  EXPECT_TRUE(has(s1, 0.75e-3, 1.2e-3));  // intruder has exactly its nominal diameter
  EXPECT_TRUE(has(s1, 0.75e-3, 0));
  auto mono = dem_preset("L2", "paper").value();
  mono.polydispersity = 0;
  EXPECT_EQ(contact_classes(mono).size(), 4u);  // extremes collapse onto the nominal pair
}

TEST(Stability, OverdampedContactsWarn) {
  auto s = dem_preset("L2", "paper").value();
  s.damping = Damping::kAbsolute;
  s.dt_auto = true;
  const auto r = analyse_stability(s);
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find("overdamped") != std::string::npos;
  EXPECT_TRUE(warned);
}

}  // namespace
}  // namespace segscale
