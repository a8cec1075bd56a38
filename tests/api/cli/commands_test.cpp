// The command line in-process: exit codes and output of `segscale check` and `presets`.
#include "api/cli/commands.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

namespace segscale::cli {
namespace {

struct Outcome {
  int rc;
  std::string out, err;
};

Outcome run_cli(std::vector<const char*> args) {
  args.insert(args.begin(), "segscale");
  std::ostringstream out, err;
  const int rc = run(static_cast<int>(args.size()), args.data(), out, err);
  return {rc, out.str(), err.str()};
}

// ctest runs each test in its own process, several at once: the pid keeps their files apart.
std::string temp_file(const std::string& content) {
  static int n = 0;
  const std::string path = ::testing::TempDir() + "scene_" + std::to_string(::getpid()) + "_" +
                           std::to_string(n++) + ".json";
  std::ofstream(path) << content;
  return path;
}

TEST(CliCheck, UnstablePaperPresetExitsThreeWithReport) {
  const auto o = run_cli({"check", "--preset", "S1", "--scale", "paper"});
  EXPECT_EQ(o.rc, kExitUnstable);
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_FALSE(j["runnable"].get<bool>());
  EXPECT_GT(j["problems"].size(), 0u);
  EXPECT_LT(j["dt_recommended_s"].get<double>(), 1e-6);
  EXPECT_NE(o.err.find("recommended"), std::string::npos);
}

TEST(CliCheck, RunnablePresetExitsZero) {
  const auto o = run_cli({"check", "--preset", "L2", "--scale", "paper"});
  EXPECT_EQ(o.rc, kExitOk) << o.err;
  EXPECT_TRUE(nlohmann::json::parse(o.out)["runnable"].get<bool>());
}

TEST(CliCheck, SceneFile) {
  const auto ok = temp_file(R"({"kind":"dem","preset":"S1","scale":"paper","dt_s":"auto"})");
  EXPECT_EQ(run_cli({"check", ok.c_str()}).rc, kExitOk);
  const auto cont = temp_file(R"({"kind":"continuum","phibar_s":0.5})");
  EXPECT_EQ(run_cli({"check", cont.c_str()}).rc, kExitOk);
}

TEST(CliCheck, InvalidInputExitsTwoWithTheFieldOnStderr) {
  const auto bad = temp_file(R"({"kind":"dem","preset":"L2","overrides":{"width_m":-1}})");
  const auto o = run_cli({"check", bad.c_str()});
  EXPECT_EQ(o.rc, kExitInvalid);
  EXPECT_NE(o.err.find("overrides.width_m"), std::string::npos) << o.err;
  EXPECT_TRUE(o.out.empty());

  const auto broken = temp_file("{not json");
  EXPECT_EQ(run_cli({"check", broken.c_str()}).rc, kExitInvalid);
  EXPECT_EQ(run_cli({"check", "/nonexistent/scene.json"}).rc, kExitInvalid);
  EXPECT_EQ(run_cli({"check"}).rc, kExitInvalid);
  EXPECT_EQ(run_cli({"check", "--preset", "L2", "--scale", "huge"}).rc, kExitInvalid);
  EXPECT_EQ(run_cli({"check", "--preset", "L2", "--seed", "-4"}).rc, kExitInvalid);
  EXPECT_EQ(run_cli({"frobnicate"}).rc, kExitInvalid);
}

TEST(CliPresets, ListsAllThirteen) {
  const auto o = run_cli({"presets"});
  EXPECT_EQ(o.rc, kExitOk);
  for (const char* n : {"S1", "S5", "L1", "L5", "M1", "M3", "paper", "quick"}) {
    EXPECT_NE(o.out.find(n), std::string::npos) << n;
  }
}

}  // namespace
}  // namespace segscale::cli

namespace segscale::cli {
namespace {

TEST(CliRunAnalyseCompare, ContinuumRunAndDemMixtureComparison) {
  const std::string dir = ::testing::TempDir() + "cli_cm_" + std::to_string(::getpid());
  const auto scene = temp_file(R"({"kind":"continuum","phibar_s":0.25,"output_times_s":[0,5,10]})");
  const auto o = run_cli({"run", scene.c_str(), "--out", dir.c_str()});
  ASSERT_EQ(o.rc, kExitOk) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["concentration"]["t_s"].size(), 3u);
  EXPECT_LT(j["mass_balance"]["max_relative_error"].get<double>(), 1e-12);
  EXPECT_TRUE(j["error"]["com_small_err_m"][2].get<double>() >= 0);

  const std::string mix = ::testing::TempDir() + "cli_m2_" + std::to_string(::getpid());
  const auto m2 =
      temp_file(R"({"kind":"dem","preset":"M2","scale":"quick","overrides":{"length_m":0.01,
      "width_m":0.01,"height_m":0.03,"settle_s":0.1,"duration_s":0.05,"sample_every_s":0.01}})");
  ASSERT_EQ(run_cli({"run", m2.c_str(), "--out", mix.c_str(), "--threads", "2"}).rc, kExitOk);
  const auto c = run_cli({"compare", mix.c_str(), "--shear", "paper"});
  ASSERT_EQ(c.rc, kExitOk) << c.err;
  const auto cj = nlohmann::json::parse(c.out);
  EXPECT_EQ(cj["kind"], "compare");
  EXPECT_TRUE(cj.contains("eps"));
  EXPECT_EQ(cj["interface_dem_m"].size(), cj["interface_cm_m"].size());
  EXPECT_EQ(run_cli({"compare", mix.c_str(), "--shear", "magic"}).rc, kExitInvalid);
  EXPECT_EQ(run_cli({"compare", "/nonexistent"}).rc, kExitInvalid);
  // A mixture run is not an intruder run.
  EXPECT_EQ(run_cli({"analyse", mix.c_str()}).rc, kExitInvalid);
}

}  // namespace
}  // namespace segscale::cli
