// How a long engine computation talks to its caller without knowing who it is: a cancel flag
// it polls, and a progress sink it calls now and then. The CLI, the daemon and tests each pass
// their own; the engine itself never touches a clock, a file or a thread pool of its own.
#pragma once

#include <atomic>
#include <functional>
#include <string>

namespace segscale {

// Set from any thread; the engine polls it every few thousand steps and stops with kCancelled.
using CancelToken = std::atomic<bool>;

struct ProgressEvent {
  std::string phase;    // e.g. "prepare", "settle", "shear"
  double fraction = 0;  // of the whole job, 0..1
  double phase_fraction = 0;
  long long step = 0;
};

using ProgressSink = std::function<void(const ProgressEvent&)>;

}  // namespace segscale
