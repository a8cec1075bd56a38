// A campaign request (INTERFACE.md "Campaigns": the paper's study in one call) expanded into
// the jobs it runs, before any of them exists: each intruder case's replicas and each mixture
// as a dem job, one analysis over the intruder jobs, one comparison per mixture. Every field
// and every dem case is validated here, so a request that fails here creates nothing; the
// daemon then only needs room for places() jobs and their ids.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

namespace segscale::api {

struct CampaignPlan {
  struct DemJob {
    std::string preset;    // S1 .. L5, M1 .. M3
    int seed;              // the replica, from 1
    nlohmann::json scene;  // canonical dem scene
  };
  nlohmann::json scale, replicas, overrides;       // as requested, for the campaign's record
  double tolerance = 0.3;                          // of the analysis
  nlohmann::json notes = nlohmann::json::array();  // the cases that run at another dt
  std::vector<DemJob> intruders;                   // S1..S5, L1..L5, replica by replica
  std::vector<DemJob> mixtures;                    // M1..M3, one each

  // Every job of the campaign: the dem jobs, the analysis, one comparison per mixture.
  long long places() const { return (long long)(intruders.size() + 2 * mixtures.size()) + 1; }
  // Canonical scenes of the analysis over the intruder jobs' ids and of a mixture's
  // comparison (both valid by construction: the tolerance was checked with the plan).
  nlohmann::json analysis_scene(const std::vector<std::string>& intruder_ids) const;
  static nlohmann::json compare_scene(const std::string& dem_id, const std::string& analysis_id);
};

// Why a request was refused: a sentence, the request's field it is about, and for a dem case
// its overrides make invalid, that scene's problems (problems_json), else null.
struct CampaignProblem {
  std::string detail, field;
  nlohmann::json problems;
};

// A case the stability check refuses at its dt (a small intruder's contacts) first sub-steps
// its intruder, which keeps the bulk at the preset's dt; failing that, the whole cell takes
// the dt the check recommends. Either is said in notes.
std::variant<CampaignPlan, CampaignProblem> plan_campaign(const nlohmann::json& body);

inline constexpr int kMaxReplicas = 20;

// The request's OpenAPI 3 schema (its overrides: scene_schemas()' DemOverrides).
nlohmann::json campaign_schema();

}  // namespace segscale::api
