#include "ess/nodes/faults.hpp"

#include "ess/common/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace ess::nodes {
namespace {

// "CHANNEL:A[:B]" split at the colons; throws naming `key` when the word has another shape.
std::vector<std::string> fieldsOf(const std::string& word, const std::string& key, std::size_t n) {
  std::vector<std::string> out;
  std::size_t b = 0;
  for (;;) {
    const auto c = word.find(':', b);
    out.push_back(word.substr(b, c == std::string::npos ? std::string::npos : c - b));
    if (c == std::string::npos) break;
    b = c + 1;
  }
  const char* shape = key == "block" ? "X:Y:SIZE_M:START_S" : key == "move_marker" ? "ID:DX_M:DY_M"
                      : n == 2 ? "CHANNEL:FRACTION" : "CHANNEL:START_S:DURATION_S";
  if (out.size() != n || out[0].empty()) throw std::invalid_argument(key + ": '" + word + "' is not " + shape);
  return out;
}

double numberOf(const std::string& text, const std::string& key, const std::string& word) {
  std::size_t used = 0;
  double v = NAN;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v)) throw std::invalid_argument(key + ": '" + word + "': '" + text + "' is not a number");
  return v;
}

std::map<std::string, double> fractions(const std::vector<std::string>& words, const std::string& key) {
  std::map<std::string, double> m;
  for (const auto& w : words) {
    const auto f = fieldsOf(w, key, 2);
    const double p = numberOf(f[1], key, w);
    if (!(p >= 0 && p <= 1)) throw std::invalid_argument(key + ": '" + w + "': the fraction must be in [0, 1]");
    if (!m.emplace(f[0], p).second) throw std::invalid_argument(key + ": channel " + f[0] + " is given twice");
  }
  return m;
}

bool isExempt(const FaultConfig& f, const std::string& channel) {
  return std::find(f.exempt.begin(), f.exempt.end(), channel) != f.exempt.end();
}

}  // namespace

bool FaultConfig::any() const {
  return drop > 0 || delay > 0 || !drop_channels.empty() || !delay_channels.empty() || !blackout.empty() || scan_fail > 0 ||
         kill_period_s > 0 || !block.empty() || !move_marker.empty();
}

void FaultConfig::checkValid() const {
  auto frac = [](double v, const char* k) {
    if (!(v >= 0 && v <= 1)) throw std::invalid_argument(std::string(k) + " must be in [0, 1]");
  };
  frac(drop, "drop");
  frac(delay, "delay");
  frac(scan_fail, "scan_fail");
  if (!(delay_ms >= 0) || !std::isfinite(delay_ms)) throw std::invalid_argument("delay_ms must be >= 0");
  if (!(kill_period_s >= 0) || !std::isfinite(kill_period_s)) throw std::invalid_argument("kill_period_s must be >= 0");
  fractions(drop_channels, "drop_channels");
  fractions(delay_channels, "delay_channels");
  blackouts();
  obstacles();
  markerMoves();
}

double FaultConfig::dropOn(const std::string& channel) const {
  if (isExempt(*this, channel)) return 0;
  const auto m = fractions(drop_channels, "drop_channels");
  const auto it = m.find(channel);
  return it == m.end() ? drop : it->second;
}

double FaultConfig::delayOn(const std::string& channel) const {
  if (isExempt(*this, channel)) return 0;
  const auto m = fractions(delay_channels, "delay_channels");
  const auto it = m.find(channel);
  return it == m.end() ? delay : it->second;
}

std::vector<FaultConfig::Window> FaultConfig::blackouts() const {
  std::vector<Window> out;
  for (const auto& w : blackout) {
    const auto f = fieldsOf(w, "blackout", 3);
    Window b{f[0], numberOf(f[1], "blackout", w), numberOf(f[2], "blackout", w)};
    if (b.start_s < 0 || !(b.duration_s > 0)) throw std::invalid_argument("blackout: '" + w + "': START_S >= 0 and DURATION_S > 0");
    out.push_back(b);
  }
  return out;
}

void declare(params::Schema& s, FaultConfig& f) {
  s.section("faults",
            "Fault injection (docs/deploy.md): nothing is injected unless asked. Each process loses or holds the "
            "messages it receives; ess-launch kills processes at random simulated times.");
  s.number("drop", f.drop, "fraction", params::fraction(), "messages lost on every channel (each receiver draws its own)");
  s.words("drop_channels", f.drop_channels, "CHANNEL:FRACTION words: a channel's own loss instead of drop");
  s.number("delay", f.delay, "fraction", params::fraction(), "messages held back (delivered delay_ms later, out of order)");
  s.number("delay_ms", f.delay_ms, "ms", params::nonNegative(), "how long a held message is held (wall time)");
  s.words("delay_channels", f.delay_channels, "CHANNEL:FRACTION words: a channel's own delay fraction instead of delay");
  s.words("exempt", f.exempt,
          "channels never dropped nor delayed (the simulation's clock: a field deployment has none; a lost lockstep "
          "tick only costs wall time)");
  s.words("blackout", f.blackout,
          "CHANNEL:START_S:DURATION_S words: every message of CHANNEL lost in that window of simulated time (a lost "
          "pose: LOCALIZATION_POSE:60:10)");
  s.number("scan_fail", f.scan_fail, "fraction", params::fraction(), "terrestrial scans the Leica fails (SIM_FAILED, no file)");
  s.words("block", f.block,
          "X:Y:SIZE_M:START_S words: a blocked path, a box SIZE_M wide and 1.5 m high at (X, Y) of the simulated hall from "
          "simulated START_S on (ess-husky collides with it, the LiDAR sees it; the twin has none)");
  s.words("move_marker", f.move_marker,
          "ID:DX_M:DY_M words: a marker that moved, drawn by the renderer that far from where the marker file (the "
          "localization's map) says");
  s.number("kill_period_s", f.kill_period_s, "s", params::nonNegative(),
           "ess-launch sends SIGKILL to one process at a random simulated time within every such period (0: never)");
  s.words("kill_processes", f.kill_processes, "the processes ess-launch may kill (empty: every process with a heartbeat)");
  s.count("seed", f.seed, "", "the faults' random draws (each child gets one derived from it)");
  s.check([&f] { f.checkValid(); });
}

std::string formatFaults(const FaultConfig& f) {
  FaultConfig copy = f;
  params::Schema s;
  declare(s, copy);
  return s.print();
}

std::vector<FaultConfig::Obstacle> FaultConfig::obstacles() const {
  std::vector<Obstacle> out;
  for (const auto& w : block) {
    const auto f = fieldsOf(w, "block", 4);
    Obstacle o;
    o.x_m = numberOf(f[0], "block", w);
    o.y_m = numberOf(f[1], "block", w);
    o.size_m = numberOf(f[2], "block", w);
    o.start_s = numberOf(f[3], "block", w);
    if (!(o.size_m > 0) || o.start_s < 0) throw std::invalid_argument("block: '" + w + "': SIZE_M > 0 and START_S >= 0");
    out.push_back(o);
  }
  return out;
}

std::vector<FaultConfig::MarkerMove> FaultConfig::markerMoves() const {
  std::vector<MarkerMove> out;
  for (const auto& w : move_marker) {
    const auto f = fieldsOf(w, "move_marker", 3);
    MarkerMove m;
    const double id = numberOf(f[0], "move_marker", w);
    if (id < 0 || id != std::floor(id) || id > 1e6) throw std::invalid_argument("move_marker: '" + w + "': ID is a tag id (0, 1, ...)");
    m.id = static_cast<int>(id);
    m.dx_m = numberOf(f[1], "move_marker", w);
    m.dy_m = numberOf(f[2], "move_marker", w);
    for (const auto& o : out)
      if (o.id == m.id) throw std::invalid_argument("move_marker: marker " + f[0] + " is given twice");
    out.push_back(m);
  }
  return out;
}

FaultConfig parseFaults(const std::string& text, const std::string& where) {
  FaultConfig f;
  params::Schema s;
  declare(s, f);
  const auto doc = params::Document::parse(text, where);
  s.apply(doc);
  doc.rejectUnused(s.known());
  return f;
}

FaultConfig faultsFromEnv() {
  const char* e = std::getenv("ESS_FAULTS");
  if (!e || !*e) return {};
  return parseFaults(e, "ESS_FAULTS");
}

FaultInjector::FaultInjector(FaultConfig cfg)
    : cfg_(std::move(cfg)), drop_(fractions(cfg_.drop_channels, "drop_channels")),
      delay_(fractions(cfg_.delay_channels, "delay_channels")), windows_(cfg_.blackouts()), rng_(cfg_.seed) {
  cfg_.checkValid();
}

bool FaultInjector::draw(double p) {
  if (p <= 0) return false;
  // 53 random bits as a double in [0, 1): the same on every platform (unlike the distributions).
  const double u = static_cast<double>(rng_() >> 11) * 0x1.0p-53;
  return u < p;
}

FaultInjector::Verdict FaultInjector::decide(const std::string& channel, double mission_s) {
  Counts& c = counts_[channel];
  ++c.received;
  if (isExempt(cfg_, channel)) return Verdict::Deliver;
  for (const auto& w : windows_)
    if (w.channel == channel && mission_s >= w.start_s && mission_s < w.start_s + w.duration_s) {
      ++c.blacked_out;
      return Verdict::Drop;
    }
  const auto d = drop_.find(channel);
  if (draw(d == drop_.end() ? cfg_.drop : d->second)) {
    ++c.dropped;
    return Verdict::Drop;
  }
  const auto h = delay_.find(channel);
  if (draw(h == delay_.end() ? cfg_.delay : h->second)) {
    ++c.delayed;
    return Verdict::Delay;
  }
  return Verdict::Deliver;
}

bool FaultInjector::scanFails() {
  const bool f = draw(cfg_.scan_fail);
  counts_["(scans)"].scans_failed += f;
  return f;
}

void FaultInjector::worldEvent(const std::string& what, double sim_s, const std::string& detail) {
  Counts& c = counts_["(world)"];
  if (what == "obstacle") ++c.obstacles_placed;
  if (what == "marker") ++c.markers_moved;
  std::ostringstream e;
  std::string d;
  for (char ch : detail) d += (ch == '"' || ch == '\\') ? '\'' : ch;
  e << "{\"what\": \"" << what << "\", \"sim_s\": " << sim_s << ", \"detail\": \"" << d << "\"}";
  events_.push_back(e.str());
}

FaultInjector::Counts FaultInjector::total() const {
  Counts t;
  for (const auto& [ch, c] : counts_) {
    t.received += c.received;
    t.dropped += c.dropped;
    t.delayed += c.delayed;
    t.blacked_out += c.blacked_out;
    t.scans_failed += c.scans_failed;
    t.obstacles_placed += c.obstacles_placed;
    t.markers_moved += c.markers_moved;
  }
  return t;
}

std::string FaultInjector::summary() const {
  const Counts t = total();
  std::ostringstream s;
  s << "dropped " << t.dropped << ", delayed " << t.delayed << ", blacked out " << t.blacked_out << " of " << t.received
    << " messages received";
  if (t.scans_failed) s << ", " << t.scans_failed << " scans failed";
  if (t.obstacles_placed) s << ", " << t.obstacles_placed << " obstacles placed";
  if (t.markers_moved) s << ", " << t.markers_moved << " markers moved";
  return s.str();
}

std::string FaultInjector::json(const std::string& process) const {
  auto obj = [](const Counts& c) {
    std::ostringstream s;
    s << "{\"received\": " << c.received << ", \"dropped\": " << c.dropped << ", \"delayed\": " << c.delayed
      << ", \"blacked_out\": " << c.blacked_out << ", \"scans_failed\": " << c.scans_failed
      << ", \"obstacles_placed\": " << c.obstacles_placed << ", \"markers_moved\": " << c.markers_moved << "}";
    return s.str();
  };
  std::ostringstream s;
  s << "{\"process\": \"" << process << "\", \"seed\": " << cfg_.seed << ", \"total\": " << obj(total()) << ", \"channels\": {";
  bool first = true;
  for (const auto& [ch, c] : counts_) {
    s << (first ? "" : ", ") << "\"" << ch << "\": " << obj(c);
    first = false;
  }
  s << "}, \"events\": [";
  for (std::size_t i = 0; i < events_.size(); ++i) s << (i ? ", " : "") << events_[i];
  s << "]}\n";
  return s.str();
}

KillSchedule::KillSchedule(double period_s, std::uint64_t seed) : period_s_(period_s), rng_(seed) {
  if (!(period_s > 0)) throw std::invalid_argument("KillSchedule: the period must be > 0");
  next_s_ = static_cast<double>(rng_() >> 11) * 0x1.0p-53 * period_s_;
}

std::size_t KillSchedule::fire(std::size_t n) {
  const std::size_t pick = n == 0 ? 0 : static_cast<std::size_t>(rng_() % n);
  ++period_;
  next_s_ = period_s_ * (period_ + static_cast<double>(rng_() >> 11) * 0x1.0p-53);
  return pick;
}

std::uint64_t deriveSeed(std::uint64_t seed, const std::string& name, int start) {
  std::uint64_t h = 1469598103934665603ULL ^ seed;
  auto mix = [&h](std::uint8_t b) {
    h ^= b;
    h *= 1099511628211ULL;
  };
  for (unsigned char c : name) mix(c);
  for (int i = 0; i < 4; ++i) mix(static_cast<std::uint8_t>(start >> (8 * i)));
  for (int i = 0; i < 8; ++i) mix(static_cast<std::uint8_t>(seed >> (8 * i)));
  return h;
}

}  // namespace ess::nodes
