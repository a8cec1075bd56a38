#include "engine/scene/range_check.h"

namespace segscale {

bool RangeChecker::check(const std::string& field, double value, double lo, Bound lo_kind,
                         double hi, Bound hi_kind, const std::string& unit) const {
  const bool lo_ok = std::isinf(lo) || (lo_kind == Bound::kOpen ? value > lo : value >= lo);
  const bool hi_ok = std::isinf(hi) || (hi_kind == Bound::kOpen ? value < hi : value <= hi);
  if (std::isfinite(value) && lo_ok && hi_ok) return true;
  std::string allowed = std::string(lo_kind == Bound::kOpen ? "(" : "[") +
                        (std::isinf(lo) ? "-inf" : format_number(lo)) + ", " +
                        (std::isinf(hi) ? "inf" : format_number(hi)) +
                        (hi_kind == Bound::kOpen ? ")" : "]");
  if (!unit.empty()) allowed += " " + unit;
  out_.push_back(
      {field, format_number(value), allowed,
       field + " = " + format_number(value) + " is outside the allowed range " + allowed});
  return false;
}

void RangeChecker::fail(const std::string& field, double value, const std::string& allowed,
                        const std::string& why) const {
  out_.push_back(
      {field, format_number(value), allowed,
       field + " = " + format_number(value) + ": " + why + " (allowed: " + allowed + ")"});
}

}  // namespace segscale
