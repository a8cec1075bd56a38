// HDF5 documents: round trip of attributes, units, descriptions, 1D and 2D (chunked and
// compressed) datasets; CSV export; and a writer killed with SIGKILL in the middle of writing
// leaves the previous file readable and the catalogue consistent.
#include "storage/h5_document.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "storage/catalog.h"

namespace segscale::storage {
namespace {

Document sample_doc(double scale, std::size_t n = 1000) {
  Document d;
  d.attributes["scene_json"] = "{\"kind\":\"dem\"}";
  d.attributes["software_version"] = "segscale 0.1.0";
  std::vector<double> z(n), p(n);
  for (std::size_t i = 0; i < n; ++i) z[i] = i * 1e-3, p[i] = scale * (1600 + i);
  d.add("/profiles/z_m", z, "m", "bin centre height");
  d.add("/profiles/pressure_pa", p, "Pa", "pressure on the bin-centre plane");
  d.add_2d("/concentration/phi_small", {{0.1, 0.2, 0.3}, {0.4, NAN, 0.6}}, "1", "small fraction");
  return d;
}

TEST(H5Document, RoundTrip) {
  const std::string path = ::testing::TempDir() + "doc.h5";
  ASSERT_TRUE(write_document(path, sample_doc(1.0)).is_ok());
  const auto r = read_document(path);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto& d = r.value();
  EXPECT_EQ(d.attributes.at("software_version"), "segscale 0.1.0");
  EXPECT_EQ(d.attributes.at("scene_json"), "{\"kind\":\"dem\"}");
  const auto* p = d.find("/profiles/pressure_pa");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->units, "Pa");
  EXPECT_EQ(p->description, "pressure on the bin-centre plane");
  EXPECT_EQ(p->data, sample_doc(1.0).find("/profiles/pressure_pa")->data);
  const auto* phi = d.find("/concentration/phi_small");
  ASSERT_NE(phi, nullptr);
  EXPECT_EQ(phi->shape, (std::vector<std::size_t>{2, 3}));
  EXPECT_TRUE(std::isnan(phi->data[4]));
  EXPECT_DOUBLE_EQ(phi->data[5], 0.6);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp-" + std::to_string(::getpid())));
}

TEST(H5Document, CsvExport) {
  std::ostringstream csv;
  ASSERT_TRUE(export_csv(sample_doc(1.0, 3), "/profiles", csv).is_ok());
  EXPECT_EQ(csv.str(), "z_m [m],pressure_pa [Pa]\n0,1600\n0.001,1601\n0.002,1602\n");
  std::ostringstream longform;
  ASSERT_TRUE(export_csv(sample_doc(1.0, 3), "/concentration", longform).is_ok());
  EXPECT_NE(longform.str().find("row,col,phi_small\n0,0,0.10000000000000001"), std::string::npos);
  std::ostringstream none;
  EXPECT_FALSE(export_csv(sample_doc(1.0), "/nothing", none).is_ok());
}

TEST(H5Document, SigkillDuringWritesLeavesAReadableFileAndAConsistentCatalogue) {
  const std::string dir = ::testing::TempDir() + "kill9/";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string file = dir + "result.h5", db = dir + "catalog.sqlite";
  ASSERT_TRUE(write_document(file, sample_doc(0.0, 200000)).is_ok());
  { ASSERT_TRUE(Catalog::open(db).is_ok()); }
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The writer: new versions of a large file, each followed by a catalogue transaction that
    // indexes it, as the daemon does; it never stops on its own.
    auto c = Catalog::open(db).value();
    for (int i = 1;; ++i) {
      if (!write_document(file, sample_doc(double(i), 200000)).is_ok()) _exit(3);
      const std::string id = "job" + std::to_string(i);
      auto st = c.transaction([&] {
        JobRecord j;
        j.id = id, j.kind = "dem", j.scene_json = "{}", j.scene_hash = id;
        if (auto s = c.insert_job(j); !s.is_ok()) return s;
        return c.add_result_file(id, "h5", file);
      });
      if (!st.is_ok()) _exit(4);
      if (i == 2) std::ofstream(dir + "two-written") << i;
    }
  }
  // Let it write a few versions (however slow the machine or the sanitizer build: a fixed
  // sleep was too short under ASan on a loaded CI machine), then kill it mid-write.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!std::filesystem::exists(dir + "two-written") &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the writer exited on its own with " << WEXITSTATUS(status);
  // The file is a complete version: every value of the pressure column has the same scale.
  const auto r = read_document(file);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto& p = r.value().find("/profiles/pressure_pa")->data;
  const double scale = p[0] / 1600;
  for (std::size_t i = 0; i < p.size(); i += 9973) EXPECT_DOUBLE_EQ(p[i], scale * (1600 + i));
  // The catalogue opens, passes SQLite's integrity check, and every indexed job is whole.
  auto c = Catalog::open(db).value();
  ASSERT_TRUE(c.exec("PRAGMA integrity_check").is_ok());
  const auto jobs = c.list_jobs("", 100000, "");
  EXPECT_GE(jobs.size(), 1u);
  for (const auto& j : jobs) EXPECT_TRUE(c.result_file(j.id, "h5").has_value()) << j.id;
}

}  // namespace
}  // namespace segscale::storage
