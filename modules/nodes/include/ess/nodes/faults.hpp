#pragma once
// Fault injection (issue #16 item 3): what a deployment's [faults] section (or ess-launch
// --fault) asks of every process. The launcher gives each child its share as ESS_FAULTS (the
// same INI text, with the child's own seed); every Bus then drops or delays the messages it
// receives, blacks out channels for a window of mission time, and the Leica fails scans. The
// launcher itself kills processes at random times. No fault is ever injected without it being
// asked for: an absent or empty section injects nothing.
//
// Faults act at the receiver, as UDP multicast loses packets: each subscriber of a channel loses
// its own. The simulation's own clock channels (SIM_CLOCK, SIM_ACK) are exempt by default: a
// field deployment has none, and a lost lockstep tick only costs wall time (it is sent again).

#include "ess/common/params.hpp"

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace ess::nodes {

struct FaultConfig {
  double drop = 0;                          ///< fraction of the messages received on each channel that are lost
  std::vector<std::string> drop_channels;   ///< CHANNEL:FRACTION words overriding `drop` for a channel
  double delay = 0;                         ///< fraction of the messages received that are held back
  double delay_ms = 200;                    ///< how long a held message is held (wall ms)
  std::vector<std::string> delay_channels;  ///< CHANNEL:FRACTION words overriding `delay`
  std::vector<std::string> exempt = {"SIM_CLOCK", "SIM_ACK"};  ///< channels never dropped nor delayed
  std::vector<std::string> blackout;        ///< CHANNEL:START_S:DURATION_S: every message lost in that window of mission time
  double scan_fail = 0;                     ///< fraction of the terrestrial scans the Leica fails (SIM_FAILED)
  /// X:Y:SIZE_M:START_S words: a box obstacle SIZE_M x SIZE_M, 1.5 m high, centred at (X, Y) of the
  /// simulated hall from simulated START_S on (a blocked path): ess-husky collides with it, the
  /// renderer's LiDAR sees it; the twin (the planner's prior, the navigation's extent) has none.
  std::vector<std::string> block;
  /// ID:DX_M:DY_M words: the renderer draws marker ID that far from where the marker file says (a
  /// marker that moved since the survey); the localization's marker map is the file's.
  std::vector<std::string> move_marker;
  double kill_period_s = 0;                 ///< ess-launch: one SIGKILL at a random time in every such period of simulated time (0: none)
  std::vector<std::string> kill_processes;  ///< ess-launch: the processes it may kill (empty: every process with a heartbeat)
  std::uint64_t seed = 1;                   ///< the faults' random draws (the launcher derives each child's)

  /// Something is injected at all.
  bool any() const;
  /// Throws std::invalid_argument naming the key on a malformed word (an unknown form, a
  /// fraction outside [0, 1], a negative time).
  void checkValid() const;
  /// The fraction dropped / delayed on `channel` (its override, else the default; 0 when exempt).
  double dropOn(const std::string& channel) const;
  double delayOn(const std::string& channel) const;
  struct Window {
    std::string channel;
    double start_s = 0, duration_s = 0;
  };
  std::vector<Window> blackouts() const;
  struct Obstacle {
    double x_m = 0, y_m = 0, size_m = 0, start_s = 0;
    double height_m = 1.5;
  };
  std::vector<Obstacle> obstacles() const;
  struct MarkerMove {
    int id = 0;
    double dx_m = 0, dy_m = 0;
  };
  std::vector<MarkerMove> markerMoves() const;
};

/// [faults] declared once: the deployment file's section and the ESS_FAULTS text.
void declare(params::Schema& s, FaultConfig& f);
/// The INI text of `f` (a [faults] section): what ESS_FAULTS holds.
std::string formatFaults(const FaultConfig& f);
/// Parses ESS_FAULTS-style text (`where` names it in errors); throws ess::ParseError.
FaultConfig parseFaults(const std::string& text, const std::string& where);
/// The faults of this process: ESS_FAULTS when set (a malformed one throws ParseError naming
/// ESS_FAULTS), else none.
FaultConfig faultsFromEnv();

/// One process's injector: decides the fate of every message it receives, with its own seeded
/// random draws, and counts what it did per channel.
class FaultInjector {
 public:
  explicit FaultInjector(FaultConfig cfg);
  enum class Verdict { Deliver, Drop, Delay };
  /// The fate of one message received on `channel` at mission time `mission_s`.
  Verdict decide(const std::string& channel, double mission_s);
  std::int64_t delayUs() const { return static_cast<std::int64_t>(cfg_.delay_ms * 1000); }
  /// One draw for a scan: true when it is to fail.
  bool scanFails();
  const FaultConfig& config() const { return cfg_; }

  struct Counts {
    std::uint64_t received = 0, dropped = 0, delayed = 0, blacked_out = 0, scans_failed = 0;
    std::uint64_t obstacles_placed = 0, markers_moved = 0;  ///< the world's faults ("(world)")
  };
  /// A fault of the simulated world took effect (`what`, "obstacle" or "marker", at simulated
  /// `sim_s`): counted, and listed with `detail` in the JSON's events.
  void worldEvent(const std::string& what, double sim_s, const std::string& detail);
  const std::map<std::string, Counts>& counts() const { return counts_; }
  Counts total() const;
  /// "dropped D, delayed H, blacked out B of N messages (worst: CHANNEL d/n)".
  std::string summary() const;
  /// The counts as JSON (per channel and in all).
  std::string json(const std::string& process) const;

 private:
  bool draw(double p);
  FaultConfig cfg_;
  std::map<std::string, double> drop_, delay_;
  std::vector<FaultConfig::Window> windows_;
  std::mt19937_64 rng_;
  std::map<std::string, Counts> counts_;
  std::vector<std::string> events_;  ///< JSON objects
};

/// The random kill times of ess-launch: one at a uniformly random time within each period of
/// `period_s` simulated seconds, drawn from `seed` (the same seed, the same times).
class KillSchedule {
 public:
  KillSchedule(double period_s, std::uint64_t seed);
  /// The simulated time of the next kill.
  double next() const { return next_s_; }
  /// Moves to the next period's kill; returns the pick among `n` candidates (a uniform draw).
  std::size_t fire(std::size_t n);

 private:
  double period_s_, next_s_ = 0;
  int period_ = 0;
  std::mt19937_64 rng_;
};

/// A seed derived from `seed` for `name`'s `start`-th start (FNV-1a mixing; stable everywhere).
std::uint64_t deriveSeed(std::uint64_t seed, const std::string& name, int start);

}  // namespace ess::nodes
