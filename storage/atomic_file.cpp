#include "storage/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace segscale::storage {

std::string temporary_name(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

Status commit_file(const std::string& tmp, const std::string& path) {
  auto fail = [&](const char* what) {
    return Status(Code::kFailed, std::string(what) + " '" + tmp + "': " + std::strerror(errno));
  };
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd < 0) return fail("cannot open");
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced) return fail("cannot flush");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return fail("cannot rename");
  const auto dir = std::filesystem::path(path).parent_path();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::ok();
}

}  // namespace segscale::storage
