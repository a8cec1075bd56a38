// Crash-safe replacement of a file: the new content is written under a temporary name in the
// same folder, flushed to disk, then renamed over the final name (rename is atomic on POSIX),
// and the folder entry is flushed too. A reader sees the old file or the new one, never half.
#pragma once

#include <string>

#include "engine/core/status.h"

namespace segscale::storage {

// A temporary name next to `path`, unique per process.
std::string temporary_name(const std::string& path);

// fsyncs `tmp`, renames it to `path`, fsyncs the folder.
Status commit_file(const std::string& tmp, const std::string& path);

}  // namespace segscale::storage
