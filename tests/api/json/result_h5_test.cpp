// Round trip of every result type through HDF5: dem (intruder and mixture), continuum,
// analysis and compare summaries are written as documents, read back, and every number of the
// summary comes back at its JSON path with the unit its name carries.
#include "api/json/result_h5.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "api/json/result_json.h"
#include "engine/analysis/compare.h"
#include "server/jobs/continuum_job.h"
#include "server/jobs/dem_job.h"
#include "tests/support/small_cell.h"

namespace segscale::api {
namespace {

using nlohmann::json;

// Equal, with NaN (a number the physics leaves undefined, null in JSON) equal to NaN.
bool same(const json& a, const json& b) {
  const double x = a.is_number() ? a.get<double>() : NAN, y = b.is_number() ? b.get<double>() : NAN;
  return (std::isnan(x) && std::isnan(y)) || x == y;
}

// Every numeric leaf of `summary` (except the scene) must match the document's dataset.
void expect_round_trip(const json& summary, const json* raw, const std::string& name) {
  const std::string path = ::testing::TempDir() + name + ".h5";
  ASSERT_TRUE(storage::write_document(path, summary_document(summary, raw)).is_ok());
  auto doc = storage::read_document(path);
  ASSERT_TRUE(doc.is_ok());
  const json back = document_json(doc.value());
  EXPECT_EQ(back["attributes"]["summary_json"], summary.dump());
  int checked = 0;
  std::function<void(const json&, const std::string&)> walk = [&](const json& j,
                                                                  const std::string& p) {
    if (j.is_object()) {
      for (const auto& [k, v] : j.items()) {
        if (p.empty() && k == "scene") continue;
        walk(v, p + "/" + k);
      }
    } else if (j.is_number()) {
      ASSERT_TRUE(back.contains(p)) << name << ": " << p;
      EXPECT_TRUE(same(back[p][0], j)) << p;
      ++checked;
    } else if (j.is_array() && !j.empty() && (j[0].is_number() || j[0].is_null())) {
      ASSERT_TRUE(back.contains(p)) << name << ": " << p;
      ASSERT_EQ(back[p].size(), j.size()) << p;
      for (std::size_t i = 0; i < j.size(); ++i) {
        EXPECT_TRUE(same(back[p][i], j[i])) << p << "[" << i << "]";
      }
      ++checked;
    } else if (j.is_array() && !j.empty() && j[0].is_array()) {
      ASSERT_TRUE(back.contains(p)) << name << ": " << p;  // [time][bin] fields as 2D datasets
      ASSERT_EQ(back[p].size(), j.size()) << p;
      for (std::size_t r = 0; r < j.size(); ++r) {
        for (std::size_t c = 0; c < j[r].size(); ++c)
          EXPECT_TRUE(same(back[p][r][c], j[r][c])) << p;
      }
      ++checked;
    }
  };
  walk(summary, "");
  EXPECT_GE(checked, 3) << name;
  if (const auto* pressure = doc.value().find("/profiles/pressure_pa")) {
    EXPECT_EQ(pressure->units, "Pa");
  }
}

TEST(ResultH5, EveryResultTypeRoundTrips) {
  auto intruder = server::run_dem_job(testing::small_cell("L2"), 1, nullptr, {});
  ASSERT_TRUE(intruder.is_ok());
  const json raw = dem_raw_json(intruder.value().raw);
  expect_round_trip(dem_summary_json(intruder.value()), &raw, "dem_intruder");

  auto mixture = server::run_dem_job(testing::small_cell("M2"), 1, nullptr, {});
  ASSERT_TRUE(mixture.is_ok());
  expect_round_trip(dem_summary_json(mixture.value()), nullptr, "dem_mixture");

  ContinuumScene c;
  c.phibar_s = 0.5;
  c.output_times_s = {0, 5, 10};
  auto cont = server::run_continuum_job(c, nullptr, {});
  ASSERT_TRUE(cont.is_ok());
  expect_round_trip(continuum_summary_json(cont.value()), nullptr, "continuum");

  analysis::IntruderRun a, b;
  a.size_ratio = 2.0;
  b.size_ratio = 3.0;
  for (int i = 0; i < 20; ++i) {
    const double I = 0.01 * (1 + i);
    a.checkpoints.push_back({0.05, 1, 0.01 * I * 20, 10, 2000, 700, I, 1.5e-3});
    b.checkpoints.push_back({0.05, 1, 0.012 * I * 20, 10, 2000, 700, I, 1.5e-3});
  }
  expect_round_trip(study_json(analysis::analyse_study({a, b}, {})), nullptr, "analysis");

  const auto field = cont.value().field;
  const auto cmp = analysis::compare(field, field, {0, 0.1}, {0.02, 0.02}, 0.01, 0.1, 1e-6);
  expect_round_trip({{"kind", "compare"},
                     {"eps", {{"eps", cmp.eps}, {"mean", cmp.eps_mean}}},
                     {"interface_dem_m", cmp.interface_dem_m},
                     {"delta_phi", cmp.delta_phi}},
                    nullptr, "compare");
}

TEST(ResultH5, UnitsFollowTheNames) {
  EXPECT_EQ(unit_of("/profiles/pressure_pa"), "Pa");
  EXPECT_EQ(unit_of("/profiles/shear_rate_per_s_std"), "1/s");
  EXPECT_EQ(unit_of("vx_mps"), "m/s");
  EXPECT_EQ(unit_of("/raw/volume_small_m3"), "m^3");
  EXPECT_EQ(unit_of("/profiles/inertial_number"), "1");
  EXPECT_EQ(unit_of("/intruder/t_s"), "s");
}

}  // namespace
}  // namespace segscale::api
