#include "engine/core/status.h"

#include <charconv>

namespace segscale {

const char* code_name(Code code) {
  switch (code) {
    case Code::kOk:
      return "ok";
    case Code::kInvalidArgument:
      return "invalid_argument";
    case Code::kUnstable:
      return "unstable";
    case Code::kNotFound:
      return "not_found";
    case Code::kFailed:
      return "failed";
    case Code::kCancelled:
      return "cancelled";
    case Code::kInternal:
      return "internal";
  }
  return "internal";
}

Status Status::invalid(std::vector<Problem> problems) {
  std::string message;
  for (const auto& p : problems) {
    if (!message.empty()) message += "; ";
    message += p.message;
  }
  return {Code::kInvalidArgument, message, std::move(problems)};
}

std::string format_number(double value) {
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value);
  if (ec != std::errc()) return "?";
  return std::string(buf, end);
}

}  // namespace segscale
