#include "api/json/scene_json.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "engine/scene/presets.h"
#include "engine/scene/range_check.h"

namespace segscale::api {
namespace {

using nlohmann::json;

struct DemDouble {
  const char* name;
  double DemScene::*member;
};

// Plain numeric fields of a dem scene; the special ones (seed, enums, dt_s, and the fields that
// exist only for mixtures or only for intruders) are handled by name below.
constexpr DemDouble kDemDoubles[] = {
    {"length_m", &DemScene::length_m},
    {"width_m", &DemScene::width_m},
    {"height_m", &DemScene::height_m},
    {"small_diameter_m", &DemScene::small_diameter_m},
    {"large_diameter_m", &DemScene::large_diameter_m},
    {"polydispersity", &DemScene::polydispersity},
    {"density_kgm3", &DemScene::density_kgm3},
    {"fill_fraction", &DemScene::fill_fraction},
    {"kn_npm", &DemScene::kn_npm},
    {"kt_npm", &DemScene::kt_npm},
    {"gamma_n", &DemScene::gamma_n},
    {"gamma_t", &DemScene::gamma_t},
    {"friction", &DemScene::friction},
    {"u0_mps", &DemScene::u0_mps},
    {"p0_pa", &DemScene::p0_pa},
    {"gravity_mps2", &DemScene::gravity_mps2},
    {"duration_s", &DemScene::duration_s},
    {"settle_s", &DemScene::settle_s},
    {"sample_every_s", &DemScene::sample_every_s},
    {"trajectory_every_s", &DemScene::trajectory_every_s},
    {"bin_width_m", &DemScene::bin_width_m},
};

// The other dem fields, each with its JSON schema (for the OpenAPI document: scene_schemas),
// kept in one table with the names the parser accepts so that the two cannot drift apart.
struct DemSpecial {
  const char* name;
  const char* schema;
};
constexpr DemSpecial kDemSpecial[] = {
    {"seed", R"({"type": "integer", "minimum": 0})"},
    {"intruder", R"({"type": "string", "enum": ["none", "small", "large"]})"},
    {"small_fraction", R"({"type": "number", "description": "mixtures only"})"},
    {"intruder_start_z_frac",
     R"({"type": "number", "description": "intruder scenes only: start height / bed height"})"},
    {"damping", R"({"type": "string", "enum": ["absolute", "per_effective_mass"]})"},
    {"dt_s", R"({"oneOf": [{"type": "number"}, {"type": "string", "enum": ["auto"]}]})"},
    {"intruder_substeps",
     R"({"oneOf": [{"type": "integer", "minimum": 1, "maximum": 64},
                   {"type": "string", "enum": ["auto"]}]})"}};
static_assert(kMaxIntruderSubsteps == 64, "intruder_substeps' schema above");

struct ContinuumDouble {
  const char* name;
  double ContinuumScene::*member;
};

constexpr ContinuumDouble kContinuumDoubles[] = {
    {"phibar_s", &ContinuumScene::phibar_s},
    {"small_diameter_m", &ContinuumScene::small_diameter_m},
    {"large_diameter_m", &ContinuumScene::large_diameter_m},
    {"height_m", &ContinuumScene::height_m},
    {"A1", &ContinuumScene::A1},
    {"B1", &ContinuumScene::B1},
    {"diffusivity_coef", &ContinuumScene::diffusivity_coef},
    {"shear_u0_mps", &ContinuumScene::shear_u0_mps},
    {"shear_lambda_m", &ContinuumScene::shear_lambda_m},
    {"p0_pa", &ContinuumScene::p0_pa},
    {"solids_fraction", &ContinuumScene::solids_fraction},
    {"density_kgm3", &ContinuumScene::density_kgm3},
    {"gravity_mps2", &ContinuumScene::gravity_mps2},
    {"t_end_s", &ContinuumScene::t_end_s},
    {"rtol", &ContinuumScene::rtol},
    {"atol", &ContinuumScene::atol},
};

std::string type_name(const json& v) {
  if (v.is_number()) return "number";
  return v.type_name();
}

std::string shown(const json& v) {
  std::string s = v.dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

class ShapeChecker {
 public:
  explicit ShapeChecker(std::vector<Problem>& out) : out_(out) {}

  std::optional<double> number(const json& v, const std::string& path) {
    if (!v.is_number()) {
      wrong(path, v, "a number");
      return std::nullopt;
    }
    const double x = v.get<double>();
    if (!std::isfinite(x)) {
      out_.push_back({path, shown(v), "a finite number", path + " must be a finite number"});
      return std::nullopt;
    }
    return x;
  }

  std::optional<std::int64_t> integer(const json& v, const std::string& path, std::int64_t lo) {
    std::optional<std::int64_t> x;
    if (v.is_number_integer()) {
      x = v.get<std::int64_t>();
    } else if (v.is_number_float()) {
      const double d = v.get<double>();
      if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 9e15) x = std::int64_t(d);
    }
    if (!x || *x < lo) {
      out_.push_back({path, shown(v), "an integer >= " + std::to_string(lo),
                      path + " = " + shown(v) + " must be an integer >= " + std::to_string(lo)});
      return std::nullopt;
    }
    return x;
  }

  std::optional<std::string> one_of(const json& v, const std::string& path,
                                    std::initializer_list<const char*> names) {
    std::string allowed;
    for (const char* n : names) allowed += (allowed.empty() ? "" : ", ") + std::string(n);
    if (v.is_string()) {
      const auto s = v.get<std::string>();
      for (const char* n : names) {
        if (s == n) return s;
      }
    }
    out_.push_back(
        {path, shown(v), allowed, path + " = " + shown(v) + " is not one of: " + allowed});
    return std::nullopt;
  }

  void wrong(const std::string& path, const json& v, const std::string& expected) {
    out_.push_back({path, shown(v), expected,
                    path + ": expected " + expected + ", got " + type_name(v) + " " + shown(v)});
  }

  void unknown(const std::string& path, const std::string& allowed_hint) {
    out_.push_back({path, "", allowed_hint, "unknown field '" + path + "' (" + allowed_hint + ")"});
  }

 private:
  std::vector<Problem>& out_;
};

bool is_dem_field(const std::string& k) {
  return std::any_of(std::begin(kDemDoubles), std::end(kDemDoubles),
                     [&](const DemDouble& f) { return k == f.name; }) ||
         std::any_of(std::begin(kDemSpecial), std::end(kDemSpecial),
                     [&](const DemSpecial& f) { return k == f.name; });
}

// Reads a merged, complete dem object into a scene. `path_of` maps a key to the JSON path the
// user wrote it at (top level or inside overrides), so messages point at the user's text.
DemScene read_dem(const json& m, const std::map<std::string, std::string>& path_of,
                  std::vector<Problem>& problems) {
  ShapeChecker shape(problems);
  auto path = [&](const std::string& k) {
    auto it = path_of.find(k);
    return it == path_of.end() ? k : it->second;
  };
  DemScene s;
  for (const auto& f : kDemDoubles) {
    if (auto it = m.find(f.name); it != m.end()) {
      if (auto x = shape.number(*it, path(f.name))) s.*f.member = *x;
    }
  }
  if (auto it = m.find("seed"); it != m.end()) {
    if (auto x = shape.integer(*it, path("seed"), 0)) s.seed = static_cast<std::uint64_t>(*x);
  }
  if (auto it = m.find("intruder"); it != m.end()) {
    if (auto x = shape.one_of(*it, path("intruder"), {"none", "small", "large"})) {
      s.intruder =
          *x == "small" ? Intruder::kSmall : (*x == "large" ? Intruder::kLarge : Intruder::kNone);
    }
  }
  if (auto it = m.find("damping"); it != m.end()) {
    if (auto x = shape.one_of(*it, path("damping"), {"absolute", "per_effective_mass"})) {
      s.damping = *x == "absolute" ? Damping::kAbsolute : Damping::kPerEffectiveMass;
    }
  }
  if (auto it = m.find("dt_s"); it != m.end()) {
    if (it->is_string()) {
      if (shape.one_of(*it, path("dt_s"), {"auto"})) s.dt_auto = true;
    } else if (auto x = shape.number(*it, path("dt_s"))) {
      s.dt_auto = false;
      s.dt_s = *x;
    }
  }
  const bool mixture = s.intruder == Intruder::kNone;
  if (auto it = m.find("intruder_substeps"); it != m.end()) {
    if (mixture) {
      problems.push_back({path("intruder_substeps"), shown(*it), "absent when intruder is none",
                          path("intruder_substeps") +
                              " sub-steps the intruder's contacts; a mixture has no intruder"});
    } else if (it->is_string()) {
      if (shape.one_of(*it, path("intruder_substeps"), {"auto"})) s.intruder_substeps_auto = true;
    } else if (!it->is_number_integer()) {
      problems.push_back({path("intruder_substeps"), shown(*it),
                          "an integer 1.." + std::to_string(kMaxIntruderSubsteps) + " or \"auto\"",
                          path("intruder_substeps") + " must be a whole number of sub-steps"});
    } else if (const auto v = it->get<long long>(); v < 1 || v > kMaxIntruderSubsteps) {
      problems.push_back({path("intruder_substeps"), shown(*it),
                          "1.." + std::to_string(kMaxIntruderSubsteps) + " or \"auto\"",
                          path("intruder_substeps") + " = " + shown(*it) + " is outside 1.." +
                              std::to_string(kMaxIntruderSubsteps)});
    } else {
      s.intruder_substeps_auto = false;
      s.intruder_substeps = int(v);
    }
  }
  if (auto it = m.find("small_fraction"); it != m.end()) {
    if (!mixture) {
      problems.push_back({path("small_fraction"), shown(*it), "absent when intruder is set",
                          path("small_fraction") +
                              " applies only to mixtures (intruder: none); an intruder scene "
                              "has phibar_s = 0+ or 1- by definition"});
    } else if (auto x = shape.number(*it, path("small_fraction"))) {
      s.small_fraction = *x;
    }
  } else if (mixture) {
    problems.push_back({path("small_fraction"), "", "[0, 1]",
                        "small_fraction is required for a mixture (intruder: none)"});
  }
  if (auto it = m.find("intruder_start_z_frac"); it != m.end()) {
    if (mixture) {
      problems.push_back({path("intruder_start_z_frac"), shown(*it), "absent for a mixture",
                          path("intruder_start_z_frac") +
                              " applies only to intruder scenes (intruder: small or large)"});
    } else if (auto x = shape.number(*it, path("intruder_start_z_frac"))) {
      s.intruder_start_z_frac = *x;
    }
  } else if (!mixture) {
    s.intruder_start_z_frac = s.intruder == Intruder::kSmall ? 0.9 : 0.45;
  }
  return s;
}

void remap_fields(std::vector<Problem>& problems,
                  const std::map<std::string, std::string>& path_of) {
  for (auto& p : problems) {
    if (auto it = path_of.find(p.field); it != path_of.end() && it->second != p.field) {
      p.message = it->second + p.message.substr(p.message.find(p.field) == 0 ? p.field.size() : 0);
      p.field = it->second;
    }
  }
}

Result<Scene> parse_dem(const json& j) {
  std::vector<Problem> problems;
  ShapeChecker shape(problems);
  const std::string hint =
      "see dem_field_names in INTERFACE.md; with a preset, change fields "
      "at the top level or in overrides";

  json base;
  std::string preset, scale = "quick";
  if (auto it = j.find("scale"); it != j.end()) {
    if (it->is_string())
      scale = it->get<std::string>();
    else
      shape.wrong("scale", *it, "a string (paper or quick)");
  }
  if (auto it = j.find("preset"); it != j.end()) {
    if (!it->is_string()) {
      shape.wrong("preset", *it, "a string (S1..S5, L1..L5, M1..M3)");
    } else {
      preset = it->get<std::string>();
      auto r = dem_preset(preset, scale);
      if (!r.is_ok()) {
        for (const auto& p : r.status().problems()) problems.push_back(p);
      } else {
        base = to_json(r.value());
      }
    }
  } else if (j.contains("scale")) {
    problems.push_back({"scale", shown(j["scale"]), "only with preset",
                        "scale applies only together with preset"});
  }
  if (base.is_null()) base = to_json(DemScene{});

  // User-given fields, top level first, then overrides on top (a null override removes).
  std::map<std::string, std::string> path_of;
  json user = json::object();
  for (const auto& [k, v] : j.items()) {
    if (k == "kind" || k == "preset" || k == "scale" || k == "overrides") continue;
    if (!is_dem_field(k)) {
      shape.unknown(k, hint);
      continue;
    }
    user[k] = v;
    path_of[k] = k;
  }
  if (auto it = j.find("overrides"); it != j.end()) {
    if (!it->is_object()) {
      shape.wrong("overrides", *it, "an object of scene fields");
    } else {
      for (const auto& [k, v] : it->items()) {
        if (!is_dem_field(k)) {
          shape.unknown("overrides." + k, hint);
          continue;
        }
        user[k] = v;
        path_of[k] = "overrides." + k;
      }
    }
  }
  if (!problems.empty()) return Status::invalid(std::move(problems));

  // Switching between mixture and intruder drops the fields that belong to the other kind,
  // unless the user set them, so that an override such as {"intruder": "large"} on M2 works.
  if (user.contains("intruder") && user["intruder"].is_string()) {
    const bool to_mixture = user["intruder"] == "none";
    if (to_mixture && !user.contains("intruder_start_z_frac")) base.erase("intruder_start_z_frac");
    if (to_mixture && !user.contains("intruder_substeps")) base.erase("intruder_substeps");
    if (!to_mixture && !user.contains("small_fraction")) base.erase("small_fraction");
    if (!to_mixture && !user.contains("intruder_start_z_frac") &&
        user["intruder"] != base["intruder"]) {
      base.erase("intruder_start_z_frac");
    }
  }
  json merged = base;
  for (const auto& [k, v] : user.items()) {
    if (v.is_null())
      merged.erase(k);
    else
      merged[k] = v;
  }

  DemScene s = read_dem(merged, path_of, problems);
  s.preset = preset;
  s.scale = preset.empty() ? "" : scale;
  if (!problems.empty()) return Status::invalid(std::move(problems));
  auto physical = validate(s);
  if (!physical.empty()) {
    remap_fields(physical, path_of);
    return Status::invalid(std::move(physical));
  }
  return Scene{s};
}

Result<Scene> parse_continuum(const json& j) {
  std::vector<Problem> problems;
  ShapeChecker shape(problems);
  ContinuumScene s;
  for (const auto& [k, v] : j.items()) {
    if (k == "kind") continue;
    const auto* f = std::find_if(std::begin(kContinuumDoubles), std::end(kContinuumDoubles),
                                 [&](const ContinuumDouble& d) { return k == d.name; });
    if (f != std::end(kContinuumDoubles)) {
      if (auto x = shape.number(v, k)) s.*(f->member) = *x;
    } else if (k == "cells") {
      if (auto x = shape.integer(v, k, 1))
        s.cells = static_cast<int>(std::min<std::int64_t>(*x, 1 << 30));
    } else if (k == "output_times_s") {
      if (!v.is_array()) {
        shape.wrong(k, v, "an array of times in s");
      } else {
        s.output_times_s.clear();
        for (std::size_t i = 0; i < v.size(); ++i) {
          if (auto x = shape.number(v[i], k + "[" + std::to_string(i) + "]")) {
            s.output_times_s.push_back(*x);
          }
        }
      }
    } else {
      std::string hint = "a continuum scene takes";
      for (const auto& d : kContinuumDoubles) hint += std::string(" ") + d.name + ",";
      shape.unknown(k, hint + " output_times_s, cells");
    }
  }
  if (!j.contains("phibar_s")) {
    problems.push_back({"phibar_s", "", "(0, 1)",
                        "phibar_s (the column-mean small-particle concentration) is required"});
  }
  if (!problems.empty()) return Status::invalid(std::move(problems));
  auto physical = validate(s);
  if (!physical.empty()) return Status::invalid(std::move(physical));
  return Scene{s};
}

json optional_number(const std::optional<double>& x) {
  return x ? json(*x) : json(nullptr);
}

Result<Scene> parse_analysis(const json& j) {
  std::vector<Problem> problems;
  ShapeChecker shape(problems);
  AnalysisRequest r;
  bool has_jobs = false;
  for (const auto& [k, v] : j.items()) {
    if (k == "kind") continue;
    if (k == "jobs") {
      has_jobs = true;
      if (!v.is_array() || v.empty()) {
        shape.wrong(k, v, "a non-empty array of job ids");
        continue;
      }
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (v[i].is_string() && !v[i].get<std::string>().empty()) {
          r.jobs.push_back(v[i].get<std::string>());
        } else {
          shape.wrong("jobs[" + std::to_string(i) + "]", v[i], "a job id (string)");
        }
      }
    } else if (k == "tolerance") {
      if (auto x = shape.number(v, k)) {
        r.tolerance = *x;
        RangeChecker(problems).check(k, *x, 0, Bound::kOpen, 10, Bound::kOpen);
      }
    } else if (k == "min_samples") {
      if (auto x = shape.integer(v, k, 1)) r.min_samples = int(std::min<std::int64_t>(*x, 1 << 20));
    } else {
      shape.unknown(k, "an analysis takes jobs, tolerance, min_samples");
    }
  }
  if (!has_jobs)
    problems.push_back({"jobs", "", "a non-empty array of job ids", "jobs is required"});
  if (!problems.empty()) return Status::invalid(std::move(problems));
  return Scene{r};
}

Result<Scene> parse_compare(const json& j) {
  std::vector<Problem> problems;
  ShapeChecker shape(problems);
  CompareRequest r;
  for (const auto& [k, v] : j.items()) {
    if (k == "kind") continue;
    if (k == "dem_job" || k == "analysis_job") {
      if (!v.is_string() || v.get<std::string>().empty()) {
        shape.wrong(k, v, "a job id (string)");
      } else {
        (k == "dem_job" ? r.dem_job : r.analysis_job) = v.get<std::string>();
      }
    } else if (k == "A1" || k == "B1" || k == "I_lo" || k == "I_hi") {
      if (auto x = shape.number(v, k)) {
        (k == "A1" ? r.A1 : k == "B1" ? r.B1 : k == "I_lo" ? r.I_lo : r.I_hi) = *x;
      }
    } else if (k == "shear") {
      if (auto x = shape.one_of(v, k, {"dem", "paper"})) r.shear = *x;
    } else {
      shape.unknown(k, "a comparison takes dem_job, analysis_job, A1, B1, shear, I_lo, I_hi");
    }
  }
  if (!j.contains("dem_job"))
    problems.push_back({"dem_job", "", "a job id", "dem_job is required"});
  if (!problems.empty()) return Status::invalid(std::move(problems));
  RangeChecker c(problems);
  c.non_negative("A1", r.A1, 1e6, "");
  c.check("B1", r.B1, -10, Bound::kClosed, 10, Bound::kClosed);
  c.positive("I_lo", r.I_lo, 10, "");
  c.positive("I_hi", r.I_hi, 10, "");
  if (problems.empty() && r.I_hi <= r.I_lo) {
    c.fail("I_hi", r.I_hi, "> I_lo = " + format_number(r.I_lo),
           "the validity band must not be empty");
  }
  if (!problems.empty()) return Status::invalid(std::move(problems));
  return Scene{r};
}

}  // namespace

const std::vector<std::string>& dem_field_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : kDemDoubles) v.emplace_back(f.name);
    for (const auto& f : kDemSpecial) v.emplace_back(f.name);
    std::sort(v.begin(), v.end());
    return v;
  }();
  return names;
}

json scene_schemas() {
  auto object = [](json props, json required = json::array()) {
    json o = {
        {"type", "object"}, {"properties", std::move(props)}, {"additionalProperties", false}};
    if (!required.empty()) o["required"] = std::move(required);
    return o;
  };
  auto kind = [](const char* k) { return json{{"type", "string"}, {"enum", {k}}}; };
  const json number = {{"type", "number"}};
  json dem = json::object();
  for (const auto& f : kDemDoubles) dem[f.name] = number;
  for (const auto& f : kDemSpecial) dem[f.name] = json::parse(f.schema);
  json presets = json::array(), scales = json::array();
  for (const auto& p : dem_presets()) presets.push_back(p.name);
  for (const auto& p : dem_scales()) scales.push_back(p.name);
  json dem_scene = dem;
  dem_scene["kind"] = kind("dem");
  dem_scene["preset"] = {{"type", "string"}, {"enum", presets}};
  dem_scene["scale"] = {{"type", "string"}, {"enum", scales}, {"description", "with preset"}};
  dem_scene["overrides"] = {{"$ref", "#/components/schemas/DemOverrides"}};
  // A null override takes the field out of the preset's scene.
  json nullable = json::object();
  for (const auto& [k, v] : dem.items()) nullable[k] = {{"oneOf", {v, {{"type", "null"}}}}};
  json continuum = {{"kind", kind("continuum")},
                    {"cells", {{"type", "integer"}, {"minimum", 1}}},
                    {"output_times_s", {{"type", "array"}, {"items", number}}}};
  for (const auto& f : kContinuumDoubles) continuum[f.name] = number;
  const json analysis = {
      {"kind", kind("analysis")},
      {"jobs", {{"type", "array"}, {"minItems", 1}, {"items", {{"type", "string"}}}}},
      {"tolerance", {{"type", "number"}, {"exclusiveMinimum", 0}, {"exclusiveMaximum", 10}}},
      {"min_samples", {{"type", "integer"}, {"minimum", 1}}}};
  const json compare = {{"kind", kind("compare")},
                        {"dem_job", {{"type", "string"}}},
                        {"analysis_job", {{"type", "string"}}},
                        {"A1", number},
                        {"B1", number},
                        {"I_lo", number},
                        {"I_hi", number},
                        {"shear", {{"type", "string"}, {"enum", {"dem", "paper"}}}}};
  auto ref = [](const char* name) {
    return json{{"$ref", std::string("#/components/schemas/") + name}};
  };
  return {{"DemScene", object(dem_scene, {"kind"})},
          {"DemOverrides", object(nullable)},
          {"ContinuumScene", object(continuum, {"kind", "phibar_s"})},
          {"AnalysisScene", object(analysis, {"kind", "jobs"})},
          {"CompareScene", object(compare, {"kind", "dem_job"})},
          {"Scene",
           {{"oneOf",
             {ref("DemScene"), ref("ContinuumScene"), ref("AnalysisScene"), ref("CompareScene")}},
            {"discriminator",
             {{"propertyName", "kind"},
              {"mapping",
               {{"dem", "#/components/schemas/DemScene"},
                {"continuum", "#/components/schemas/ContinuumScene"},
                {"analysis", "#/components/schemas/AnalysisScene"},
                {"compare", "#/components/schemas/CompareScene"}}}}}}}};
}

Result<Scene> parse_scene(const json& j) {
  if (!j.is_object()) {
    return Status::invalid({{"", shown(j), "a JSON object", "a scene must be a JSON object"}});
  }
  auto kind = j.find("kind");
  if (kind == j.end()) {
    return Status::invalid(
        {{"kind", "", "dem, continuum", "kind is required (allowed: dem, continuum)"}});
  }
  if (*kind == "dem") return parse_dem(j);
  if (*kind == "continuum") return parse_continuum(j);
  if (*kind == "analysis") return parse_analysis(j);
  if (*kind == "compare") return parse_compare(j);
  return Status::invalid(
      {{"kind", shown(*kind), "dem, continuum, analysis, compare",
        "kind = " + shown(*kind) + " is not one of: dem, continuum, analysis, compare"}});
}

Result<Scene> parse_scene_text(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    return Status::invalid({{"", "", "valid JSON", std::string("malformed JSON: ") + e.what()}});
  }
  return parse_scene(j);
}

json to_json(const DemScene& s) {
  json j;
  j["kind"] = "dem";
  if (!s.preset.empty()) {
    j["preset"] = s.preset;
    j["scale"] = s.scale;
  }
  j["seed"] = s.seed;
  for (const auto& f : kDemDoubles) j[f.name] = s.*f.member;
  j["intruder"] = intruder_name(s.intruder);
  if (s.is_mixture()) {
    j["small_fraction"] = s.small_fraction;
  } else {
    j["intruder_start_z_frac"] = s.intruder_start_z_frac;
    j["intruder_substeps"] = s.intruder_substeps_auto ? json("auto") : json(s.intruder_substeps);
  }
  j["damping"] = damping_name(s.damping);
  j["dt_s"] = s.dt_auto ? json("auto") : json(s.dt_s);
  return j;
}

json to_json(const ContinuumScene& s) {
  json j;
  j["kind"] = "continuum";
  for (const auto& f : kContinuumDoubles) j[f.name] = s.*f.member;
  j["cells"] = s.cells;
  j["output_times_s"] = s.effective_output_times();
  return j;
}

json to_json(const AnalysisRequest& r) {
  return {{"kind", "analysis"},
          {"jobs", r.jobs},
          {"tolerance", r.tolerance},
          {"min_samples", r.min_samples}};
}

json to_json(const CompareRequest& r) {
  json j = {{"kind", "compare"}, {"dem_job", r.dem_job}, {"A1", r.A1},    {"B1", r.B1},
            {"shear", r.shear},  {"I_lo", r.I_lo},       {"I_hi", r.I_hi}};
  if (!r.analysis_job.empty()) j["analysis_job"] = r.analysis_job;
  return j;
}

json to_json(const Scene& scene) {
  return std::visit([](const auto& s) { return to_json(s); }, scene);
}

json to_json(const StabilityReport& r) {
  json contacts = json::array();
  for (const auto& c : r.contacts) {
    contacts.push_back({
        {"pair", c.pair},
        {"diameters_m",
         c.diameter2_m > 0 ? json{c.diameter1_m, c.diameter2_m} : json{c.diameter1_m, nullptr}},
        {"m_eff_kg", c.m_eff_kg},
        {"omega_dt", c.omega_dt},
        {"tc_over_dt", c.tc_over_dt},
        {"zeta", c.zeta},
        {"restitution", c.restitution},
        {"damping_dt_over_m", c.damping_dt_over_m},
        {"stability_normal", c.stability_normal},
        {"omega_t_dt", optional_number(c.omega_t_dt)},
        {"zeta_t", optional_number(c.zeta_t)},
        {"stability_tangential", optional_number(c.stability_tangential)},
        {"dt_max_s", c.dt_max_s},
        {"step_s", c.step_s},
    });
  }
  return {
      {"runnable", r.runnable},
      {"dt_s", r.dt_s},
      {"dt_auto", r.dt_auto},
      {"dt_recommended_s", r.dt_recommended_s},
      {"intruder_substeps", r.intruder_substeps},
      {"intruder_substeps_auto", r.intruder_substeps_auto},
      {"damping", r.damping},
      {"criterion",
       {{"max_stability_number", kMaxStabilityNumber},
        {"min_steps_per_collision", kMinStepsPerCollision},
        {"description",
         "explicit leapfrog stability number s = sqrt((omega dt)^2 + 2 c dt/m)/2 of the normal "
         "and tangential (m_t = 2/7 m_eff) oscillators at most 0.9 (1 is the exact limit), and "
         "t_c/dt = pi/(omega dt) at least 3"}}},
      {"contacts", contacts},
      {"problems", r.problems},
      {"warnings", r.warnings},
  };
}

json problems_json(const Status& status) {
  json arr = json::array();
  for (const auto& p : status.problems()) {
    arr.push_back(
        {{"field", p.field}, {"value", p.value}, {"allowed", p.allowed}, {"message", p.message}});
  }
  return arr;
}

}  // namespace segscale::api
