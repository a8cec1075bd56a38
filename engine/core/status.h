// Errors travel as values through segscale: a Status says whether an operation succeeded and,
// if not, what kind of failure it was and why. Result<T> carries either a value or a Status.
// Problems describe invalid input field by field so a user sees every mistake at once.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace segscale {

enum class Code {
  kOk,
  kInvalidArgument,  // input breaks a rule on its own or against another field (exit 2, HTTP 400)
  kUnstable,         // valid but cannot be integrated stably (exit 3, HTTP 422)
  kNotFound,
  kFailed,     // failed while running: numerical blow-up, guard tripped (exit 4)
  kCancelled,  // stopped on request
  kInternal,   // a bug: never expected to be returned
};

const char* code_name(Code code);

// One invalid input: which field (a JSON path such as "overrides.dt_s"), the value it had, the
// range or set it must lie in, and a sentence for a human.
struct Problem {
  std::string field;
  std::string value;
  std::string allowed;
  std::string message;
};

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Code code, std::string message, std::vector<Problem> problems = {})
      : code_(code), message_(std::move(message)), problems_(std::move(problems)) {}

  static Status ok() { return {}; }
  static Status invalid(std::vector<Problem> problems);

  bool is_ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  const std::vector<Problem>& problems() const { return problems_; }

 private:
  Code code_ = Code::kOk;
  std::string message_;
  std::vector<Problem> problems_;
};

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}
  Result(Status status) : v_(std::move(status)) {}

  bool is_ok() const { return std::holds_alternative<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T& value() & { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  const Status& status() const {
    static const Status kOk;
    return is_ok() ? kOk : std::get<Status>(v_);
  }

 private:
  std::variant<T, Status> v_;
};

// Formats a double the way messages show it: shortest round-trip form, e.g. "1e-06", "0.75".
std::string format_number(double value);

}  // namespace segscale
