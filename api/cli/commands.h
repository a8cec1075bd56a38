// The `segscale` command line (INTERFACE.md): parses arguments and dispatches to the verbs.
// Exposed as a function over streams so tests drive it in-process exactly as a user would.
#pragma once

#include <functional>
#include <iosfwd>
#include <string>

#include "api/json/scene_json.h"
#include "engine/core/progress.h"

namespace segscale::cli {

// Exit codes of INTERFACE.md.
inline constexpr int kExitOk = 0;
inline constexpr int kExitJobFailed = 1;
inline constexpr int kExitInvalid = 2;
inline constexpr int kExitUnstable = 3;
inline constexpr int kExitRunFailed = 4;

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

// Where and how one job runs: used by `segscale run` and by the daemon's workers.
struct ExecEnv {
  std::string out_dir = "segscale-run";
  int threads = 1;
  bool resume = false;  // continue a dem job from out_dir/snapshot.bin if it is there
  const CancelToken* cancel = nullptr;
  ProgressSink progress;  // empty: progress lines on the error stream
  // Maps a job reference in analysis/compare scenes to its folder (identity when empty).
  std::function<std::string(const std::string&)> resolve;
};

// Runs a parsed scene into env.out_dir (summary.json, result.h5, ...); returns an exit code
// of INTERFACE.md (0, 1 cancelled, 2, 3, 4) with the reason on err.
int execute_scene(const api::Scene& scene, const ExecEnv& env, std::ostream& out,
                  std::ostream& err);

}  // namespace segscale::cli
