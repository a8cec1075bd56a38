#include "api/http/http_server.h"

#include <httplib.h>
#include <signal.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "api/cli/commands.h"
#include "api/json/campaign.h"
#include "api/json/scene_json.h"
#include "engine/scene/presets.h"
#include "engine/scene/stability.h"
#include "server/queue.h"

namespace segscale::api {
namespace {

using nlohmann::json;

void problem(httplib::Response& res, int status, const std::string& title,
             const std::string& detail, const std::string& field = "",
             const json& extra = nullptr) {
  json j = {{"type", "about:blank"},
            {"title", title},
            {"status", status},
            {"detail", detail},
            {"field", field}};
  if (!extra.is_null()) j["problems"] = extra;
  res.status = status;
  res.set_content(j.dump(2), "application/problem+json");
}

json job_json(const storage::JobRecord& j) {
  auto ts = [](const std::string& s) { return s.empty() ? json(nullptr) : json(s); };
  return {{"id", j.id},
          {"kind", j.kind},
          {"state", j.state},
          {"progress",
           {{"fraction", j.progress}, {"eta_s", j.eta_s >= 0 ? json(j.eta_s) : json(nullptr)}}},
          {"created_at", ts(j.created_at)},
          {"started_at", ts(j.started_at)},
          {"finished_at", ts(j.finished_at)},
          {"error", j.error.empty() ? json(nullptr) : json(j.error)},
          {"attempts", j.attempts}};
}

// Job ids are "j" and campaign ids "c", then 13 decimal digits (creation time in ms) and 6 hex
// digits; nothing else may name a folder.
bool valid_ref(const std::string& id, char prefix) {
  if (id.size() != 20 || id[0] != prefix) return false;
  for (std::size_t i = 1; i < 20; ++i) {
    const char c = id[i];
    const bool ok =
        i < 14 ? (c >= '0' && c <= '9') : ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'));
    if (!ok) return false;
  }
  return true;
}

bool valid_id(const std::string& id) {
  return valid_ref(id, 'j');
}

json openapi() {
  auto op = [](const char* summary, const char* ok) {
    return json{{"summary", summary},
                {"responses",
                 {{ok, {{"description", "success"}}},
                  {"default", {{"description", "problem+json error"}}}}}};
  };
  auto with_body = [](json o, const char* schema) {
    o["requestBody"] = {
        {"required", true},
        {"content",
         {{"application/json",
           {{"schema", {{"$ref", std::string("#/components/schemas/") + schema}}}}}}}};
    return o;
  };
  json doc = {
      {"openapi", "3.0.3"},
      {"info",
       {{"title", "segscale"},
        {"version", "1"},
        {"description",
         "shear-driven particle-size segregation: DEM, continuum model, scaling fits"}}},
      {"components",
       {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}},
        {"schemas",
         {{"Job",
           {{"type", "object"},
            {"properties",
             {{"id", {{"type", "string"}}},
              {"kind", {{"type", "string"}}},
              {"state",
               {{"type", "string"},
                {"enum", {"queued", "running", "succeeded", "failed", "cancelled"}}}},
              {"progress", {{"type", "object"}}},
              {"created_at", {{"type", "string"}}},
              {"started_at", {{"type", "string"}}},
              {"finished_at", {{"type", "string"}}},
              {"error", {{"type", "string"}}}}}}},
          {"Problem",
           {{"type", "object"},
            {"properties",
             {{"type", {{"type", "string"}}},
              {"title", {{"type", "string"}}},
              {"status", {{"type", "integer"}}},
              {"detail", {{"type", "string"}}},
              {"field", {{"type", "string"}}}}}}}}}}},
      {"security", {{{"bearer", json::array()}}}},
      {"paths",
       {{"/v1/jobs",
         {{"post",
           with_body(
               op("submit a scene (?rerun=true: a new job even for an identical scene)", "201"),
               "Scene")},
          {"get", op("list jobs (?state=&limit=&cursor=)", "200")}}},
        {"/v1/jobs/{id}", {{"get", op("one job", "200")}, {"delete", op("cancel a job", "202")}}},
        {"/v1/jobs/{id}/result", {{"get", op("the job's summary JSON", "200")}}},
        {"/v1/jobs/{id}/result.h5", {{"get", op("the job's HDF5 result file", "200")}}},
        {"/v1/campaigns", {{"post", with_body(op("submit the paper's study", "201"), "Campaign")}}},
        {"/v1/campaigns/{id}", {{"get", op("a campaign, its jobs' states and its result", "200")}}},
        {"/v1/presets", {{"get", op("presets and scales", "200")}}},
        {"/v1/health", {{"get", op("liveness and readiness (no token needed)", "200")}}},
        {"/v1/metrics", {{"get", op("Prometheus text format", "200")}}},
        {"/v1/openapi.json", {{"get", op("this document", "200")}}}}}};
  doc["components"]["schemas"].update(scene_schemas());
  doc["components"]["schemas"]["Campaign"] = campaign_schema();
  return doc;
}

}  // namespace

Status serve(const ServeConfig& cfg) {
  // SIGTERM / SIGINT: blocked in every thread (workers inherit the mask, so it comes first)
  // and taken by one waiter, which stops the HTTP server; the queue then stops its workers.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  server::QueueConfig qc;
  qc.data_dir = cfg.data_dir;
  qc.workers = cfg.workers;
  qc.max_queued = cfg.max_queued;
  server::JobQueue* queue_ptr = nullptr;
  server::JobQueue queue(qc, [&](const storage::JobRecord& job, server::JobContext& ctx) -> Status {
    auto scene = parse_scene_text(job.scene_json);
    if (!scene.is_ok())
      return Status(Code::kFailed, "stored scene no longer valid: " + scene.status().message());
    cli::ExecEnv env;
    env.out_dir = ctx.job_dir;
    env.threads = cfg.threads_per_job;
    env.resume = ctx.resumed;
    env.cancel = ctx.cancel;
    env.progress = ctx.progress;
    env.resolve = [&](const std::string& ref) {
      return valid_id(ref) ? queue_ptr->job_dir(ref) : std::string("/nonexistent");
    };
    std::ostringstream out, err;
    const int rc = cli::execute_scene(scene.value(), env, out, err);
    if (rc == cli::kExitOk) {
      for (const char* f : {"summary.json", "result.h5"}) {
        ctx.result_files.emplace_back(f, ctx.job_dir + "/" + f);
      }
      if (job.kind == "dem") {
        const json summary = json::parse(out.str(), nullptr, false);
        if (summary.is_object() && summary.contains("run")) {
          const auto& r = summary["run"];
          const double rate = r.value("particle_steps_per_s", 0.0);
          ctx.particle_steps = double(r.value("particles", 0)) * r.value("steps", 0.0);
          ctx.shear_wall_s = rate > 0 ? ctx.particle_steps / rate : 0;
        }
      }
      if (job.kind == "analysis") {
        // The fits and validity ranges go into the catalogue as rows, queryable across jobs.
        const json summary = json::parse(out.str(), nullptr, false);
        if (summary.is_object() && summary.contains("fits")) {
          for (const auto& [law, f] : summary["fits"].items()) {
            if (!f.contains("A")) continue;
            ctx.fits.push_back({"", law, f["A"].get<double>(), f["A_err"].get<double>(),
                                f["B"].get<double>(), f["B_err"].get<double>(),
                                f["n_samples"].get<int>()});
            const auto& v = summary["validity"][law];
            if (v["I_lo"].is_number()) {
              ctx.validity.push_back({"", law, v["I_lo"].get<double>(), v["I_hi"].get<double>(),
                                      v["tolerance"].get<double>()});
            }
          }
        }
      }
      return Status::ok();
    }
    if (ctx.cancel && ctx.cancel->load()) return Status(Code::kCancelled, "cancelled");
    std::string why = err.str();
    while (!why.empty() && why.back() == '\n') why.pop_back();
    return Status(rc == cli::kExitUnstable ? Code::kUnstable : Code::kFailed, why);
  });
  queue_ptr = &queue;
  if (auto st = queue.start(); !st.is_ok()) return st;

  httplib::Server svr;
  svr.set_payload_max_length(cfg.max_body_bytes);
  svr.set_read_timeout(10, 0);
  // Small JSON replies on kept-alive connections otherwise wait out Nagle's algorithm against
  // the client's delayed ACK: measured 57 ms per status request and 290 requests/s with
  // tests/bench/daemon_load.sh before this line.
  svr.set_tcp_nodelay(true);
  svr.set_write_timeout(30, 0);
  svr.set_pre_routing_handler([&](const httplib::Request& req, httplib::Response& res) {
    if (cfg.token.empty() || req.path == "/v1/health")
      return httplib::Server::HandlerResponse::Unhandled;
    if (req.get_header_value("Authorization") != "Bearer " + cfg.token) {
      res.set_header("WWW-Authenticate", "Bearer");
      problem(res, 401, "unauthorized", "this server needs 'Authorization: Bearer <token>'");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  svr.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
        std::string what = "unknown";
        try {
          std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        problem(res, 500, "internal error", what);
      });
  svr.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (res.status == 413)
      return problem(res, 413, "payload too large", "the request body exceeds the limit");
    if (res.body.empty())
      problem(res, res.status, "error", "no route for " + req.method + " " + req.path);
  });

  svr.Post("/v1/jobs", [&](const httplib::Request& req, httplib::Response& res) {
    auto scene = parse_scene_text(req.body);
    if (!scene.is_ok()) {
      const auto& st = scene.status();
      const std::string field = st.problems().empty() ? "" : st.problems()[0].field;
      return problem(res, 400, "invalid scene", st.message(), field, problems_json(st));
    }
    if (const auto* dem = std::get_if<DemScene>(&scene.value())) {
      const auto report = analyse_stability(*dem);
      if (!report.runnable) {
        problem(res, 422, "not stably integrable",
                report.problems.empty() ? "" : report.problems[0], "dt_s");
        auto j = json::parse(res.body);
        j["stability"] = to_json(report);
        res.set_content(j.dump(2), "application/problem+json");
        return;
      }
    }
    const json canonical = to_json(scene.value());
    bool existing = false;
    auto job = queue.submit(canonical["kind"], canonical.dump(),
                            req.get_param_value("rerun") == "true", &existing);
    if (!job.is_ok()) {
      res.set_header("Retry-After", "30");
      return problem(res, 503, "queue full", job.status().message());
    }
    json j = job_json(job.value());
    j["deduplicated"] = existing;
    res.status = existing ? 200 : 201;
    res.set_content(j.dump(2), "application/json");
  });
  svr.Get("/v1/jobs", [&](const httplib::Request& req, httplib::Response& res) {
    int limit = 100;
    if (req.has_param("limit")) {
      try {
        limit = std::stoi(req.get_param_value("limit"));
      } catch (...) {
        limit = -1;
      }
      if (limit < 1 || limit > 1000)
        return problem(res, 400, "invalid query", "limit must be an integer in [1, 1000]", "limit");
    }
    const std::string state = req.get_param_value("state");
    if (!state.empty() && state != "queued" && state != "running" && state != "succeeded" &&
        state != "failed" && state != "cancelled") {
      return problem(res, 400, "invalid query",
                     "state must be one of queued, running, succeeded, failed, cancelled", "state");
    }
    const auto jobs = queue.list(state, limit, req.get_param_value("cursor"));
    json arr = json::array();
    for (const auto& j : jobs) arr.push_back(job_json(j));
    res.set_content(
        json{{"jobs", arr},
             {"next_cursor", int(jobs.size()) == limit ? json(jobs.back().id) : json(nullptr)}}
            .dump(2),
        "application/json");
  });
  auto with_job = [&](const httplib::Request& req, httplib::Response& res, auto&& fn) {
    const std::string id = req.matches[1];
    if (!valid_id(id)) return problem(res, 404, "not found", "no job with id '" + id + "'", "id");
    auto job = queue.get(id);
    if (!job.is_ok()) return problem(res, 404, "not found", job.status().message(), "id");
    fn(job.value());
  };
  svr.Get(R"(/v1/jobs/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    with_job(req, res, [&](const storage::JobRecord& j) {
      res.set_content(job_json(j).dump(2), "application/json");
    });
  });
  svr.Delete(R"(/v1/jobs/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    with_job(req, res, [&](const storage::JobRecord& j) {
      if (auto st = queue.cancel(j.id); !st.is_ok())
        return problem(res, 500, "cancel failed", st.message());
      res.status = 202;
      res.set_content(job_json(queue.get(j.id).value()).dump(2), "application/json");
    });
  });
  auto serve_file = [&](const httplib::Request& req, httplib::Response& res, const char* name,
                        const char* type) {
    with_job(req, res, [&](const storage::JobRecord& j) {
      if (j.state != "succeeded") {
        return problem(res, 409, "no result yet",
                       "job " + j.id + " is " + j.state + (j.error.empty() ? "" : ": " + j.error));
      }
      std::ifstream in(queue.job_dir(j.id) + "/" + name, std::ios::binary);
      if (!in)
        return problem(res, 500, "result missing",
                       std::string("the job's ") + name + " is missing");
      std::stringstream ss;
      ss << in.rdbuf();
      res.set_content(ss.str(), type);
    });
  };
  svr.Get(R"(/v1/jobs/([^/]+)/result)", [&](const httplib::Request& req, httplib::Response& res) {
    serve_file(req, res, "summary.json", "application/json");
  });
  svr.Get(R"(/v1/jobs/([^/]+)/result\.h5)",
          [&](const httplib::Request& req, httplib::Response& res) {
            serve_file(req, res, "result.h5", "application/x-hdf5");
          });
  // Campaigns: the paper's study as jobs with dependencies (INTERFACE.md "Campaigns").
  svr.Post("/v1/campaigns", [&](const httplib::Request& req, httplib::Response& res) {
    json body;
    try {
      body = json::parse(req.body);
    } catch (const json::parse_error& e) {
      return problem(res, 400, "invalid campaign", std::string("malformed JSON: ") + e.what());
    }
    auto planned = plan_campaign(body);
    if (const auto* p = std::get_if<CampaignProblem>(&planned))
      return problem(res, 400, "invalid campaign", p->detail, p->field, p->problems);
    const auto& plan = std::get<CampaignPlan>(planned);
    // Room for all of it first, so that a full queue refuses the campaign whole instead of
    // keeping the half it had taken.
    const long long needed = plan.places(), room = queue.free_places();
    if (room < needed) {
      return problem(res, 503, "queue full",
                     "the campaign needs " + std::to_string(needed) + " places in the queue and " +
                         std::to_string(room) + " are free (serve --max-queued)");
    }
    json mixtures = json::object(), compares = json::object();
    std::vector<std::string> intruder_ids;
    for (const auto& d : plan.intruders) {
      auto job = queue.submit("dem", d.scene.dump(), false);
      if (!job.is_ok()) return problem(res, 503, "queue full", job.status().message());
      intruder_ids.push_back(job.value().id);
    }
    for (const auto& d : plan.mixtures) {
      auto job = queue.submit("dem", d.scene.dump(), false);
      if (!job.is_ok()) return problem(res, 503, "queue full", job.status().message());
      mixtures[d.preset] = job.value().id;
    }
    auto analysis = queue.submit("analysis", plan.analysis_scene(intruder_ids).dump(), false,
                                 nullptr, intruder_ids);
    if (!analysis.is_ok()) return problem(res, 503, "queue full", analysis.status().message());
    for (const auto& [m, id] : mixtures.items()) {
      const std::string dem_id = id;
      auto c =
          queue.submit("compare", CampaignPlan::compare_scene(dem_id, analysis.value().id).dump(),
                       false, nullptr, {dem_id, analysis.value().id});
      if (!c.is_ok()) return problem(res, 503, "queue full", c.status().message());
      compares[m] = c.value().id;
    }
    const std::string cid = queue.new_campaign_id();
    const json spec = {{"id", cid},
                       {"preset", "paper"},
                       {"scale", plan.scale},
                       {"replicas", plan.replicas},
                       {"overrides", plan.overrides},
                       {"notes", plan.notes},
                       {"jobs",
                        {{"intruder", intruder_ids},
                         {"mixture", mixtures},
                         {"analysis", analysis.value().id},
                         {"compare", compares}}}};
    if (auto st = queue.add_campaign(cid, "paper", spec.dump()); !st.is_ok()) {
      return problem(res, 500, "campaign not stored", st.message());
    }
    res.status = 201;
    res.set_content(spec.dump(2), "application/json");
  });
  svr.Get(R"(/v1/campaigns/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    if (!valid_ref(id, 'c'))
      return problem(res, 404, "not found", "no campaign with id '" + id + "'", "id");
    auto spec = queue.campaign_spec(id);
    if (!spec.is_ok()) return problem(res, 404, "not found", spec.status().message(), "id");
    json c = json::parse(spec.value());
    std::vector<std::string> ids;
    for (const auto& j : c["jobs"]["intruder"]) ids.push_back(j);
    for (const auto& [k, v] : c["jobs"]["mixture"].items()) ids.push_back(v);
    ids.push_back(c["jobs"]["analysis"]);
    for (const auto& [k, v] : c["jobs"]["compare"].items()) ids.push_back(v);
    json states = json::object();
    int done = 0, failed = 0;
    for (const auto& jid : ids) {
      auto j = queue.get(jid);
      const std::string st = j.is_ok() ? j.value().state : "missing";
      states[jid] = st;
      done += st == "succeeded";
      failed += st == "failed" || st == "cancelled" || st == "missing";
    }
    c["states"] = states;
    c["progress"] = {{"succeeded", done}, {"failed", failed}, {"total", ids.size()}};
    c["state"] = failed ? "failed" : (done == int(ids.size()) ? "succeeded" : "running");
    auto summary = [&](const std::string& jid) -> json {
      std::ifstream in(queue.job_dir(jid) + "/summary.json");
      if (!in) return nullptr;
      try {
        return json::parse(in);
      } catch (...) {
        return nullptr;
      }
    };
    json result = json::object();
    if (auto an = summary(c["jobs"]["analysis"]); !an.is_null()) {
      result["fits"] = an["fits"];
      result["validity"] = an["validity"];
    }
    for (const auto& [m, jid] : c["jobs"]["compare"].items()) {
      if (auto cm = summary(jid); !cm.is_null()) {
        result["mixtures"][m] = {{"eps_mean", cm["eps"]["mean"]},
                                 {"eps_std", cm["eps"]["std"]},
                                 {"law", cm["law"]},
                                 {"interface_in_band_fraction", cm["interface_in_band_fraction"]}};
      }
    }
    c["result"] = result;
    res.set_content(c.dump(2), "application/json");
  });
  svr.Get("/v1/presets", [&](const httplib::Request&, httplib::Response& res) {
    json p = json::array(), s = json::array();
    for (const auto& x : dem_presets())
      p.push_back({{"name", x.name}, {"description", x.description}});
    for (const auto& x : dem_scales())
      s.push_back({{"name", x.name}, {"description", x.description}});
    res.set_content(json{{"presets", p}, {"scales", s}}.dump(2), "application/json");
  });
  svr.Get("/v1/health", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content(json{{"status", "ok"}, {"ready", true}, {"workers", cfg.workers}}.dump(),
                    "application/json");
  });
  svr.Get("/v1/metrics", [&](const httplib::Request&, httplib::Response& res) {
    const auto st = queue.stats();
    std::ostringstream m;
    m << "# HELP segscale_jobs Jobs in the catalogue by state.\n# TYPE segscale_jobs gauge\n";
    for (const auto& [k, v] : st.jobs_by_state)
      m << "segscale_jobs{state=\"" << k << "\"} " << v << "\n";
    m << "# HELP segscale_queue_depth Jobs waiting to run.\n# TYPE segscale_queue_depth gauge\n"
      << "segscale_queue_depth " << st.jobs_by_state.at("queued") << "\n"
      << "# HELP segscale_jobs_finished_total Jobs that succeeded since start.\n# TYPE "
         "segscale_jobs_finished_total counter\n"
      << "segscale_jobs_finished_total " << st.finished_jobs << "\n"
      << "# HELP segscale_job_wall_seconds_total Wall time of succeeded jobs since start.\n"
      << "# TYPE segscale_job_wall_seconds_total counter\nsegscale_job_wall_seconds_total "
      << st.finished_wall_s << "\n"
      << "# HELP segscale_particle_steps_per_second DEM throughput over the sheared phases of "
         "finished jobs.\n# TYPE segscale_particle_steps_per_second gauge\n"
      << "segscale_particle_steps_per_second "
      << (st.shear_wall_s > 0 ? st.particle_steps / st.shear_wall_s : 0.0) << "\n";
    res.set_content(m.str(), "text/plain; version=0.0.4");
  });
  svr.Get("/v1/openapi.json", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content(openapi().dump(2), "application/json");
  });

  std::thread waiter([&] {
    int sig = 0;
    sigwait(&set, &sig);
    svr.stop();
  });
  if (!svr.bind_to_port(cfg.host, cfg.port)) {
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
    queue.stop();
    return Status(Code::kFailed, "cannot listen on " + cfg.host + ":" + std::to_string(cfg.port));
  }
  std::cerr << "segscale: serving on http://" << cfg.host << ":" << cfg.port << " (data in "
            << cfg.data_dir << ")\n";
  svr.listen_after_bind();
  if (waiter.joinable()) waiter.join();
  queue.stop();
  return Status::ok();
}

}  // namespace segscale::api
