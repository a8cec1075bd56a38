#include "api/json/result_json.h"

#include <cmath>

#include "api/json/scene_json.h"

namespace segscale::api {
using nlohmann::json;

json profile_json(const analysis::Profile& p) {
  return {{"z_m", p.z_m},
          {"vx_mps", p.vx_mps},
          {"vx_mps_std", p.vx_mps_std},
          {"shear_rate_per_s", p.shear_rate_per_s},
          {"shear_rate_per_s_std", p.shear_rate_per_s_std},
          {"pressure_pa", p.pressure_pa},
          {"pressure_pa_std", p.pressure_pa_std},
          {"shear_stress_pa", p.shear_stress_pa},
          {"shear_stress_pa_std", p.shear_stress_pa_std},
          {"solids_fraction", p.solids_fraction},
          {"solids_fraction_std", p.solids_fraction_std},
          {"inertial_number", p.inertial_number},
          {"inertial_number_std", p.inertial_number_std},
          {"samples", p.samples},
          {"runs", p.runs}};
}

analysis::Profile profile_from_summary(const json& j) {
  analysis::Profile p;
  if (!j.contains("profiles")) return p;
  const auto& q = j["profiles"];
  auto nums = [&](const char* k) {
    std::vector<double> v;
    if (q.contains(k)) {
      for (const auto& x : q[k]) v.push_back(x.is_number() ? x.get<double>() : NAN);
    }
    return v;
  };
  p.z_m = nums("z_m");
  p.vx_mps = nums("vx_mps");
  p.shear_rate_per_s = nums("shear_rate_per_s");
  p.pressure_pa = nums("pressure_pa");
  p.shear_stress_pa = nums("shear_stress_pa");
  p.solids_fraction = nums("solids_fraction");
  p.inertial_number = nums("inertial_number");
  p.dbar_m.assign(p.z_m.size(), NAN);
  p.samples = q.value("samples", 0);
  return p;
}

json dem_raw_json(const dem::DemOutputs& o) {
  json samples = json::array();
  for (const auto& s : o.samples) {
    json j = {{"t_s", s.t_s},
              {"lid_z_m", s.lid_z_m},
              {"count", s.count},
              {"sum_vx", s.sum_vx},
              {"volume_m3", s.volume_m3},
              {"plane_fx_n", s.plane_fx_n},
              {"plane_fz_n", s.plane_fz_n}};
    if (!s.volume_small_m3.empty()) j["volume_small_m3"] = s.volume_small_m3;
    samples.push_back(std::move(j));
  }
  json j = {{"bin_width_m", o.bin_width_m},
            {"bins", o.bins},
            {"area_m2", o.area_m2},
            {"samples", samples}};
  if (!o.intruder.empty()) {
    json t = json::array(), x = json::array(), y = json::array(), z = json::array();
    for (const auto& p : o.intruder)
      t.push_back(p.t_s), x.push_back(p.x_m), y.push_back(p.y_m), z.push_back(p.z_m);
    j["intruder"] = {{"t_s", t}, {"x_m", x}, {"y_m", y}, {"z_m", z}};
  }
  return j;
}

json dem_summary_json(const server::DemJobResult& r) {
  const double wall = r.prepare_wall_s + r.shear_wall_s;
  const double psteps = double(r.particles) * double(r.steps);
  json j = {
      {"kind", "dem"},
      {"scene", to_json(r.scene)},
      {"run",
       {{"wall_s", wall},
        {"prepare_wall_s", r.prepare_wall_s},
        {"threads", r.threads},
        {"steps", r.steps},
        {"particles", r.particles},
        {"particle_steps_per_s", r.shear_wall_s > 0 ? psteps / r.shear_wall_s : 0.0},
        {"dt_s", r.scene.dt_s},
        {"intruder_substeps", r.scene.intruder == Intruder::kNone ? 1 : r.scene.intruder_substeps},
        {"settle_s", r.raw.settle_s},
        {"settle_mean_speed_mps", r.raw.settle_mean_speed_mps},
        {"neighbor_rebuilds", r.raw.rebuilds}}},
      {"stability", to_json(r.stability)},
      {"profiles", profile_json(r.profile)},
  };
  if (r.shear_fit) {
    const auto& f = *r.shear_fit;
    j["profiles"]["shear_fit"] = {{"u0_mps", f.u0_mps},
                                  {"u0_err", f.u0_err},
                                  {"lambda_m", f.lambda_m},
                                  {"lambda_err", f.lambda_err},
                                  {"r_squared", f.r_squared},
                                  {"bins", f.n},
                                  {"form", "gammadot = (u0/lambda) exp(z/lambda)"}};
  }
  if (r.solids_fraction_fit) {
    const auto& f = *r.solids_fraction_fit;
    j["profiles"]["solids_fraction_fit"] = {{"phi_b", f.phi_b},
                                            {"phi_b_err", f.phi_b_err},
                                            {"phi_a", f.phi_a},
                                            {"phi_a_err", f.phi_a_err},
                                            {"theta_m", f.theta_m},
                                            {"theta_err", f.theta_err},
                                            {"r_squared", f.r_squared},
                                            {"bins", f.n},
                                            {"form", "Phi = phi_b - phi_a (1 - exp(z/theta))"}};
  }
  json err = {{"wall_s", wall},
              {"profiles",
               {{"method",
                 "standard error of each bin's time mean from 8 block averages of the samples "
                 "after the first 10 % of the shear"},
                {"vx_mps_err", r.profile.vx_mps_err},
                {"shear_rate_per_s_err", r.profile.shear_rate_per_s_err},
                {"pressure_pa_err", r.profile.pressure_pa_err},
                {"inertial_number_err", r.profile.inertial_number_err}}},
              {"discretisation",
               {{"dt_s", r.scene.dt_s},
                {"method",
                 "not estimated within a run: dt passes the stability criterion (see "
                 "stability); the dt-halving study is a separate benchmark"}}}};
  if (r.checkpoints) {
    const auto& t = r.raw.intruder;
    // The trajectory, subsampled to at most ~2000 points for the summary (raw.json has all).
    const std::size_t stride = std::max<std::size_t>(1, t.size() / 2000);
    json ts = json::array(), zs = json::array();
    for (std::size_t i = 0; i < t.size(); i += stride)
      ts.push_back(t[i].t_s), zs.push_back(t[i].z_m);
    json cps = json::array();
    double sum = 0, sum2 = 0;
    for (const auto& c : *r.checkpoints) {
      cps.push_back({{"z_mid_m", c.z_mid_m},
                     {"t_mid_s", c.t_mid_s},
                     {"w_seg_mps", c.w_seg_mps},
                     {"inertial_number", c.inertial_number},
                     {"shear_rate_per_s", c.shear_rate_per_s},
                     {"pressure_pa", c.pressure_pa},
                     {"shear_stress_pa", c.shear_stress_pa},
                     {"dbar_m", c.dbar_m}});
      sum += std::abs(c.w_seg_mps), sum2 += c.w_seg_mps * c.w_seg_mps;
    }
    const double n = double(r.checkpoints->size());
    j["intruder"] = {{"t_s", ts},
                     {"z_m", zs},
                     {"checkpoints", cps},
                     {"size_ratio", r.scene.large_diameter_m / r.scene.small_diameter_m},
                     {"kind", intruder_name(r.scene.intruder)}};
    const double mean = n > 0 ? sum / n : NAN;
    const double sd = n > 1 ? std::sqrt(std::max(0.0, (sum2 - n * mean * mean) / (n - 1))) : NAN;
    err["intruder"] = {{"mean_abs_w_seg_mps", mean},
                       {"mean_abs_w_seg_mps_err", n > 1 ? sd / std::sqrt(n) : NAN},
                       {"checkpoints", r.checkpoints->size()},
                       {"method",
                        "standard error of the mean |w_seg| over the run's checkpoints "
                        "in the analysed band; replicas shrink it as 1/sqrt(runs)"}};
  }
  if (r.concentration) j["concentration"] = concentration_json(*r.concentration);
  j["error"] = err;
  return j;
}

json concentration_json(const analysis::ConcentrationField& c) {
  return {{"t_s", c.t_s},
          {"z_m", c.z_m},
          {"phi_small", c.phi_small},
          {"com_small_m", c.com_small_m},
          {"com_large_m", c.com_large_m},
          {"interface_m", c.interface_m}};
}

json continuum_summary_json(const server::ContinuumJobResult& r) {
  const auto& st = r.solution.stats;
  double mass = 0;
  for (double e : r.solution.mass_error) mass = std::max(mass, e);
  return {
      {"kind", "continuum"},
      {"scene", to_json(r.scene)},
      {"run",
       {{"wall_s", r.wall_s + r.coarse_wall_s},
        {"solve_wall_s", r.wall_s},
        {"threads", 1},
        {"cells", r.scene.cells},
        {"steps", st.steps},
        {"rhs_evals", st.rhs_evals},
        {"jacobian_evals", st.jac_evals},
        {"newton_iters", st.newton_iters},
        {"error_test_fails", st.error_test_fails}}},
      {"concentration", concentration_json(r.field)},
      {"mass_balance", {{"max_relative_error", mass}, {"relative_error", r.solution.mass_error}}},
      {"error",
       {{"wall_s", r.wall_s + r.coarse_wall_s},
        {"com_small_err_m", r.com_small_err_m},
        {"rtol", r.scene.rtol},
        {"method",
         "spatial: Richardson estimate |COM(N cells) - COM(N/2 cells)| / 3 (second order); "
         "temporal: CVODE BDF local error control at rtol/atol"}}},
  };
}

json study_json(const analysis::StudyResult& s) {
  json fits = json::object(), validity = json::object();
  for (const auto& [law, lr] : s.laws) {
    const char* name = analysis::law_name(law);
    if (!lr.fitted) {
      fits[name] = {{"fitted", false}, {"reason", lr.why_not}};
      continue;
    }
    fits[name] = {
        {"A", lr.fit.A},         {"A_err", lr.fit.A_err},         {"B", lr.fit.B},
        {"B_err", lr.fit.B_err}, {"n_samples", lr.fit.n_samples}, {"r_squared", lr.fit.r_squared}};
    json bins = json::array();
    for (const auto& b : lr.validity.bins) {
      if (b.n == 0) continue;
      bins.push_back({{"I_lo", b.I_lo},
                      {"I_hi", b.I_hi},
                      {"n", b.n},
                      {"mean", b.mean},
                      {"p10", b.p10},
                      {"p90", b.p90}});
    }
    validity[name] = {{"I_lo", lr.validity.found ? json(lr.validity.I_lo) : json(nullptr)},
                      {"I_hi", lr.validity.found ? json(lr.validity.I_hi) : json(nullptr)},
                      {"tolerance", lr.validity.tolerance},
                      {"bins", bins}};
  }
  // The pooled samples, for the scaling-collapse plot; NaN (a sample a law cannot use) as null.
  auto arr = [](const std::vector<double>& v) {
    json a = json::array();
    for (double x : v) a.push_back(std::isfinite(x) ? json(x) : json(nullptr));
    return a;
  };
  json points = {{"size_ratio", arr(s.size_ratio)}, {"inertial_number", arr(s.inertial_number)}};
  for (const auto& [law, lr] : s.laws) {
    if (lr.fitted)
      points[analysis::law_name(law)] = {
          {"x", arr(lr.x)}, {"y", arr(lr.y)}, {"relative_error", arr(lr.rel_err)}};
  }
  return {{"kind", "analysis"},
          {"samples", s.samples},
          {"fits", fits},
          {"validity", validity},
          {"points", points}};
}

bool intruder_run_from_summary(const json& j, analysis::IntruderRun& out) {
  if (!j.contains("intruder") || !j["intruder"].contains("checkpoints")) return false;
  out.size_ratio = j["intruder"].value("size_ratio", 0.0);
  out.density_kgm3 = j["scene"].value("density_kgm3", 2500.0);
  out.gravity_mps2 = j["scene"].value("gravity_mps2", 9.81);
  auto num = [](const json& v) { return v.is_number() ? v.get<double>() : NAN; };
  for (const auto& c : j["intruder"]["checkpoints"]) {
    analysis::Checkpoint k{};
    k.z_mid_m = num(c["z_mid_m"]);
    k.w_seg_mps = num(c["w_seg_mps"]);
    k.inertial_number = num(c["inertial_number"]);
    k.shear_rate_per_s = num(c["shear_rate_per_s"]);
    k.pressure_pa = num(c["pressure_pa"]);
    k.shear_stress_pa = num(c["shear_stress_pa"]);
    k.dbar_m = num(c["dbar_m"]);
    out.checkpoints.push_back(k);
  }
  return true;
}

}  // namespace segscale::api
