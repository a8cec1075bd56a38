// The `segscale` command line (INTERFACE.md): parses arguments and dispatches to the verbs.
// Exposed as a function over streams so tests drive it in-process exactly as a user would.
#pragma once

#include <iosfwd>

namespace segscale::cli {

// Exit codes of INTERFACE.md.
inline constexpr int kExitOk = 0;
inline constexpr int kExitJobFailed = 1;
inline constexpr int kExitInvalid = 2;
inline constexpr int kExitUnstable = 3;
inline constexpr int kExitRunFailed = 4;

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace segscale::cli
