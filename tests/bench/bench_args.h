// The benchmarks' command lines (dem_bench, continuum_bench, dem_error_bench): "--option value"
// pairs from a list of known options, and --help. A benchmark that timed its defaults after a
// typo would print a plausible, wrong figure, so anything else stops it: an unknown option, an
// option without its value, a number that does not parse or lies outside its range (exit 2,
// the option and the value named on stderr).
#pragma once

#include <algorithm>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace segscale::bench {

class Args {
 public:
  // usage: the lines --help prints (and an error after an unknown option).
  Args(std::string program, std::string usage, std::vector<std::string> options)
      : program_(std::move(program)), usage_(std::move(usage)), options_(std::move(options)) {}

  // False when the program should stop now, with exit_code 0 (--help) or 2 (an error, printed).
  bool parse(int argc, char** argv, int& exit_code) {
    for (int i = 1; i < argc; i += 2) {
      const std::string k = argv[i];
      if (k == "--help" || k == "-h") {
        std::fputs(usage_.c_str(), stdout);
        exit_code = 0;
        return false;
      }
      bool known = false;
      for (const auto& o : options_) known = known || o == k;
      if (!known) return fail(exit_code, "unknown option " + k + "\n" + usage_);
      if (i + 1 >= argc) return fail(exit_code, k + " needs a value\n" + usage_);
      values_[k] = argv[i + 1];
    }
    return true;
  }

  bool has(const std::string& k) const { return values_.count(k) > 0; }
  // The option's text, or fallback when it was not given.
  std::string text(const std::string& k, const std::string& fallback) const {
    const auto it = values_.find(k);
    return it == values_.end() ? fallback : it->second;
  }

  // The option's value as a number in [lo, hi] into out (left as it is when not given). False
  // (and the error printed) for a value that is not wholly a number of T's kind or out of range.
  template <class T>
  bool number(const std::string& k, T& out, T lo = std::numeric_limits<T>::lowest(),
              T hi = std::numeric_limits<T>::max()) const {
    const auto it = values_.find(k);
    if (it == values_.end()) return true;
    T v{};
    if (parse(it->second, v) && v >= lo && v <= hi) {
      out = v;
      return true;
    }
    std::ostringstream m;
    m << program_ << ": " << k << " " << it->second << ": "
      << (std::numeric_limits<T>::is_integer ? "a whole number" : "a number");
    const bool has_lo = lo != std::numeric_limits<T>::lowest();
    const bool has_hi = hi != std::numeric_limits<T>::max();
    if (has_lo && has_hi)
      m << " from " << lo << " to " << hi;
    else if (has_lo)
      m << ", " << lo << " or more";
    else if (has_hi)
      m << ", " << hi << " or less";
    std::fprintf(stderr, "%s\n", m.str().c_str());
    return false;
  }

  // The whole of s as comma-separated Ts, each in [lo, hi], into out (cleared first). False for
  // an empty item, one that is not wholly a T, or one out of range: "2,2x" is refused, not read
  // as 2,2.
  template <class T>
  static bool parse_list(const std::string& s, std::vector<T>& out, T lo, T hi) {
    out.clear();
    for (std::size_t b = 0;;) {
      const std::size_t e = std::min(s.find(',', b), s.size());
      T v{};
      if (!parse(s.substr(b, e - b), v) || v < lo || v > hi) return false;
      out.push_back(v);
      if (e == s.size()) return true;
      b = e + 1;
    }
  }

  // The whole of s as a T (no trailing characters).
  template <class T>
  static bool parse(const std::string& s, T& out) {
    std::istringstream in(s);
    T v{};
    in >> v;
    if (s.empty() || in.fail() || !in.eof()) return false;
    out = v;
    return true;
  }

 private:
  bool fail(int& exit_code, const std::string& message) const {
    std::fprintf(stderr, "%s: %s", program_.c_str(), message.c_str());
    exit_code = 2;
    return false;
  }

  std::string program_, usage_;
  std::vector<std::string> options_;
  std::map<std::string, std::string> values_;
};

}  // namespace segscale::bench
