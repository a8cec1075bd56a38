#include "api/json/campaign.h"

#include <utility>

#include "api/json/scene_json.h"
#include "engine/scene/stability.h"

namespace segscale::api {

using nlohmann::json;

json CampaignPlan::analysis_scene(const std::vector<std::string>& intruder_ids) const {
  const json j = {
      {"kind", "analysis"}, {"jobs", intruder_ids}, {"tolerance", tolerance}, {"min_samples", 5}};
  return to_json(parse_scene(j).value());
}

json CampaignPlan::compare_scene(const std::string& dem_id, const std::string& analysis_id) {
  const json j = {{"kind", "compare"}, {"dem_job", dem_id}, {"analysis_job", analysis_id}};
  return to_json(parse_scene(j).value());
}

json campaign_schema() {
  // The scale and the tolerance as the scenes' schemas have them (the dem scale without its
  // "with preset" note: a campaign always has its preset).
  const json scenes = scene_schemas();
  json scale = scenes["DemScene"]["properties"]["scale"];
  scale.erase("description");
  return {{"type", "object"},
          {"additionalProperties", false},
          {"properties",
           {{"preset", {{"type", "string"}, {"enum", {"paper"}}}},
            {"scale", scale},
            {"replicas", {{"type", "integer"}, {"minimum", 1}, {"maximum", kMaxReplicas}}},
            {"overrides", {{"$ref", "#/components/schemas/DemOverrides"}}},
            {"tolerance", scenes["AnalysisScene"]["properties"]["tolerance"]}}}};
}

std::variant<CampaignPlan, CampaignProblem> plan_campaign(const json& body) {
  auto refuse = [](std::string detail, std::string field = "", json problems = nullptr) {
    return CampaignProblem{std::move(detail), std::move(field), std::move(problems)};
  };
  if (!body.is_object()) return refuse("a campaign must be a JSON object");
  for (const auto& [k, v] : body.items()) {
    if (k != "preset" && k != "scale" && k != "replicas" && k != "overrides" && k != "tolerance") {
      return refuse(
          "unknown field '" + k + "' (allowed: preset, scale, replicas, overrides, tolerance)", k);
    }
  }
  if (body.value("preset", json("paper")) != "paper")
    return refuse("preset must be 'paper' (the study of the paper)", "preset");
  CampaignPlan plan;
  plan.scale = body.value("scale", json("quick"));
  if (!plan.scale.is_string() || (plan.scale != "quick" && plan.scale != "paper"))
    return refuse("scale must be 'quick' or 'paper'", "scale");
  plan.replicas = body.value("replicas", json(5));
  // Compared as JSON numbers: a huge integer must not wrap into the range as an int.
  if (!plan.replicas.is_number_integer() || plan.replicas < 1 || plan.replicas > kMaxReplicas) {
    return refuse("replicas must be an integer in [1, " + std::to_string(kMaxReplicas) + "]",
                  "replicas");
  }
  plan.overrides = body.value("overrides", json::object());
  if (!plan.overrides.is_object())
    return refuse("overrides must be an object of dem fields", "overrides");
  // The analysis is checked now (with a stand-in id), not once its dem jobs are queued.
  const json tol = body.value("tolerance", json(0.3));
  const auto an = parse_scene({{"kind", "analysis"}, {"jobs", {"planned"}}, {"tolerance", tol}});
  if (!an.is_ok()) return refuse(an.status().message(), "tolerance");
  plan.tolerance = std::get<AnalysisRequest>(an.value()).tolerance;

  std::string failed;  // the first dem case the overrides make invalid
  Status failure;
  auto add_dem = [&](std::vector<CampaignPlan::DemJob>& to, const std::string& preset, int seed) {
    json sc = {{"kind", "dem"},
               {"preset", preset},
               {"scale", plan.scale},
               {"seed", seed},
               {"overrides", plan.overrides}};
    auto parsed = parse_scene(sc);
    if (!parsed.is_ok()) {
      failed = preset, failure = parsed.status();
      return false;
    }
    if (!analyse_stability(std::get<DemScene>(parsed.value())).runnable) {
      json sub = sc;
      sub["overrides"]["intruder_substeps"] = "auto";
      auto with_sub = parse_scene(sub);
      if (with_sub.is_ok() && analyse_stability(std::get<DemScene>(with_sub.value())).runnable) {
        parsed = std::move(with_sub);
        if (seed == 1)
          plan.notes.push_back(preset +
                               " runs with intruder_substeps: auto (its intruder's contacts are "
                               "refused at the preset's dt; the bulk keeps it)");
      } else {
        sc["overrides"]["dt_s"] = "auto";
        parsed = parse_scene(sc);
        if (!parsed.is_ok()) {
          failed = preset, failure = parsed.status();
          return false;
        }
        if (seed == 1)
          plan.notes.push_back(preset +
                               " runs with dt_s: auto (the stability check refuses its dt)");
      }
    }
    to.push_back({preset, seed, to_json(parsed.value())});
    return true;
  };
  for (const char* p : {"S1", "S2", "S3", "S4", "S5", "L1", "L2", "L3", "L4", "L5"}) {
    for (int r = 1; r <= plan.replicas.get<int>(); ++r) {
      if (!add_dem(plan.intruders, p, r))
        return refuse(failed + ": " + failure.message(), "overrides", problems_json(failure));
    }
  }
  for (const char* p : {"M1", "M2", "M3"}) {
    if (!add_dem(plan.mixtures, p, 1))
      return refuse(failed + ": " + failure.message(), "overrides", problems_json(failure));
  }
  return plan;
}

}  // namespace segscale::api
