// ess-replay: replays a recorded mission (datasets/replay/<name>/) through ess-slam's core and
// ess-planner's node in lockstep (no network) and compares the outputs with the golden ones; trims
// a recording into a dataset's log (the job is ess::replay).
#include "ess/replay/replay.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"

#include <iostream>

namespace {
const char* kUsage = R"(usage: ess-replay check DATASET_DIR [--out FILE] [--params FILE] [--mission-params FILE]
       ess-replay run DATASET_DIR --out FILE [--params FILE] [--mission-params FILE]
       ess-replay compare GOLDEN.json OUTPUT.json [--dataset DATASET_DIR]
       ess-replay trim OUT.lcm IN.lcm [IN.1.lcm ...] [--channels REGEX] [--lidar-every N]
       ess-replay --print-params DATASET_DIR

A replay dataset (docs/replay.md) is a recorded mission: DATASET_DIR/dataset.ini names its LCM
log, its parameter files (over the repository's params/) and its golden outputs. `run` feeds the
log, in log order over one memq:// bus (no network, no clock), into ess-slam's localization and
ess-planner's node: the recorded LOCALIZATION_POSE and NEXT_SP_REPLY are left out (the replayed
ones answer), GROUND_TRUTH_POSE goes to the evaluation only. It writes the outputs (trajectory,
SP choices, map statistics) as JSON. `check` runs it and compares with the golden outputs within
the dataset's [tolerances]: every difference is one readable line. `trim` cuts a recording down:
the channels matching REGEX (default all), every N-th LIDAR_SCAN (default 1: all).
scripts/replay-record re-records a dataset and refreshes its golden outputs.
  --out FILE             where the outputs go (check: optional)
  --params FILE          the processes' parameters instead of the dataset's
  --mission-params FILE  the mission's parameters instead of the dataset's
  --dataset DIR          compare: the tolerances of this dataset (default: the defaults)
  --print-params         dataset.ini's keys with their units, defaults and meanings
Exit status: 0 same (or done), 1 differences or error, 2 usage.
)";

void write(const std::string& path, const ess::Json& j) {
  if (!path.empty()) ess::io::writeFileAtomic(path, j.dump(1) + "\n");
}
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params"}, {"out", "params", "mission-params", "dataset", "channels", "lidar-every"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const auto& pos = a.positional();
    if (a.flag("print-params")) {
      if (pos.size() != 1) throw ess::UsageError("--print-params DATASET_DIR");
      std::cout << ess::replay::printDataset(pos[0]);
      return 0;
    }
    if (pos.empty()) throw ess::UsageError("a command is needed: check, run, compare or trim");
    const std::string cmd = pos[0];
    if (cmd == "run" || cmd == "check") {
      if (pos.size() != 2) throw ess::UsageError(cmd + " DATASET_DIR");
      if (cmd == "run" && !a.has("out")) throw ess::UsageError("run needs --out FILE");
      const auto d = ess::replay::readDataset(pos[1]);
      ess::replay::ReplayOptions o;
      o.nodes_params = a.get("params", "");
      o.ess_params = a.get("mission-params", "");
      const auto out = ess::replay::runReplay(d, o);
      write(a.get("out", ""), out);
      if (cmd == "run") return 0;
      const auto diffs = ess::replay::compareReplay(ess::Json::parse(ess::io::readFile(d.golden)), out, d);
      for (const auto& line : diffs) std::cout << d.name << ": " << line << "\n";
      std::cout << d.name << ": " << (diffs.empty() ? "the same as " : std::to_string(diffs.size()) + " differences from ") << d.golden
                << " (" << out.at("planner").at("sps").size() << " SPs, " << out.at("slam").at("poses").get<long>() << " poses)\n";
      return diffs.empty() ? 0 : 1;
    }
    if (cmd == "compare") {
      if (pos.size() != 3) throw ess::UsageError("compare GOLDEN.json OUTPUT.json");
      const ess::replay::Dataset d = a.has("dataset") ? ess::replay::readDataset(a.get("dataset", "")) : ess::replay::Dataset{};
      const auto diffs = ess::replay::compareReplay(ess::Json::parse(ess::io::readFile(pos[1])), ess::Json::parse(ess::io::readFile(pos[2])), d);
      for (const auto& line : diffs) std::cout << line << "\n";
      std::cout << (diffs.empty() ? "the same" : std::to_string(diffs.size()) + " differences") << "\n";
      return diffs.empty() ? 0 : 1;
    }
    if (cmd == "trim") {
      if (pos.size() < 3) throw ess::UsageError("trim OUT.lcm IN.lcm [IN.1.lcm ...]");
      ess::replay::TrimOptions o;
      o.channels = a.get("channels", ".*");
      o.lidar_every = static_cast<int>(a.number("lidar-every", 1.0));
      const auto r = ess::replay::trimLog(std::vector<std::string>(pos.begin() + 2, pos.end()), pos[1], o);
      std::cout << pos[1] << ": " << r.events_out << " of " << r.events_in << " events (LIDAR_SCAN " << r.lidar_out << " of " << r.lidar_in
                << "), " << r.bytes_out << " bytes\n";
      return 0;
    }
    throw ess::UsageError("unknown command '" + cmd + "'");
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-replay: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-replay: ", e.what());
    return 1;
  }
}
