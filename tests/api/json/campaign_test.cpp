// The campaign's expansion into jobs (api/json/campaign.h): the paper's study case by case,
// every planned dem case runnable at the dt it gets, and every bad request refused by the
// field it is about before any job exists.
#include "api/json/campaign.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "api/json/scene_json.h"
#include "engine/scene/stability.h"

namespace segscale::api {
namespace {

using nlohmann::json;

CampaignPlan plan(const json& body) {
  auto r = plan_campaign(body);
  if (const auto* p = std::get_if<CampaignProblem>(&r)) ADD_FAILURE() << p->detail;
  return std::get<CampaignPlan>(r);
}

CampaignProblem refused(const json& body) {
  auto r = plan_campaign(body);
  EXPECT_TRUE(std::holds_alternative<CampaignProblem>(r)) << body.dump();
  return std::holds_alternative<CampaignProblem>(r) ? std::get<CampaignProblem>(r)
                                                    : CampaignProblem{};
}

// INTERFACE.md: S1..S5 and L1..L5 with 5 replicas each, M1..M3, then the analysis and one
// comparison per mixture: 57 jobs (the README's count).
TEST(Campaign, PaperStudyIsEveryCaseReplicaAndMixture) {
  const auto p = plan(json::object());
  ASSERT_EQ(p.intruders.size(), 50u);
  ASSERT_EQ(p.mixtures.size(), 3u);
  EXPECT_EQ(p.places(), 57);
  EXPECT_EQ(p.scale, "quick");
  EXPECT_EQ(p.tolerance, 0.3);
  const char* cases[] = {"S1", "S2", "S3", "S4", "S5", "L1", "L2", "L3", "L4", "L5"};
  for (std::size_t k = 0; k < p.intruders.size(); ++k) {
    const auto& d = p.intruders[k];
    EXPECT_EQ(d.preset, cases[k / 5]);
    EXPECT_EQ(d.seed, int(k % 5) + 1);
    EXPECT_EQ(d.scene["preset"], d.preset);
    EXPECT_EQ(d.scene["seed"], d.seed);
    EXPECT_EQ(d.scene["scale"], "quick");
  }
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(p.mixtures[k].preset, "M" + std::to_string(k + 1));
  const auto one = plan({{"replicas", 1}, {"scale", "paper"}, {"tolerance", 0.25}});
  EXPECT_EQ(one.places(), 17);
  EXPECT_EQ(one.tolerance, 0.25);
}

// The fallbacks' point: each case runs at a dt its stability check accepts; a case whose
// preset runs as it is keeps its scene, and one that needed a fallback says so in the notes
// (once, whatever the replicas).
TEST(Campaign, EveryPlannedCaseIsRunnableAndItsFallbackNoted) {
  for (const char* scale : {"quick", "paper"}) {
    const auto p = plan({{"scale", scale}, {"replicas", 2}});
    std::set<std::string> fell_back, noted;
    for (const auto& n : p.notes) noted.insert(n.get<std::string>().substr(0, 2));
    for (const auto* jobs : {&p.intruders, &p.mixtures}) {
      for (const auto& d : *jobs) {
        auto parsed = parse_scene(d.scene);
        ASSERT_TRUE(parsed.is_ok()) << parsed.status().message();
        EXPECT_TRUE(analyse_stability(std::get<DemScene>(parsed.value())).runnable)
            << scale << " " << d.preset;
        auto as_is = parse_scene(
            {{"kind", "dem"}, {"preset", d.preset}, {"scale", scale}, {"seed", d.seed}});
        ASSERT_TRUE(as_is.is_ok());
        if (analyse_stability(std::get<DemScene>(as_is.value())).runnable) {
          EXPECT_EQ(d.scene, to_json(as_is.value())) << scale << " " << d.preset;
        } else {
          fell_back.insert(d.preset);
        }
      }
    }
    EXPECT_EQ(noted, fell_back) << scale << ": " << p.notes.dump();
    EXPECT_EQ(p.notes.size(), fell_back.size()) << p.notes.dump();
    // The paper's smallest intruders cannot run at the preset's dt at the paper's scale:
    // there the plan must take a fallback, or the checks above would prove little.
    if (std::string(scale) == "paper") {
      EXPECT_FALSE(fell_back.empty());
    }
  }
}

TEST(Campaign, RefusesEachBadFieldByName) {
  const std::pair<json, std::string> cases[] = {
      {json::array(), ""},
      {{{"replica", 2}}, "replica"},
      {{{"preset", "L2"}}, "preset"},
      {{{"scale", "big"}}, "scale"},
      {{{"scale", 1}}, "scale"},
      {{{"replicas", 0}}, "replicas"},
      {{{"replicas", 21}}, "replicas"},
      {{{"replicas", 1.5}}, "replicas"},
      {{{"replicas", "3"}}, "replicas"},
      {{{"replicas", 4294967301ULL}}, "replicas"},  // 2^32 + 5: 5 if it wrapped as an int
      {{{"replicas", -4294967291LL}}, "replicas"},
      {{{"overrides", json::array()}}, "overrides"},
      {{{"tolerance", -1}}, "tolerance"},
      {{{"tolerance", 10}}, "tolerance"},
      {{{"tolerance", "x"}}, "tolerance"},
  };
  for (const auto& [body, field] : cases) {
    const auto p = refused(body);
    EXPECT_EQ(p.field, field) << body.dump() << ": " << p.detail;
    EXPECT_FALSE(p.detail.empty()) << body.dump();
  }
}

TEST(Campaign, BadOverrideNamesTheCaseAndItsProblems) {
  const auto p = refused({{"overrides", {{"width_m", -1}}}});
  EXPECT_EQ(p.field, "overrides");
  EXPECT_EQ(p.detail.rfind("S1: ", 0), 0u) << p.detail;
  ASSERT_TRUE(p.problems.is_array());
  ASSERT_FALSE(p.problems.empty());
  EXPECT_NE(p.problems.dump().find("width_m"), std::string::npos) << p.problems.dump();
  EXPECT_EQ(refused({{"overrides", {{"no_such_field", 1}}}}).field, "overrides");
}

TEST(Campaign, AnalysisAndComparisonScenesAreCanonical) {
  const auto p = plan({{"replicas", 1}, {"tolerance", 0.2}});
  const json an = p.analysis_scene({"j1", "j2"});
  auto parsed = parse_scene(an);
  ASSERT_TRUE(parsed.is_ok());
  const auto& a = std::get<AnalysisRequest>(parsed.value());
  EXPECT_EQ(a.jobs, (std::vector<std::string>{"j1", "j2"}));
  EXPECT_EQ(a.tolerance, 0.2);
  EXPECT_EQ(to_json(parsed.value()), an);
  const json cm = CampaignPlan::compare_scene("jM", "jA");
  auto c = parse_scene(cm);
  ASSERT_TRUE(c.is_ok());
  EXPECT_EQ(std::get<CompareRequest>(c.value()).dem_job, "jM");
  EXPECT_EQ(std::get<CompareRequest>(c.value()).analysis_job, "jA");
}

// The OpenAPI schema of the request against plan_campaign: each property it names is taken
// (with a value inside the schema's range) and the schema's bounds on replicas are the plan's.
TEST(Campaign, SchemaNamesWhatThePlanTakes) {
  const json schema = campaign_schema();
  EXPECT_EQ(schema["additionalProperties"], false);
  const json good = {{"preset", "paper"},
                     {"scale", "quick"},
                     {"replicas", 1},
                     {"overrides", json::object()},
                     {"tolerance", 0.3}};
  for (const auto& [k, _] : schema["properties"].items()) {
    ASSERT_TRUE(good.contains(k)) << k;
    auto r = plan_campaign({{k, good[k]}});
    EXPECT_TRUE(std::holds_alternative<CampaignPlan>(r)) << k;
  }
  EXPECT_EQ(schema["properties"].size(), good.size());
  const int most = schema["properties"]["replicas"]["maximum"];
  EXPECT_TRUE(std::holds_alternative<CampaignPlan>(plan_campaign({{"replicas", most}})));
  EXPECT_EQ(refused({{"replicas", most + 1}}).field, "replicas");
}

}  // namespace
}  // namespace segscale::api
