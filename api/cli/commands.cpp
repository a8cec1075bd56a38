#include "api/cli/commands.h"

#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include <chrono>
#include <filesystem>
#include <iomanip>

#include <httplib.h>
#include <unistd.h>

#include <map>
#include <set>
#include <thread>

#include "api/cli/report.h"
#include "api/http/http_server.h"

#include "api/json/result_h5.h"
#include "api/json/result_json.h"
#include "api/json/scene_json.h"
#include "engine/analysis/compare.h"
#include "engine/scene/presets.h"
#include "engine/scene/stability.h"
#include "server/jobs/dem_job.h"
#include "storage/catalog.h"
#include "storage/h5_document.h"
#include "storage/snapshot_file.h"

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
  const json canonical = api::to_json(*scene);
  out << json{{"runnable", true}, {"kind", canonical["kind"]}, {"scene", canonical}}.dump(2)
      << "\n";
  return kExitOk;
}

struct RunArgs {
  SceneArgs scene;
  std::string out_dir = "segscale-run";
  int threads = 1;
  bool resume = false;
};

// Writes DIR/summary.json and DIR/result.h5 (the same content, self-described).
int write_outputs(const std::string& dir, const json& summary, const json* raw, std::ostream& err) {
  std::ofstream(dir + "/summary.json") << summary.dump(2) << "\n";
  if (raw) std::ofstream(dir + "/raw.json") << raw->dump() << "\n";
  if (auto st = storage::write_document(dir + "/result.h5", api::summary_document(summary, raw));
      !st.is_ok()) {
    err << "segscale: " << st.message() << "\n";
    return kExitRunFailed;
  }
  return kExitOk;
}

int cmd_analyse(const api::AnalysisRequest& req, std::ostream& out, std::ostream& err);
int cmd_compare(const api::CompareRequest& a, std::ostream& out, std::ostream& err);

}  // namespace

int execute_scene(const api::Scene& scene_v, const ExecEnv& a, std::ostream& out,
                  std::ostream& err) {
  const std::optional<api::Scene> scene = scene_v;
  const auto* dem = std::get_if<DemScene>(&*scene);
  std::error_code mk;
  std::filesystem::create_directories(a.out_dir, mk);
  if (mk) {
    err << "segscale: cannot create output folder '" << a.out_dir << "': " << mk.message() << "\n";
    return kExitInvalid;
  }
  // An analysis or a comparison prints its JSON, which is also the job's summary.
  auto print_and_keep = [&](int rc, const std::ostringstream& text) {
    if (rc == kExitOk) {
      if (int w = write_outputs(a.out_dir, json::parse(text.str()), nullptr, err); w != kExitOk)
        return w;
    }
    out << text.str();
    return rc;
  };
  if (const auto* given = std::get_if<api::AnalysisRequest>(&*scene)) {
    auto req = std::make_unique<api::AnalysisRequest>(*given);
    for (auto& j : req->jobs) j = a.resolve ? a.resolve(j) : j;
    std::ostringstream text;
    return print_and_keep(cmd_analyse(*req, text, err), text);
  }
  if (const auto* given = std::get_if<api::CompareRequest>(&*scene)) {
    auto req = std::make_unique<api::CompareRequest>(*given);
    if (a.resolve) {
      req->dem_job = a.resolve(req->dem_job);
      if (!req->analysis_job.empty()) req->analysis_job = a.resolve(req->analysis_job);
    }
    std::ostringstream text;
    return print_and_keep(cmd_compare(*req, text, err), text);
  }
  if (!dem) {
    auto r = server::run_continuum_job(std::get<ContinuumScene>(*scene), a.cancel, a.progress);
    if (!r.is_ok()) {
      err << "segscale: run failed: " << r.status().message() << "\n";
      return r.status().code() == Code::kInvalidArgument ? kExitInvalid : kExitRunFailed;
    }
    const json summary = api::continuum_summary_json(r.value());
    if (int rc = write_outputs(a.out_dir, summary, nullptr, err); rc != kExitOk) return rc;
    out << summary.dump(2) << "\n";
    return kExitOk;
  }
  const auto report = analyse_stability(*dem);
  if (!report.runnable) {
    err << "segscale: the scene cannot be integrated stably:\n";
    for (const auto& p : report.problems) err << "  " << p << "\n";
    err << "  recommended: \"dt_s\": " << report.dt_recommended_s << " (or \"dt_s\": \"auto\")\n";
    return kExitUnstable;
  }
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  auto last_print = t0;
  const ProgressSink progress = a.progress ? a.progress : [&](const ProgressEvent& e) {
    const auto now = clock::now();
    if (now - last_print < std::chrono::seconds(2)) return;
    last_print = now;
    const double el = std::chrono::duration<double>(now - t0).count();
    err << "  " << e.phase << " " << std::fixed << std::setprecision(1) << 100 * e.fraction
        << " %, " << el << " s elapsed, eta "
        << (e.fraction > 0 ? el * (1 - e.fraction) / e.fraction : 0.0) << " s\n"
        << std::defaultfloat;
  };
  // Crash safety: a snapshot every 5 % of the shear; --resume continues from it. The tag ties a
  // snapshot to the exact scene (which decides the trajectory's bits; the thread count does
  // not, so a run may resume on another).
  const std::string snap_path = a.out_dir + "/snapshot.bin";
  const std::string tag = storage::sha256_hex(api::to_json(*dem).dump());
  server::DemJobOptions opts;
  const long long steps = std::llround(dem->duration_s / with_resolved_dt(*dem).dt_s);
  opts.snapshot_every_steps = std::max(1000LL, steps / 20);
  opts.save_snapshot = [&](const dem::ShearCellState& st) {
    return storage::write_snapshot(snap_path, st, tag);
  };
  std::optional<dem::ShearCellState> resumed;
  if (a.resume) {
    auto st = storage::read_snapshot(snap_path, tag);
    if (st.is_ok()) {
      resumed = std::move(st).value();
      opts.resume = &*resumed;
      err << "segscale: resuming from " << snap_path << " at shear step " << resumed->phase_step
          << "\n";
    } else if (st.status().code() != Code::kNotFound) {
      err << "segscale: cannot resume: " << st.status().message() << "\n";
      return kExitInvalid;
    }
  }
  auto result = server::run_dem_job(*dem, a.threads, a.cancel, progress, opts);
  if (!result.is_ok()) {
    if (result.status().code() == Code::kCancelled) {
      err << "segscale: " << result.status().message() << "\n";
      return kExitJobFailed;
    }
    err << "segscale: run failed: " << result.status().message() << "\n";
    return result.status().code() == Code::kUnstable ? kExitUnstable : kExitRunFailed;
  }
  const json summary = api::dem_summary_json(result.value());
  const json raw = api::dem_raw_json(result.value().raw);
  if (int rc = write_outputs(a.out_dir, summary, &raw, err); rc != kExitOk) return rc;
  std::filesystem::remove(snap_path);
  out << summary.dump(2) << "\n";
  return kExitOk;
}

namespace {

int cmd_run(const RunArgs& a, std::ostream& out, std::ostream& err) {
  auto scene = load_scene(a.scene, err);
  if (!scene) return kExitInvalid;
  if (a.threads < 1 || a.threads > 256) {
    err << "segscale: --threads = " << a.threads << " must be in [1, 256]\n";
    return kExitInvalid;
  }
  ExecEnv env;
  env.out_dir = a.out_dir;
  env.threads = a.threads;
  env.resume = a.resume;
  return execute_scene(*scene, env, out, err);
}

int cmd_analyse(const api::AnalysisRequest& req, std::ostream& out, std::ostream& err) {
  std::vector<analysis::IntruderRun> runs;
  for (const auto& d : req.jobs) {
    std::ifstream in(d + "/summary.json");
    if (!in) {
      err << "segscale: no summary.json in '" << d << "'\n";
      return kExitInvalid;
    }
    json j;
    try {
      j = json::parse(in);
    } catch (const json::parse_error& e) {
      err << "segscale: " << d << "/summary.json is not valid JSON: " << e.what() << "\n";
      return kExitInvalid;
    }
    analysis::IntruderRun r;
    if (!api::intruder_run_from_summary(j, r)) {
      err << "segscale: '" << d << "' is not an intruder run (no intruder checkpoints)\n";
      return kExitInvalid;
    }
    runs.push_back(std::move(r));
  }
  analysis::ValidityOptions opt;
  opt.tolerance = req.tolerance;
  opt.min_samples = req.min_samples;
  json result = api::study_json(analysis::analyse_study(runs, opt));
  result["jobs"] = req.jobs;
  // The background flow over all the runs: the ensemble average of their time averages.
  std::vector<analysis::Profile> profiles;
  for (const auto& d : req.jobs) {
    std::ifstream in(d + "/summary.json");
    profiles.push_back(api::profile_from_summary(json::parse(in)));
  }
  result["profiles"] = api::profile_json(analysis::ensemble_average(profiles));
  out << result.dump(2) << "\n";
  return kExitOk;
}

std::optional<json> read_json_file(const std::string& path, std::ostream& err) {
  std::ifstream in(path);
  if (!in) {
    err << "segscale: cannot read '" << path << "'\n";
    return std::nullopt;
  }
  try {
    return json::parse(in);
  } catch (const json::parse_error& e) {
    err << "segscale: '" << path << "' is not valid JSON: " << e.what() << "\n";
    return std::nullopt;
  }
}

analysis::ConcentrationField field_from_json(const json& c) {
  analysis::ConcentrationField f;
  auto nums = [](const json& a) {
    std::vector<double> v;
    for (const auto& x : a) v.push_back(x.is_number() ? x.get<double>() : NAN);
    return v;
  };
  f.t_s = nums(c["t_s"]);
  f.z_m = nums(c["z_m"]);
  for (const auto& row : c["phi_small"]) f.phi_small.push_back(nums(row));
  analysis::add_diagnostics(f);
  return f;
}

int cmd_compare(const api::CompareRequest& a, std::ostream& out, std::ostream& err) {
  auto dem = read_json_file(a.dem_job + "/summary.json", err);
  if (!dem) return kExitInvalid;
  if (!dem->contains("concentration") || !dem->contains("scene")) {
    err << "segscale: '" << a.dem_job << "' is not a dem mixture run (no concentration section)\n";
    return kExitInvalid;
  }
  double A1 = a.A1, B1 = a.B1;
  std::string law_source = "given (or the paper's fit)";
  if (!a.analysis_job.empty()) {
    // An analysis job's folder holds its summary.json (segscale run on an analysis scene).
    auto an = read_json_file(a.analysis_job + "/summary.json", err);
    if (!an) return kExitInvalid;
    const json f =
        an->contains("fits") ? (*an)["fits"].value("pressure", json::object()) : json::object();
    if (f.contains("A")) {
      A1 = f["A"].get<double>(), B1 = f["B"].get<double>();
      law_source = a.analysis_job;
    } else {
      // An analysis without a pressure-law fit (too few checkpoints) leaves the paper's law in
      // place, and the result says so.
      law_source = "the paper's fit: " + a.analysis_job + " has no pressure-law fit (" +
                   f.value("reason", std::string("no fits section")) + ")";
    }
  }
  const auto& sc = (*dem)["scene"];
  const auto dem_field = field_from_json((*dem)["concentration"]);
  json cj = {{"kind", "continuum"},
             {"phibar_s", sc["small_fraction"]},
             {"small_diameter_m", sc["small_diameter_m"]},
             {"large_diameter_m", sc["large_diameter_m"]},
             {"height_m", dem_field.z_m.back() + 0.5 * (dem_field.z_m[1] - dem_field.z_m[0])},
             {"A1", A1},
             {"B1", B1},
             {"p0_pa", sc["p0_pa"]},
             {"density_kgm3", sc["density_kgm3"]},
             {"gravity_mps2", sc["gravity_mps2"]},
             {"t_end_s", dem_field.t_s.back()},
             {"output_times_s", dem_field.t_s}};
  if (a.shear == "dem") {
    const auto& p = (*dem)["profiles"];
    if (!p.contains("shear_fit")) {
      err << "segscale: the dem run has no shear-profile fit; use --shear paper\n";
      return kExitInvalid;
    }
    cj["shear_u0_mps"] = p["shear_fit"]["u0_mps"];
    cj["shear_lambda_m"] = p["shear_fit"]["lambda_m"];
  }
  // The DEM's first sample is taken one sampling interval into the shear; the continuum
  // model starts well mixed at t = 0, so both are compared from that first sample on.
  auto t = cj["output_times_s"];
  if (!t.empty() && t[0].get<double>() > 0) {
    json shifted = json::array();
    shifted.push_back(0.0);
    for (const auto& x : t) shifted.push_back(x);
    cj["output_times_s"] = shifted;
  }
  auto parsed = api::parse_scene(cj);
  if (!parsed.is_ok()) {
    print_problems(parsed.status(), err);
    return kExitInvalid;
  }
  auto cm = server::run_continuum_job(std::get<ContinuumScene>(parsed.value()), nullptr, {});
  if (!cm.is_ok()) {
    err << "segscale: continuum run failed: " << cm.status().message() << "\n";
    return kExitRunFailed;
  }
  auto cm_field = cm.value().field;
  if (cm_field.t_s.size() == dem_field.t_s.size() + 1) {  // drop the t = 0 we added
    cm_field.t_s.erase(cm_field.t_s.begin());
    cm_field.phi_small.erase(cm_field.phi_small.begin());
    analysis::add_diagnostics(cm_field);
  }
  std::vector<double> pz, pI;
  for (const auto& v : (*dem)["profiles"]["z_m"]) pz.push_back(v.get<double>());
  for (const auto& v : (*dem)["profiles"]["inertial_number"])
    pI.push_back(v.is_number() ? v.get<double>() : NAN);
  const auto c = analysis::compare(dem_field, cm_field, pz, pI, a.I_lo, a.I_hi, 1e-5);
  json j = {{"kind", "compare"},
            {"dem_job", a.dem_job},
            {"law", {{"A1", A1}, {"B1", B1}, {"source", law_source}}},
            {"shear_profile", a.shear},
            {"eps", {{"t_s", c.t_s}, {"eps", c.eps}, {"mean", c.eps_mean}, {"std", c.eps_std}}},
            {"delta_phi",
             {{"t_s", dem_field.t_s}, {"z_m", dem_field.z_m}, {"cm_minus_dem", c.delta_phi}}},
            {"interface_dem_m", c.interface_dem_m},
            {"interface_cm_m", c.interface_cm_m},
            {"interface_in_band_fraction", c.interface_in_band_fraction},
            {"band", {{"I_lo", a.I_lo}, {"I_hi", a.I_hi}}},
            {"continuum", api::continuum_summary_json(cm.value())}};
  out << j.dump(2) << "\n";
  return kExitOk;
}

int cmd_export(const std::string& file, const std::string& section, const std::string& out_file,
               std::ostream& out, std::ostream& err) {
  auto doc = storage::read_document(file);
  if (!doc.is_ok()) {
    err << "segscale: " << doc.status().message() << "\n";
    return kExitInvalid;
  }
  std::ostringstream csv;
  if (auto st = storage::export_csv(doc.value(), section, csv); !st.is_ok()) {
    err << "segscale: " << st.message() << "; groups in the file:";
    std::set<std::string> groups;
    for (const auto& d : doc.value().datasets) groups.insert(d.path.substr(0, d.path.rfind('/')));
    for (const auto& g : groups) err << " " << g;
    err << "\n";
    return kExitInvalid;
  }
  if (out_file.empty()) {
    out << csv.str();
  } else {
    std::ofstream(out_file) << csv.str();
  }
  return kExitOk;
}

struct ClientArgs {
  std::string server = "http://127.0.0.1:8080";
  std::string token;
  std::string id;
  std::string state;
  int limit = 100;
  int replicas = 0;
  bool rerun = false;
  SceneArgs scene;
};

// One HTTP call; prints the body (JSON) on out, or the problem on err. Returns the status.
int http_call(const ClientArgs& a, const std::string& method, const std::string& path,
              const std::string& body, std::string& response, std::ostream& err) {
  httplib::Client cli(a.server);
  cli.set_connection_timeout(5, 0);
  cli.set_read_timeout(60, 0);
  httplib::Headers h;
  if (!a.token.empty()) h.emplace("Authorization", "Bearer " + a.token);
  httplib::Result r = method == "POST"     ? cli.Post(path, h, body, "application/json")
                      : method == "DELETE" ? cli.Delete(path, h)
                                           : cli.Get(path, h);
  if (!r) {
    err << "segscale: cannot reach " << a.server << " (" << httplib::to_string(r.error()) << ")\n";
    return 0;
  }
  response = r->body;
  return r->status;
}

int client_result(int status, const std::string& body, std::ostream& out, std::ostream& err) {
  if (status == 0) return kExitInvalid;
  if (status >= 400) {
    try {
      const auto j = json::parse(body);
      err << "segscale: " << j.value("title", "error") << ": " << j.value("detail", "") << "\n";
    } catch (...) {
      err << "segscale: HTTP " << status << "\n";
    }
    return kExitInvalid;
  }
  out << body << (body.empty() || body.back() != '\n' ? "\n" : "");
  return kExitOk;
}

int cmd_client(const std::string& verb, const ClientArgs& a, std::ostream& out, std::ostream& err) {
  std::string body;
  if (verb == "submit") {
    json scene;
    if (!a.scene.file.empty()) {
      auto j = read_json_file(a.scene.file, err);
      if (!j) return kExitInvalid;
      scene = *j;
    } else if (!a.scene.preset.empty()) {
      scene = {{"kind", "dem"}, {"preset", a.scene.preset}, {"scale", a.scene.scale}};
      if (a.scene.seed >= 0) scene["seed"] = a.scene.seed;
    } else {
      err << "segscale: submit needs a scene file or --preset\n";
      return kExitInvalid;
    }
    const int st = http_call(a, "POST", std::string("/v1/jobs") + (a.rerun ? "?rerun=true" : ""),
                             scene.dump(), body, err);
    return client_result(st, body, out, err);
  }
  if (verb == "campaign") {
    json b = {{"preset", a.scene.preset.empty() ? "paper" : a.scene.preset},
              {"scale", a.scene.scale}};
    if (a.replicas > 0) b["replicas"] = a.replicas;
    return client_result(http_call(a, "POST", "/v1/campaigns", b.dump(), body, err), body, out,
                         err);
  }
  if (verb == "list") {
    std::string q = "/v1/jobs?limit=" + std::to_string(a.limit);
    if (!a.state.empty()) q += "&state=" + a.state;
    return client_result(http_call(a, "GET", q, "", body, err), body, out, err);
  }
  const std::string base = "/v1/jobs/" + a.id;
  if (verb == "status")
    return client_result(http_call(a, "GET", base, "", body, err), body, out, err);
  if (verb == "result")
    return client_result(http_call(a, "GET", base + "/result", "", body, err), body, out, err);
  if (verb == "cancel")
    return client_result(http_call(a, "DELETE", base, "", body, err), body, out, err);
  // wait: poll until the job ends; a progress bar when stderr is a terminal.
  const bool tty = isatty(2);
  for (;;) {
    const int st = http_call(a, "GET", base, "", body, err);
    if (st != 200) return client_result(st, body, out, err);
    const auto j = json::parse(body);
    const std::string state = j["state"];
    if (tty) {
      const double f = j["progress"]["fraction"].get<double>();
      const int w = int(40 * f);
      err << "\r[" << std::string(w, '#') << std::string(40 - w, ' ') << "] " << std::fixed
          << std::setprecision(1) << 100 * f << " % " << state << std::defaultfloat << std::flush;
    }
    if (state == "succeeded" || state == "failed" || state == "cancelled") {
      if (tty) err << "\n";
      out << body << "\n";
      if (state != "succeeded") {
        err << "segscale: job " << a.id << " " << state << ": " << j["error"].dump() << "\n";
        return kExitJobFailed;
      }
      return kExitOk;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

// report: the campaign's table and figures; with --wait, first a progress line until it ends.
int cmd_report(const ClientArgs& a, const std::string& plot_dir, bool wait, std::ostream& out,
               std::ostream& err) {
  std::string body;
  const std::string path = "/v1/campaigns/" + a.id;
  json c;
  const bool tty = isatty(2);
  const auto t0 = std::chrono::steady_clock::now();
  for (int polls = 0;; ++polls) {
    const int st = http_call(a, "GET", path, "", body, err);
    if (st != 200) return client_result(st, body, out, err), kExitInvalid;
    c = json::parse(body);
    const std::string state = c.value("state", "");
    if (!wait || state != "running") break;
    const auto& pr = c["progress"];
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // A terminal gets one updating line; a log gets a line a minute.
    if (tty || polls % 30 == 0) {
      err << (tty ? "\r" : "") << "segscale: campaign " << a.id << ": " << pr.value("succeeded", 0)
          << "/" << pr.value("total", 0) << " jobs done, " << std::fixed << std::setprecision(0)
          << el << " s" << std::defaultfloat << (tty ? "   " : "\n") << std::flush;
    }
    std::this_thread::sleep_for(std::chrono::seconds(2));
  }
  if (wait && tty) err << "\n";
  ReportInputs in;
  in.campaign = c;
  std::vector<std::string> ids;
  const json jobs = c.value("jobs", json::object());
  const json mixtures = jobs.value("mixture", json::object()),
             compares = jobs.value("compare", json::object());
  for (const auto& id : jobs.value("intruder", json::array())) ids.push_back(id);
  for (const auto& [k, id] : mixtures.items()) ids.push_back(id);
  for (const auto& [k, id] : compares.items()) ids.push_back(id);
  if (jobs.contains("analysis")) ids.push_back(jobs["analysis"]);
  for (const auto& id : ids) {
    if (http_call(a, "GET", "/v1/jobs/" + id + "/result", "", body, err) != 200) continue;
    try {
      in.result[id] = json::parse(body);
    } catch (const json::parse_error&) {
    }
  }
  const auto ro = write_report(in, plot_dir, out);
  for (const auto& p : ro.plots) err << "segscale: wrote " << p << "\n";
  if (!ro.plot_problem.empty()) err << "segscale: plots: " << ro.plot_problem << "\n";
  if (c.value("state", "") == "failed") {
    for (const auto& [id, st] : c["states"].items()) {
      if (st != "succeeded") err << "segscale: job " << id << " " << st.get<std::string>() << "\n";
    }
    return kExitJobFailed;
  }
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
  api::AnalysisRequest areq;
  auto* analyse = app.add_subcommand(
      "analyse", "fit the scaling laws over finished intruder runs (their --out folders)");
  analyse->add_option("runs", areq.jobs, "run output folders")->required();
  analyse->add_option("--tolerance", areq.tolerance,
                      "validity tolerance on the binned mean relative error (default 0.3)");
  analyse->add_option("--min-samples", areq.min_samples, "samples an I bin needs (default 5)");
  api::CompareRequest cmp;
  auto* comparec =
      app.add_subcommand("compare", "continuum model against a finished dem mixture run");
  comparec->add_option("dem_run", cmp.dem_job, "the dem run's output folder")->required();
  comparec->add_option(
      "--analysis", cmp.analysis_job,
      "take A1, B1 from an analysis run's folder (segscale run on an analysis scene)");
  comparec->add_option("--A1", cmp.A1, "F(R) = A1 (R-1)^B1 (default 7.75, the paper's)");
  comparec->add_option("--B1", cmp.B1, "(default 0.19)");
  comparec->add_option("--shear", cmp.shear, "dem (the run's fitted profile, default) or paper");
  comparec->add_option("--I-lo", cmp.I_lo, "validity band for the interface (default 0.01)");
  comparec->add_option("--I-hi", cmp.I_hi, "(default 0.1)");
  api::ServeConfig serve_cfg;
  std::string listen = "127.0.0.1:8080", token_file;
  auto* servec = app.add_subcommand("serve", "the daemon: REST API over a persistent job queue");
  // Operators configure the daemon three ways: flags win over a config file ([serve] section,
  // key = value, deploy/segscale.conf), which wins over SEGSCALE_* environment variables.
  // CLI11 reads config files at the top level only; serve falls through to it, and the file's
  // [serve] section holds the daemon's options.
  app.set_config("--config", "", "read options from a file ([serve] section: key = value)");
  servec->fallthrough();
  servec->add_option("--listen", listen, "HOST:PORT (default 127.0.0.1:8080)")
      ->envname("SEGSCALE_LISTEN");
  servec->add_option("--data", serve_cfg.data_dir, "data folder (default ./segscale-data)")
      ->envname("SEGSCALE_DATA");
  servec->add_option("--workers", serve_cfg.workers, "jobs run at once (default 1)")
      ->envname("SEGSCALE_WORKERS");
  servec
      ->add_option("--threads-per-job", serve_cfg.threads_per_job,
                   "threads of each job (default 1)")
      ->envname("SEGSCALE_THREADS_PER_JOB");
  servec
      ->add_option("--max-queued", serve_cfg.max_queued,
                   "queued jobs beyond which submissions get 503 (default 1000)")
      ->envname("SEGSCALE_MAX_QUEUED");
  servec
      ->add_option("--token-file", token_file,
                   "require 'Authorization: Bearer <token>' (token read from the file)")
      ->envname("SEGSCALE_TOKEN_FILE");
  ClientArgs client;
  std::string report_dir = "segscale-report";
  bool report_wait = false;
  std::map<std::string, CLI::App*> verbs;
  for (const auto& [name, help] : std::vector<std::pair<std::string, std::string>>{
           {"submit", "submit a scene file or a preset to the daemon"},
           {"status", "a job's state and progress"},
           {"wait", "wait until a job ends (progress bar on a terminal)"},
           {"result", "a job's summary JSON"},
           {"cancel", "cancel a job"},
           {"list", "list jobs"},
           {"campaign", "submit the paper's whole study (--preset paper --scale quick|paper)"},
           {"report", "a campaign's table beside the paper's values, and its figures (gnuplot)"}}) {
    auto* v = app.add_subcommand(name, help);
    v->add_option("--server", client.server, "daemon URL (default http://127.0.0.1:8080)");
    v->add_option("--token", client.token, "bearer token");
    if (name == "submit") {
      add_scene_options(v, client.scene);
      v->add_flag("--rerun", client.rerun, "run again even if an identical job exists");
    } else if (name == "campaign") {
      v->add_option("--preset", client.scene.preset, "the study: paper");
      v->add_option("--scale", client.scene.scale, "quick (default) or paper");
      v->add_option("--replicas", client.replicas, "replicas of each intruder case (default 5)");
    } else if (name == "report") {
      v->add_option("id", client.id, "campaign id")->required();
      v->add_option("--out", report_dir, "folder for the figures (default segscale-report)");
      v->add_flag("--wait", report_wait, "wait until the campaign ends, showing progress");
    } else if (name == "list") {
      v->add_option("--state", client.state, "only jobs in this state");
      v->add_option("--limit", client.limit, "at most this many (default 100)");
    } else {
      v->add_option("id", client.id, "job id")->required();
    }
    verbs[name] = v;
  }
  auto* runc = app.add_subcommand("run", "run one job in-process and write DIR/summary.json");
  add_scene_options(runc, run_args.scene);
  runc->add_option("--out", run_args.out_dir, "output folder (default segscale-run)");
  runc->add_option("--threads", run_args.threads, "threads (default 1)");
  runc->add_flag("--resume", run_args.resume,
                 "continue from DIR/snapshot.bin if a run was interrupted");
  std::string export_file, export_section, export_out;
  auto* exportc = app.add_subcommand("export", "write one section of a result.h5 as CSV");
  exportc->add_option("result", export_file, "a result.h5 file")->required();
  exportc->add_option("--section", export_section, "an HDF5 group, e.g. /profiles")->required();
  exportc->add_option("--out", export_out, "CSV file (default: stdout)");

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
    for (const auto& [name, v] : verbs) {
      if (*v && name == "report") return cmd_report(client, report_dir, report_wait, out, err);
      if (*v) return cmd_client(name, client, out, err);
    }
    if (*servec) {
      const auto colon = listen.rfind(':');
      if (colon == std::string::npos) {
        err << "segscale: --listen = '" << listen << "' must be HOST:PORT\n";
        return kExitInvalid;
      }
      serve_cfg.host = listen.substr(0, colon);
      try {
        serve_cfg.port = std::stoi(listen.substr(colon + 1));
      } catch (...) {
        serve_cfg.port = -1;
      }
      if (serve_cfg.port < 0 || serve_cfg.port > 65535) {
        err << "segscale: --listen port must be in [0, 65535]\n";
        return kExitInvalid;
      }
      if (serve_cfg.workers < 1 || serve_cfg.workers > 64 || serve_cfg.threads_per_job < 1) {
        err << "segscale: --workers must be in [1, 64] and --threads-per-job at least 1\n";
        return kExitInvalid;
      }
      if (!token_file.empty()) {
        std::ifstream t(token_file);
        if (!t || !std::getline(t, serve_cfg.token) || serve_cfg.token.empty()) {
          err << "segscale: cannot read a token from '" << token_file << "'\n";
          return kExitInvalid;
        }
      }
      if (auto st = api::serve(serve_cfg); !st.is_ok()) {
        err << "segscale: " << st.message() << "\n";
        return kExitRunFailed;
      }
      return kExitOk;
    }
    if (*exportc) return cmd_export(export_file, export_section, export_out, out, err);
    // The verbs go through the same validation as a submitted scene.
    if (*analyse) {
      auto r = api::parse_scene(api::to_json(areq));
      if (!r.is_ok()) return print_problems(r.status(), err), kExitInvalid;
      return cmd_analyse(std::get<api::AnalysisRequest>(r.value()), out, err);
    }
    if (*comparec) {
      auto r = api::parse_scene(api::to_json(cmp));
      if (!r.is_ok()) return print_problems(r.status(), err), kExitInvalid;
      return cmd_compare(std::get<api::CompareRequest>(r.value()), out, err);
    }
  } catch (const std::exception& e) {
    err << "segscale: internal error: " << e.what() << "\n";
    return kExitRunFailed;
  }
  return kExitInvalid;
}

}  // namespace segscale::cli
