#include "engine/scene/stability.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "engine/dem/contact/linear_oscillator.h"

namespace segscale {
namespace {

std::string mm(double d) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f mm", d * 1e3);
  return buf;
}

std::string fmt(double x, const char* f = "%.3g") {
  char buf[32];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

// Largest value with two significant digits that does not exceed x.
double round_down_2sig(double x) {
  if (!(x > 0) || !std::isfinite(x)) return x;
  const double scale = std::pow(10.0, std::floor(std::log10(x)) - 1);
  return std::floor(x / scale * (1 + 1e-12)) * scale;
}

bool has_tangential_spring(const DemScene& s) {
  return s.friction > 0 && s.kt_npm > 0;
}

}  // namespace

double sphere_mass_kg(double d, double rho) {
  return rho * std::numbers::pi / 6 * d * d * d;
}

std::vector<ContactClass> contact_classes(const DemScene& s) {
  std::vector<ContactClass> out;
  const double p = s.polydispersity;
  auto add = [&](const std::string& n1, double d1, const std::string& n2, double d2) {
    for (const auto& c : out) {
      if (c.diameter1_m == d1 && c.diameter2_m == d2) return;  // p = 0 collapses extremes
    }
    std::string pair = n1 + " " + mm(d1) + " - " + (d2 > 0 ? n2 + " " + mm(d2) : n2);
    out.push_back({pair, d1, d2, n1 == "intruder"});
  };
  if (s.intruder != Intruder::kNone) {
    const double db = s.bulk_diameter_m(), di = s.intruder_diameter_m();
    add("bulk", db * (1 - p), "bulk", db * (1 - p));
    add("bulk", db, "bulk", db);
    add("bulk", db * (1 + p), "bulk", db * (1 + p));
    add("intruder", di, "bulk", db * (1 - p));
    add("intruder", di, "bulk", db * (1 + p));
    add("bulk", db * (1 - p), "wall particle", 0);
    add("intruder", di, "wall particle", 0);
  } else {
    const double ds = s.small_diameter_m, dl = s.large_diameter_m;
    for (const auto& [name, d] : {std::pair{"small", ds}, {"large", dl}}) {
      add(name, d * (1 - p), name, d * (1 - p));
      add(name, d, name, d);
      add(name, d * (1 + p), name, d * (1 + p));
    }
    add("small", ds * (1 - p), "large", dl * (1 - p));
    add("small", ds, "large", dl);
    add("small", ds * (1 - p), "wall particle", 0);
    add("large", dl * (1 - p), "wall particle", 0);
  }
  return out;
}

ContactFigures contact_figures(const ContactClass& cls, const DemScene& s, double dt) {
  const double m1 = sphere_mass_kg(cls.diameter1_m, s.density_kgm3);
  const double m_eff = cls.diameter2_m > 0
                           ? m1 * sphere_mass_kg(cls.diameter2_m, s.density_kgm3) /
                                 (m1 + sphere_mass_kg(cls.diameter2_m, s.density_kgm3))
                           : m1;
  const double per_mass = s.damping == Damping::kPerEffectiveMass ? m_eff : 1.0;
  const dem::Oscillator normal{m_eff, s.kn_npm, s.gamma_n * per_mass};

  ContactFigures f;
  f.pair = cls.pair;
  f.diameter1_m = cls.diameter1_m;
  f.diameter2_m = cls.diameter2_m;
  f.m_eff_kg = m_eff;
  f.omega_dt = dem::angular_frequency(normal) * dt;
  f.tc_over_dt = dem::collision_time_s(normal) / dt;
  f.zeta = dem::damping_ratio(normal);
  f.restitution = dem::clamped_collision(normal).restitution;
  f.damping_dt_over_m = normal.damping_kgps * dt / m_eff;
  f.stability_normal = dem::stability_number(normal, dt);
  f.dt_max_s = std::min(dem::max_dt_for_stability(normal, kMaxStabilityNumber),
                        dem::collision_time_s(normal) / kMinStepsPerCollision);
  if (has_tangential_spring(s)) {
    // Sticking contact point of two solid spheres: a tangential force F accelerates the contact
    // point by F/m (translation) plus F r^2/I = 5/2 F/m (rotation) per sphere, so the mode's
    // mass is m_eff / (1 + 5/2) = 2/7 m_eff.
    const dem::Oscillator tangential{2.0 / 7.0 * m_eff, s.kt_npm, s.gamma_t * per_mass};
    f.omega_t_dt = dem::angular_frequency(tangential) * dt;
    f.zeta_t = dem::damping_ratio(tangential);
    f.stability_tangential = dem::stability_number(tangential, dt);
    f.dt_max_s = std::min(f.dt_max_s, dem::max_dt_for_stability(tangential, kMaxStabilityNumber));
  }
  return f;
}

StabilityReport analyse_stability(const DemScene& s) {
  StabilityReport r;
  r.dt_auto = s.dt_auto;
  r.damping = damping_name(s.damping);
  r.intruder_substeps_auto = s.intruder_substeps_auto;
  const auto classes = contact_classes(s);
  // The bulk's classes bound dt; the intruder's bound dt / substeps.
  double dt_bulk = INFINITY, dt_intruder = INFINITY;
  for (const auto& cls : classes) {
    (cls.intruder ? dt_intruder : dt_bulk) =
        std::min(cls.intruder ? dt_intruder : dt_bulk, contact_figures(cls, s, 1.0).dt_max_s);
  }
  const bool sub = s.intruder != Intruder::kNone;
  if (sub && s.intruder_substeps_auto) {
    r.dt_recommended_s = round_down_2sig(dt_bulk);
    r.dt_s = s.dt_auto ? r.dt_recommended_s : s.dt_s;
    const double need = std::isfinite(dt_intruder) ? r.dt_s / dt_intruder : 1.0;
    r.intruder_substeps = std::clamp(int(std::ceil(need * (1 - 1e-12))), 1, kMaxIntruderSubsteps);
  } else {
    r.intruder_substeps = sub ? s.intruder_substeps : 1;
    r.dt_recommended_s = round_down_2sig(std::min(dt_bulk, r.intruder_substeps * dt_intruder));
    r.dt_s = s.dt_auto ? r.dt_recommended_s : s.dt_s;
  }

  for (const auto& cls : classes) {
    const int n = cls.intruder ? r.intruder_substeps : 1;
    auto f = contact_figures(cls, s, r.dt_s / n);
    f.step_s = r.dt_s / n;
    const std::string at =
        n > 1 ? "at its sub-step dt/" + std::to_string(n) + " = " + fmt(f.step_s) + " s"
              : "at dt = " + fmt(r.dt_s) + " s";
    std::string fix = "; dt <= " + fmt(f.dt_max_s * n) + " s would pass";
    if (cls.intruder) {
      const int k = int(std::ceil(r.dt_s / f.dt_max_s * (1 - 1e-12)));
      if (k <= kMaxIntruderSubsteps)
        fix += ", or intruder_substeps >= " + std::to_string(k) + " (or \"auto\")";
    }
    if (f.stability_normal > kMaxStabilityNumber) {
      r.problems.push_back("normal spring-dashpot of " + f.pair + " is not stably integrable " +
                           at + ": omega*dt = " + fmt(f.omega_dt) +
                           ", dashpot c*dt/m = " + fmt(f.damping_dt_over_m) +
                           ", stability number " + fmt(f.stability_normal) + " > " +
                           fmt(kMaxStabilityNumber) + " (the explicit limit is 1)" + fix);
    }
    if (f.stability_tangential && *f.stability_tangential > kMaxStabilityNumber) {
      r.problems.push_back("tangential spring of " + f.pair + " is not stably integrable " + at +
                           ": omega_t*dt = " + fmt(*f.omega_t_dt) + ", stability number " +
                           fmt(*f.stability_tangential) + " > " + fmt(kMaxStabilityNumber) +
                           " (the explicit limit is 1)" + fix);
    }
    if (f.tc_over_dt < kMinStepsPerCollision) {
      r.problems.push_back("a collision of " + f.pair + " lasts t_c = " + fmt(f.tc_over_dt) +
                           (n > 1 ? " sub-steps" : " steps") + ", fewer than " +
                           fmt(kMinStepsPerCollision) + fix);
    } else if (f.tc_over_dt < kWellResolvedStepsPerCollision) {
      r.warnings.push_back("a collision of " + f.pair + " spans only " + fmt(f.tc_over_dt) +
                           (n > 1 ? " sub-steps" : " steps") + " (t_c/dt < " +
                           fmt(kWellResolvedStepsPerCollision) +
                           "): stable, but contact forces are sampled coarsely");
    }
    if (f.zeta >= 1) {
      r.warnings.push_back("the normal dashpot of " + f.pair +
                           " is overdamped (zeta = " + fmt(f.zeta) +
                           "): collisions barely rebound (e = " + fmt(f.restitution) + ")");
    }
    r.contacts.push_back(std::move(f));
  }
  if (!std::isfinite(r.dt_recommended_s) || r.dt_recommended_s <= 0) {
    r.problems.push_back("no positive time step satisfies the stability criterion");
  }
  r.runnable = r.problems.empty();
  return r;
}

DemScene with_resolved_dt(const DemScene& s) {
  DemScene out = s;
  const auto r = analyse_stability(s);
  if (s.dt_auto) out.dt_s = r.dt_recommended_s;
  if (s.intruder_substeps_auto) out.intruder_substeps = r.intruder_substeps;
  return out;
}

}  // namespace segscale
