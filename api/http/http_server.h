// The REST front of `segscale serve` (INTERFACE.md "REST, under /v1"): cpp-httplib routes over
// the persistent JobQueue. Errors are application/problem+json; every route but /v1/health
// needs the bearer token when one is configured; request bodies are capped; job ids are
// checked against their format before they name anything on disk.
#pragma once

#include <string>

#include "engine/core/status.h"

namespace segscale::api {

struct ServeConfig {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string data_dir = "segscale-data";
  int workers = 1;
  int threads_per_job = 1;
  std::string token;  // empty: no authentication
  std::size_t max_body_bytes = 1 << 20;
  std::size_t max_queued = 1000;
};

// Runs until SIGTERM or SIGINT; returns when the queue has stopped cleanly.
Status serve(const ServeConfig& cfg);

}  // namespace segscale::api
