// The campaign report: the table puts each fitted value beside the paper's, says why a law was
// not fitted, survives missing sections, and the figures are drawn from the jobs' data.
#include "api/cli/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace segscale::cli {
namespace {

using nlohmann::json;

ReportInputs synthetic() {
  ReportInputs in;
  in.campaign = json::parse(R"({
    "id": "c1", "scale": "quick", "replicas": 1, "state": "succeeded", "notes": ["S1 runs with dt_s: auto"],
    "jobs": {"intruder": ["jL"], "mixture": {"M2": "jM"}, "analysis": "jA", "compare": {"M2": "jC"}},
    "result": {
      "fits": {"pressure": {"A": 7.1234, "A_err": 0.45, "B": 0.21, "B_err": 0.06, "n_samples": 4},
               "inertial": {"fitted": false, "reason": "too few samples"}},
      "validity": {"pressure": {"I_lo": 0.0178, "I_hi": 0.1, "tolerance": 0.3}},
      "mixtures": {"M2": {"eps_mean": 0.12, "eps_std": 0.05, "interface_in_band_fraction": 0.5}}}})");
  in.result["jL"] = json::parse(R"({"kind": "dem",
    "scene": {"preset": "L2", "scale": "quick", "seed": 1, "height_m": 0.075},
    "run": {"wall_s": 100, "steps": 1000, "particles": 3000},
    "profiles": {"z_m": [0.01, 0.02, 0.03], "vx_mps": [0.001, 0.01, 0.1],
                 "shear_rate_per_s": [0.5, 2, 8], "pressure_pa": [2500, 2300, 2100],
                 "shear_stress_pa": [600, 600, 600], "solids_fraction": [0.6, 0.6, 0.59],
                 "inertial_number": [0.001, 0.004, null],
                 "shear_fit": {"u0_mps": 1e-5, "u0_err": 2e-6, "lambda_m": 0.0061,
                               "lambda_err": 0.0003, "r_squared": 0.97}},
    "intruder": {"t_s": [0, 1, 2], "z_m": [0.06, 0.0615, 0.063],
                 "checkpoints": [{"z_mid_m": 0.06075, "t_mid_s": 0.5, "w_seg_mps": 0.0015}]}})");
  in.result["jA"] = json::parse(R"({"kind": "analysis", "samples": 2,
    "fits": {"pressure": {"A": 7.1234, "B": 0.21}},
    "validity": {"pressure": {"I_lo": 0.0178, "I_hi": 0.1, "tolerance": 0.3,
                              "bins": [{"I_lo": 0.01, "I_hi": 0.0178, "n": 2, "mean": 0.1, "p10": 0, "p90": 0.2}]}},
    "points": {"size_ratio": [2, 3], "inertial_number": [0.03, 0.05],
               "pressure": {"x": [1e-4, 2e-4], "y": [8e-4, 1.7e-3], "relative_error": [0.1, -0.05]}}})");
  in.result["jM"] = json::parse(R"({"kind": "dem", "scene": {"small_fraction": 0.5},
    "concentration": {"t_s": [0.01, 0.02], "z_m": [0.0015, 0.0045],
                      "phi_small": [[0.5, 0.5], [0.6, 0.4]], "com_small_m": [0.003, 0.0029]}})");
  in.result["jC"] = json::parse(R"({"kind": "compare", "eps": {"mean": 0.12},
    "continuum": {"concentration": {"t_s": [0, 0.01, 0.02], "z_m": [0.0015, 0.0045],
                  "phi_small": [[0.5, 0.5], [0.5, 0.5], [0.55, 0.45]],
                  "com_small_m": [0.003, 0.003, 0.00295]}}})");
  return in;
}

TEST(Report, TablePutsEachValueBesideThePapers) {
  std::ostringstream out;
  write_report(synthetic(), "", out);
  const std::string t = out.str();
  // The fitted pressure law, its error, and the paper's value on the same line.
  EXPECT_NE(t.find("pressure  7.12 +- 0.45       0.21 +- 0.06       | 7.75 +- 0.28"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("too few samples"), std::string::npos);  // why inertial was not fitted
  EXPECT_NE(t.find("0.0178 - 0.1"), std::string::npos);     // the validity range found
  EXPECT_NE(t.find("M2   0.50     0.12 +- 0.05"), std::string::npos) << t;
  EXPECT_NE(t.find("0.081 +- 0.064"), std::string::npos);  // the paper's eps for M2
  EXPECT_NE(t.find("lambda_m  0.0061 +- 0.0003"), std::string::npos) << t;
  EXPECT_NE(t.find("note: S1 runs with dt_s: auto"), std::string::npos);
  EXPECT_NE(t.find("3e+06 particle-steps"), std::string::npos) << t;
}

TEST(Report, MissingSectionsShowDashesInsteadOfFailing) {
  ReportInputs in;
  in.campaign = json::parse(R"({"id": "c2", "state": "running", "jobs": {}})");
  std::ostringstream out;
  const auto ro = write_report(in, "", out);
  EXPECT_NE(out.str().find("pressure  -"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("none found"), std::string::npos);
  EXPECT_TRUE(ro.plots.empty());
}

TEST(Report, FiguresAreDrawnFromTheJobsData) {
  // A quote and a space in the folder's name: gnuplot runs there without a shell.
  const std::string dir = ::testing::TempDir() + "report's plots-" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  std::ostringstream out;
  const auto ro = write_report(synthetic(), dir, out);
  // The data files hold the jobs' numbers: the trajectory in z* = z/h, the checkpoints after.
  std::ifstream traj(dir + "/trajectory_L2_s1.dat");
  double t = 0, zs = 0;
  traj >> t >> zs;
  EXPECT_DOUBLE_EQ(zs, 0.06 / 0.075);
  EXPECT_TRUE(std::filesystem::exists(dir + "/collapse_pressure.dat"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/mixture_M2.dat"));
  // deploy/setup.sh installs gnuplot, so the SVGs are there on any machine set up by it.
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    EXPECT_EQ(ro.plots.size(), 4u) << ro.plot_problem;
    for (const auto& p : ro.plots) EXPECT_GT(std::filesystem::file_size(p), 1000u) << p;
  } else {
    EXPECT_NE(ro.plot_problem.find("gnuplot is not installed"), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

TEST(Report, WithoutGnuplotTheScriptsStayAndTheReportSaysSo) {
  const std::string dir = ::testing::TempDir() + "report-nognuplot-" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  const char* path = std::getenv("PATH");
  const std::string saved = path ? path : "";
  setenv("PATH", dir.c_str(), 1);  // no gnuplot on this PATH
  std::ostringstream out;
  const auto ro = write_report(synthetic(), dir, out);
  setenv("PATH", saved.c_str(), 1);
  EXPECT_TRUE(ro.plots.empty());
  EXPECT_NE(ro.plot_problem.find("gnuplot is not installed"), std::string::npos) << ro.plot_problem;
  EXPECT_TRUE(std::filesystem::exists(dir + "/profiles.gp"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace segscale::cli
