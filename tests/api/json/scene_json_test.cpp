// JSON shape checking of scenes: unknown keys, wrong types, enum names, overrides, and the
// canonical form that parses back to the same scene.
#include "api/json/scene_json.h"

#include <gtest/gtest.h>

#include <set>

#include "engine/scene/stability.h"

namespace segscale::api {
namespace {

using nlohmann::json;

Status fails(const json& j) {
  auto r = parse_scene(j);
  EXPECT_FALSE(r.is_ok()) << j.dump();
  return r.status();
}

std::string first_field(const json& j) {
  const auto st = fails(j);
  return st.problems().empty() ? "<none>" : st.problems().front().field;
}

TEST(SceneJson, PresetWithOverrides) {
  auto r = parse_scene(json::parse(
      R"({"kind":"dem","preset":"L2","scale":"paper","seed":7,"overrides":{"dt_s":"auto","friction":0.3}})"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto& s = std::get<DemScene>(r.value());
  EXPECT_EQ(s.seed, 7u);
  EXPECT_TRUE(s.dt_auto);
  EXPECT_EQ(s.friction, 0.3);
  EXPECT_EQ(s.large_diameter_m, 3e-3);
  EXPECT_EQ(s.preset, "L2");
}

TEST(SceneJson, CanonicalFormRoundTrips) {
  for (const char* name : {"S1", "L5", "M2"}) {
    for (const char* scale : {"paper", "quick"}) {
      auto r = parse_scene({{"kind", "dem"}, {"preset", name}, {"scale", scale}});
      ASSERT_TRUE(r.is_ok()) << r.status().message();
      const json canonical = to_json(r.value());
      auto again = parse_scene(canonical);
      ASSERT_TRUE(again.is_ok()) << again.status().message() << "\n" << canonical.dump();
      EXPECT_EQ(to_json(again.value()), canonical);
    }
  }
  ContinuumScene c;
  c.phibar_s = 0.25;
  auto rc = parse_scene(to_json(c));
  ASSERT_TRUE(rc.is_ok()) << rc.status().message();
  EXPECT_EQ(to_json(rc.value()), to_json(c));
}

// intruder_substeps: "auto" or a whole number 1..64, intruder scenes only; with "auto" the
// paper's S1 runs at the paper's dt, its intruder on 2 sub-steps (refused at 1).
TEST(SceneJson, IntruderSubsteps) {
  auto r = parse_scene(json::parse(
      R"({"kind":"dem","preset":"S1","scale":"paper","overrides":{"intruder_substeps":"auto"}})"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto& s = std::get<DemScene>(r.value());
  EXPECT_TRUE(s.intruder_substeps_auto);
  const auto report = analyse_stability(s);
  EXPECT_TRUE(report.runnable);
  EXPECT_EQ(report.dt_s, 1e-6);
  EXPECT_EQ(report.intruder_substeps, 2);
  EXPECT_EQ(to_json(report)["intruder_substeps"], 2);
  DemScene one = s;
  one.intruder_substeps_auto = false;
  EXPECT_FALSE(analyse_stability(one).runnable);  // the refusal names the way out
  EXPECT_NE(analyse_stability(one).problems.front().find("intruder_substeps >= 2"),
            std::string::npos);
  auto three = parse_scene(json::parse(R"({"kind":"dem","preset":"S1","intruder_substeps":3})"));
  ASSERT_TRUE(three.is_ok());
  EXPECT_EQ(std::get<DemScene>(three.value()).intruder_substeps, 3);
  EXPECT_EQ(to_json(three.value())["intruder_substeps"], 3);
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"S1","intruder_substeps":0})")),
            "intruder_substeps");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"S1","intruder_substeps":2.5})")),
            "intruder_substeps");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"S1","intruder_substeps":1000})")),
            "intruder_substeps");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"M2","intruder_substeps":2})")),
            "intruder_substeps");
}

TEST(SceneJson, ExplicitSceneWithoutPreset) {
  auto r = parse_scene(json::parse(R"({"kind":"dem","intruder":"small","small_diameter_m":0.001,
      "large_diameter_m":0.0015,"dt_s":5e-7})"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto& s = std::get<DemScene>(r.value());
  EXPECT_EQ(s.intruder, Intruder::kSmall);
  EXPECT_EQ(s.intruder_start_z_frac, 0.9);
  EXPECT_EQ(s.dt_s, 5e-7);
}

TEST(SceneJson, UnknownFieldsAreErrorsWithTheirPath) {
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","dt":1e-6})")), "dt");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","overrides":{"fricton":0.2}})")),
            "overrides.fricton");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"continuum","phibar_s":0.5,"cell":100})")), "cell");
}

TEST(SceneJson, WrongTypesNameTheField) {
  EXPECT_EQ(
      first_field(json::parse(R"({"kind":"dem","preset":"L2","overrides":{"kn_npm":"stiff"}})")),
      "overrides.kn_npm");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","seed":-3})")), "seed");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","seed":1.5})")), "seed");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","dt_s":"fast"})")), "dt_s");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","damping":"kg/s"})")),
            "damping");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","intruder":"medium"})")),
            "intruder");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","overrides":[1]})")),
            "overrides");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":7})")), "preset");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"continuum","phibar_s":0.5,"cells":12.5})")),
            "cells");
  EXPECT_EQ(
      first_field(json::parse(R"({"kind":"continuum","phibar_s":0.5,"output_times_s":[0,"x"]})")),
      "output_times_s[1]");
}

TEST(SceneJson, NonFiniteNumbersAreRefused) {
  json j = {{"kind", "dem"}, {"preset", "L2"}, {"overrides", {{"p0_pa", INFINITY}}}};
  const auto st = fails(j);
  ASSERT_FALSE(st.problems().empty());
  EXPECT_EQ(st.problems()[0].field, "overrides.p0_pa");
  EXPECT_NE(st.problems()[0].message.find("finite"), std::string::npos);
}

TEST(SceneJson, RangeProblemsCarryTheUsersPath) {
  const auto st =
      fails(json::parse(R"({"kind":"dem","preset":"L2","overrides":{"polydispersity":1.2}})"));
  ASSERT_FALSE(st.problems().empty());
  EXPECT_EQ(st.problems()[0].field, "overrides.polydispersity");
  EXPECT_NE(st.problems()[0].message.find("overrides.polydispersity = 1.2"), std::string::npos)
      << st.problems()[0].message;
  EXPECT_EQ(st.problems()[0].allowed, "[0, 1)");
}

TEST(SceneJson, SwitchingKindOfSceneDropsTheOtherKindsFields) {
  auto to_large = parse_scene(json::parse(
      R"({"kind":"dem","preset":"M2","scale":"paper","overrides":{"intruder":"large"}})"));
  ASSERT_TRUE(to_large.is_ok()) << to_large.status().message();
  EXPECT_EQ(std::get<DemScene>(to_large.value()).intruder_start_z_frac, 0.45);
  auto to_mix = parse_scene(json::parse(
      R"({"kind":"dem","preset":"L2","overrides":{"intruder":"none","small_fraction":0.3}})"));
  ASSERT_TRUE(to_mix.is_ok()) << to_mix.status().message();
  EXPECT_EQ(std::get<DemScene>(to_mix.value()).small_fraction, 0.3);
  EXPECT_EQ(first_field(json::parse(R"({"kind":"dem","preset":"L2","small_fraction":0.3})")),
            "small_fraction");
  EXPECT_EQ(
      first_field(json::parse(R"({"kind":"dem","preset":"L2","overrides":{"intruder":"none"}})")),
      "small_fraction");
}

TEST(SceneJson, KindAndShape) {
  EXPECT_EQ(first_field(json::parse(R"({"preset":"L2"})")), "kind");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"fluid"})")), "kind");
  EXPECT_EQ(first_field(json::parse(R"([1,2])")), "");
  EXPECT_EQ(first_field(json::parse(R"({"kind":"continuum"})")), "phibar_s");
  auto bad = parse_scene_text("{\"kind\": \"dem\",");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("malformed JSON"), std::string::npos);
}

TEST(SceneJson, StabilityReportHasTheInterfaceFields) {
  auto r = parse_scene(json::parse(R"({"kind":"dem","preset":"S1","scale":"paper"})"));
  ASSERT_TRUE(r.is_ok());
  const json j = to_json(analyse_stability(std::get<DemScene>(r.value())));
  for (const char* k : {"runnable", "dt_s", "dt_recommended_s", "contacts", "problems"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_FALSE(j["runnable"].get<bool>());
  for (const char* k : {"pair", "m_eff_kg", "omega_dt", "tc_over_dt", "zeta", "restitution"}) {
    EXPECT_TRUE(j["contacts"][0].contains(k)) << k;
  }
}

}  // namespace
}  // namespace segscale::api

namespace segscale::api {
namespace {

TEST(SceneJson, AnalysisAndCompareRequests) {
  auto a = parse_scene(
      nlohmann::json::parse(R"({"kind":"analysis","jobs":["j1","j2"],"tolerance":0.2})"));
  ASSERT_TRUE(a.is_ok()) << a.status().message();
  EXPECT_EQ(std::get<AnalysisRequest>(a.value()).jobs.size(), 2u);
  EXPECT_EQ(to_json(a.value())["tolerance"], 0.2);
  EXPECT_EQ(first_field(nlohmann::json::parse(R"({"kind":"analysis","jobs":[]})")), "jobs");
  EXPECT_EQ(first_field(nlohmann::json::parse(R"({"kind":"analysis","jobs":["a",3]})")), "jobs[1]");
  EXPECT_EQ(
      first_field(nlohmann::json::parse(R"({"kind":"analysis","jobs":["a"],"tolerance":-1})")),
      "tolerance");
  EXPECT_EQ(first_field(nlohmann::json::parse(R"({"kind":"analysis","job":["a"]})")), "job");

  auto c =
      parse_scene(nlohmann::json::parse(R"({"kind":"compare","dem_job":"m2","shear":"paper"})"));
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(std::get<CompareRequest>(c.value()).A1, 7.75);
  EXPECT_EQ(first_field(nlohmann::json::parse(R"({"kind":"compare"})")), "dem_job");
  EXPECT_EQ(first_field(nlohmann::json::parse(R"({"kind":"compare","dem_job":"m","shear":"x"})")),
            "shear");
  EXPECT_EQ(first_field(
                nlohmann::json::parse(R"({"kind":"compare","dem_job":"m","I_lo":0.2,"I_hi":0.1})")),
            "I_hi");
}

// The OpenAPI schemas (scene_schemas) against the parser: every property a schema names is a
// field the parser takes for that kind (never "unknown field"), every dem field the parser
// takes is in the dem schema and its overrides, every continuum field the parser lists in its
// hint is in the continuum schema, and a preset's canonical scene uses only schema names.
TEST(SceneJson, OpenApiSchemasListEveryFieldTheParserTakes) {
  const json schemas = scene_schemas();
  auto unknown = [](const json& scene, const std::string& field) {
    const auto r = parse_scene(scene);
    if (r.is_ok()) return false;
    for (const auto& p : r.status().problems()) {
      if (p.message.rfind("unknown field '" + field + "'", 0) == 0) return true;
    }
    return false;
  };
  auto names = [](const json& schema) {
    std::set<std::string> v;
    for (const auto& [k, _] : schema["properties"].items()) v.insert(k);
    return v;
  };
  const std::pair<const char*, const char*> kinds[] = {{"DemScene", "dem"},
                                                       {"ContinuumScene", "continuum"},
                                                       {"AnalysisScene", "analysis"},
                                                       {"CompareScene", "compare"}};
  for (const auto& [schema, kind] : kinds) {
    ASSERT_TRUE(schemas.contains(schema)) << schema;
    EXPECT_EQ(schemas[schema]["additionalProperties"], false);
    for (const auto& k : names(schemas[schema])) {
      EXPECT_FALSE(unknown({{"kind", kind}, {k, 1}}, k)) << kind << "." << k;
    }
    EXPECT_TRUE(unknown({{"kind", kind}, {"no_such_field", 1}}, "no_such_field")) << kind;
    EXPECT_EQ(schemas["Scene"]["discriminator"]["mapping"][kind],
              std::string("#/components/schemas/") + schema);
  }
  const auto dem = names(schemas["DemScene"]), overrides = names(schemas["DemOverrides"]);
  for (const auto& k : dem_field_names()) {
    EXPECT_TRUE(dem.count(k)) << k;
    EXPECT_TRUE(overrides.count(k)) << k;
    EXPECT_FALSE(
        unknown({{"kind", "dem"}, {"preset", "L2"}, {"overrides", {{k, 1}}}}, "overrides." + k))
        << k;
  }
  EXPECT_EQ(overrides.size(), dem_field_names().size());
  EXPECT_EQ(dem.size(), dem_field_names().size() + 4);  // kind, preset, scale, overrides
  // The continuum parser's hint is built from its table: each name in it has a schema.
  const auto r = parse_scene({{"kind", "continuum"}, {"no_such_field", 1}});
  ASSERT_FALSE(r.is_ok());
  const std::string allowed = r.status().problems().front().allowed;
  ASSERT_NE(allowed.find(" takes "), std::string::npos) << allowed;
  const std::string hint = allowed.substr(allowed.find(" takes ") + 7);
  std::set<std::string> listed;
  for (std::size_t a = 0, b; (a = hint.find_first_not_of(" ,", a)) != std::string::npos; a = b) {
    b = hint.find_first_of(" ,", a);
    listed.insert(hint.substr(a, b - a));
  }
  const auto continuum = names(schemas["ContinuumScene"]);
  for (const auto& k : listed) EXPECT_TRUE(continuum.count(k)) << k << " has no schema";
  EXPECT_GT(listed.size(), 10u);
  for (const auto& k : continuum) {
    if (k != "kind") {
      EXPECT_TRUE(listed.count(k)) << k << " not in the hint: " << hint;
    }
  }
  for (const char* preset : {"L2", "M1", "S3"}) {
    const json canonical =
        to_json(parse_scene({{"kind", "dem"}, {"preset", preset}, {"scale", "paper"}}).value());
    for (const auto& [k, _] : canonical.items()) EXPECT_TRUE(dem.count(k)) << preset << "." << k;
  }
}

}  // namespace
}  // namespace segscale::api
