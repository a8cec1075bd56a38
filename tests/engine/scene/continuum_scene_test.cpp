// Validation of continuum scenes: paper defaults pass, each bad field is named.
#include "engine/scene/continuum_scene.h"

#include <gtest/gtest.h>

namespace segscale {
namespace {

TEST(ContinuumSceneValidate, PaperDefaultsAreValid) {
  ContinuumScene s;
  EXPECT_TRUE(validate(s).empty());
  EXPECT_EQ(s.effective_output_times().size(), 21u);
  EXPECT_EQ(s.effective_output_times().back(), s.t_end_s);
}

TEST(ContinuumSceneValidate, RejectsBadFieldsByName) {
  auto expect_field = [](ContinuumScene s, const char* field) {
    const auto p = validate(s);
    ASSERT_FALSE(p.empty()) << field;
    EXPECT_EQ(p[0].field, field);
  };
  ContinuumScene s;
  s.phibar_s = 1.0;
  expect_field(s, "phibar_s");
  s = {};
  s.cells = 2;
  expect_field(s, "cells");
  s = {};
  s.shear_lambda_m = 0;
  expect_field(s, "shear_lambda_m");
  s = {};
  s.output_times_s = {0, 5, 3};
  expect_field(s, "output_times_s[2]");
  s = {};
  s.output_times_s = {0, 20};
  expect_field(s, "output_times_s[1]");
  s = {};
  s.rtol = 0;
  expect_field(s, "rtol");
}

}  // namespace
}  // namespace segscale
