#include "ess/mission/config.hpp"

#include <stdexcept>

namespace ess::mission {

Strategy parseStrategy(const std::string& s) {
  if (s == "ess_pk") return Strategy::EssWithPk;
  if (s == "ess_nopk") return Strategy::EssWithoutPk;
  if (s == "frontier") return Strategy::Frontier;
  throw std::invalid_argument("unknown strategy '" + s + "' (expected ess_pk, ess_nopk or frontier)");
}

const char* toString(Strategy s) {
  return s == Strategy::EssWithPk ? "ess_pk" : s == Strategy::EssWithoutPk ? "ess_nopk" : "frontier";
}

void MissionConfig::checkValid() const {
  nbs.checkValid();
  if (total_scans < 1) throw std::invalid_argument("offline: total_scans must be >= 1");
  if (pk_sps < 1) throw std::invalid_argument("offline: pk_sps must be >= 1");
  if (time_budget_s < 0) throw std::invalid_argument("offline: time_budget_s must be >= 0");
  if (!(robot_speed_mps > 0)) throw std::invalid_argument("offline: robot_speed_mps must be positive");
  if (scan_duration_s < 0) throw std::invalid_argument("offline: scan_duration_s must be >= 0");
}

}  // namespace ess::mission
