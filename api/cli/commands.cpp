#include "api/cli/commands.h"

#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include <chrono>
#include <filesystem>
#include <iomanip>

#include "api/json/scene_json.h"
#include "engine/dem/shear_cell.h"
#include "engine/scene/presets.h"
#include "engine/scene/stability.h"

namespace segscale::cli {
namespace {

using nlohmann::json;

struct SceneArgs {
  std::string file;
  std::string preset;
  std::string scale = "quick";
  std::int64_t seed = -1;
};

void add_scene_options(CLI::App* cmd, SceneArgs& a) {
  cmd->add_option("scene", a.file, "scene JSON file (or use --preset)");
  cmd->add_option("--preset", a.preset, "a preset name: S1..S5, L1..L5, M1..M3");
  cmd->add_option("--scale", a.scale, "paper or quick (default quick)");
  cmd->add_option("--seed", a.seed, "random seed (non-negative integer)");
}

void print_problems(const Status& st, std::ostream& err) {
  err << "segscale: invalid scene\n";
  for (const auto& p : st.problems()) err << "  " << p.message << "\n";
  if (st.problems().empty()) err << "  " << st.message() << "\n";
}

// Builds the scene JSON from a file or a preset and parses it; prints problems and returns
// nullopt when the input is invalid.
std::optional<api::Scene> load_scene(const SceneArgs& a, std::ostream& err) {
  json j;
  if (!a.file.empty() && !a.preset.empty()) {
    err << "segscale: give either a scene file or --preset, not both\n";
    return std::nullopt;
  }
  if (!a.file.empty()) {
    std::ifstream in(a.file);
    if (!in) {
      err << "segscale: cannot read scene file '" << a.file << "'\n";
      return std::nullopt;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    try {
      j = json::parse(ss.str());
    } catch (const json::parse_error& e) {
      err << "segscale: " << a.file << " is not valid JSON: " << e.what() << "\n";
      return std::nullopt;
    }
  } else if (!a.preset.empty()) {
    j = {{"kind", "dem"}, {"preset", a.preset}, {"scale", a.scale}};
  } else {
    err << "segscale: a scene file or --preset NAME is required\n";
    return std::nullopt;
  }
  if (a.seed >= 0) {
    if (j.is_object() && j.value("kind", "") == "dem") j["seed"] = a.seed;
  } else if (a.seed != -1) {
    err << "segscale: --seed = " << a.seed << " must be a non-negative integer\n";
    return std::nullopt;
  }
  auto r = api::parse_scene(j);
  if (!r.is_ok()) {
    print_problems(r.status(), err);
    return std::nullopt;
  }
  return r.value();
}

int cmd_check(const SceneArgs& a, std::ostream& out, std::ostream& err) {
  auto scene = load_scene(a, err);
  if (!scene) return kExitInvalid;
  if (const auto* dem = std::get_if<DemScene>(&*scene)) {
    const auto report = analyse_stability(*dem);
    json j = api::to_json(report);
    j["particles_estimated"] = dem->estimated_particle_count();
    j["scene"] = api::to_json(*dem);
    out << j.dump(2) << "\n";
    if (!report.runnable) {
      err << "segscale: the scene cannot be integrated stably:\n";
      for (const auto& p : report.problems) err << "  " << p << "\n";
      err << "  recommended: \"dt_s\": " << report.dt_recommended_s << " (or \"dt_s\": \"auto\")\n";
      return kExitUnstable;
    }
    return kExitOk;
  }
  const auto& cont = std::get<ContinuumScene>(*scene);
  out << json{{"runnable", true}, {"kind", "continuum"}, {"scene", api::to_json(cont)}}.dump(2)
      << "\n";
  return kExitOk;
}

struct RunArgs {
  SceneArgs scene;
  std::string out_dir = "segscale-run";
  int threads = 1;
};

json raw_outputs_json(const dem::ShearCell& cell) {
  const auto& o = cell.outputs();
  json samples = json::array();
  for (const auto& s : o.samples) {
    json j = {{"t_s", s.t_s},         {"lid_z_m", s.lid_z_m},       {"count", s.count},
              {"sum_vx", s.sum_vx},   {"volume_m3", s.volume_m3},   {"plane_fx_n", s.plane_fx_n},
              {"plane_fz_n", s.plane_fz_n}};
    if (!s.volume_small_m3.empty()) j["volume_small_m3"] = s.volume_small_m3;
    samples.push_back(std::move(j));
  }
  json j = {{"bin_width_m", o.bin_width_m}, {"bins", o.bins}, {"area_m2", o.area_m2},
            {"samples", samples}};
  if (!o.intruder.empty()) {
    json t = json::array(), z = json::array(), x = json::array(), y = json::array();
    for (const auto& p : o.intruder) t.push_back(p.t_s), x.push_back(p.x_m), y.push_back(p.y_m), z.push_back(p.z_m);
    j["intruder"] = {{"t_s", t}, {"x_m", x}, {"y_m", y}, {"z_m", z}};
  }
  return j;
}

int cmd_run(const RunArgs& a, std::ostream& out, std::ostream& err) {
  auto scene = load_scene(a.scene, err);
  if (!scene) return kExitInvalid;
  if (a.threads < 1 || a.threads > 256) {
    err << "segscale: --threads = " << a.threads << " must be in [1, 256]\n";
    return kExitInvalid;
  }
  const auto* dem = std::get_if<DemScene>(&*scene);
  if (!dem) {
    err << "segscale: running continuum scenes arrives with the continuum solver (issue 5)\n";
    return kExitInvalid;
  }
  const auto report = analyse_stability(*dem);
  if (!report.runnable) {
    err << "segscale: the scene cannot be integrated stably:\n";
    for (const auto& p : report.problems) err << "  " << p << "\n";
    err << "  recommended: \"dt_s\": " << report.dt_recommended_s << " (or \"dt_s\": \"auto\")\n";
    return kExitUnstable;
  }
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) {
    err << "segscale: cannot create output folder '" << a.out_dir << "': " << ec.message() << "\n";
    return kExitInvalid;
  }
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  auto last_print = t0;
  const ProgressSink progress = [&](const ProgressEvent& e) {
    const auto now = clock::now();
    if (now - last_print < std::chrono::seconds(2)) return;
    last_print = now;
    const double el = std::chrono::duration<double>(now - t0).count();
    err << "  " << e.phase << " " << std::fixed << std::setprecision(1) << 100 * e.fraction
        << " %, " << el << " s elapsed, eta " << (e.fraction > 0 ? el * (1 - e.fraction) / e.fraction : 0.0)
        << " s\n" << std::defaultfloat;
  };
  dem::ShearCell cell(*dem, a.threads);
  err << "segscale: " << cell.particle_count() << " particles, dt = " << cell.scene().dt_s
      << " s, " << cell.shear_steps() << " shear steps\n";
  if (auto st = cell.prepare(nullptr, progress); !st.is_ok()) {
    err << "segscale: run failed: " << st.message() << "\n";
    return kExitRunFailed;
  }
  const auto t1 = clock::now();
  if (auto st = cell.shear(nullptr, progress); !st.is_ok()) {
    err << "segscale: run failed: " << st.message() << "\n";
    return kExitRunFailed;
  }
  const auto t2 = clock::now();
  const double prep_s = std::chrono::duration<double>(t1 - t0).count();
  const double shear_s = std::chrono::duration<double>(t2 - t1).count();
  const double psteps = double(cell.particle_count()) * double(cell.shear_steps());
  json summary = {
      {"kind", "dem"},
      {"scene", api::to_json(*dem)},
      {"run",
       {{"wall_s", prep_s + shear_s},
        {"prepare_wall_s", prep_s},
        {"shear_wall_s", shear_s},
        {"threads", a.threads},
        {"steps", cell.shear_steps()},
        {"particles", cell.particle_count()},
        {"particle_steps_per_s", psteps / shear_s},
        {"dt_s", cell.scene().dt_s},
        {"settle_s", cell.outputs().settle_s},
        {"settle_mean_speed_mps", cell.outputs().settle_mean_speed_mps},
        {"neighbor_rebuilds", cell.outputs().rebuilds}}},
      {"stability", api::to_json(report)},
  };
  std::ofstream(a.out_dir + "/raw.json") << raw_outputs_json(cell).dump() << "\n";
  std::ofstream(a.out_dir + "/summary.json") << summary.dump(2) << "\n";
  out << summary.dump(2) << "\n";
  return kExitOk;
}

int cmd_presets(std::ostream& out) {
  for (const auto& p : dem_presets()) out << p.name << "\t" << p.description << "\n";
  out << "\nscales:\n";
  for (const auto& s : dem_scales()) out << "  " << s.name << "\t" << s.description << "\n";
  return kExitOk;
}

}  // namespace

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"segscale: shear-driven particle-size segregation, DEM and continuum"};
  app.require_subcommand(1);
  SceneArgs check_args;
  auto* check = app.add_subcommand("check", "validate a scene and print its stability report");
  add_scene_options(check, check_args);
  auto* presets = app.add_subcommand("presets", "list preset names and scales");
  RunArgs run_args;
  auto* runc = app.add_subcommand("run", "run one job in-process and write DIR/summary.json");
  add_scene_options(runc, run_args.scene);
  runc->add_option("--out", run_args.out_dir, "output folder (default segscale-run)");
  runc->add_option("--threads", run_args.threads, "OpenMP threads (default 1)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    out << app.help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp& e) {
    out << app.help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    err << "segscale: " << e.what() << "\n"
        << "run 'segscale --help' for usage\n";
    return kExitInvalid;
  }
  try {
    if (*check) return cmd_check(check_args, out, err);
    if (*presets) return cmd_presets(out);
    if (*runc) return cmd_run(run_args, out, err);
  } catch (const std::exception& e) {
    err << "segscale: internal error: " << e.what() << "\n";
    return kExitRunFailed;
  }
  return kExitInvalid;
}

}  // namespace segscale::cli
