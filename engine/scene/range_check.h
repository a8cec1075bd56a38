// Small helpers shared by the scene validators: each range check appends one Problem naming the
// field, the offending value and the allowed range, so messages read the same everywhere.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "engine/core/status.h"

namespace segscale {

enum class Bound { kOpen, kClosed };

class RangeChecker {
 public:
  explicit RangeChecker(std::vector<Problem>& out) : out_(out) {}

  // Checks lo (<|<=) value (<|<=) hi; an infinite bound means unbounded on that side.
  bool check(const std::string& field, double value, double lo, Bound lo_kind, double hi,
             Bound hi_kind, const std::string& unit = "") const;
  bool positive(const std::string& field, double value, double hi, const std::string& unit) const {
    return check(field, value, 0, Bound::kOpen, hi, Bound::kClosed, unit);
  }
  bool non_negative(const std::string& field, double value, double hi,
                    const std::string& unit) const {
    return check(field, value, 0, Bound::kClosed, hi, Bound::kClosed, unit);
  }
  void fail(const std::string& field, double value, const std::string& allowed,
            const std::string& why) const;

 private:
  std::vector<Problem>& out_;
};

}  // namespace segscale
