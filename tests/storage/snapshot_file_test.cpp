// Snapshots on disk: a run stopped halfway, written out, read back into a fresh shear cell and
// continued ends bit for bit where the uninterrupted run ends; damaged or foreign snapshots
// are refused.
#include "storage/snapshot_file.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/support/small_cell.h"

namespace segscale::storage {
namespace {

TEST(SnapshotFile, ResumeFromDiskIsBitForBit) {
  const auto s = testing::small_cell("L2");
  const std::string path = ::testing::TempDir() + "snap.bin";
  dem::ShearCell a(s, 1);
  ASSERT_TRUE(a.prepare(nullptr, {}).is_ok());
  ASSERT_TRUE(a.shear(nullptr, {}, 700).is_ok());
  ASSERT_TRUE(write_snapshot(path, a.snapshot(), "hash-1").is_ok());
  ASSERT_TRUE(a.shear(nullptr, {}).is_ok());

  auto state = read_snapshot(path, "hash-1");
  ASSERT_TRUE(state.is_ok()) << state.status().message();
  dem::ShearCell b(s, 1);
  b.restore(state.value());
  ASSERT_TRUE(b.shear(nullptr, {}).is_ok());
  EXPECT_EQ(a.system().particles().z, b.system().particles().z);
  EXPECT_EQ(a.system().particles().wy, b.system().particles().wy);
  EXPECT_EQ(a.outputs().intruder.back().z_m, b.outputs().intruder.back().z_m);
  ASSERT_EQ(a.outputs().samples.size(), b.outputs().samples.size());
  EXPECT_EQ(a.outputs().samples.back().plane_fz_n, b.outputs().samples.back().plane_fz_n);
}

TEST(SnapshotFile, RefusesForeignAndDamagedSnapshots) {
  const auto s = testing::small_cell("M2");
  const std::string path = ::testing::TempDir() + "snap2.bin";
  dem::ShearCell a(s, 1);
  ASSERT_TRUE(write_snapshot(path, a.snapshot(), "scene-A").is_ok());
  EXPECT_FALSE(read_snapshot(path, "scene-B").is_ok());
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(100);
    f.put('\x7f');  // flip a byte in the payload
  }
  const auto r = read_snapshot(path, "scene-A");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("damaged"), std::string::npos);
  EXPECT_EQ(read_snapshot(path + ".none", "scene-A").status().code(), Code::kNotFound);
}

TEST(SnapshotFile, AnOlderFormatIsNamedNotCalledForeign) {
  const auto s = testing::small_cell("M2");
  const std::string path = ::testing::TempDir() + "snap3.bin";
  dem::ShearCell a(s, 1);
  ASSERT_TRUE(write_snapshot(path, a.snapshot(), "scene-A").is_ok());
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(6);
    f.write("01", 2);  // the layout before the rebuild test's drifts joined the state
  }
  const auto r = read_snapshot(path, "scene-A");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("has format 01"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace segscale::storage
