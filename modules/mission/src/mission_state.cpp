// MissionCore::saveState / restoreState (issue #16 item 2: the planner's state on disk).
//
// Layout (this machine's byte order: the file resumes a mission on the robot that wrote it):
//   "ess-mission-state 1\n"
//   fingerprint: grid origin, resolution, size; start; seed, total_scans, pk_sps, strategy; the PK
//                plan's SPs
//   state:       position, heading, phase, PK progress and origins, parts, the outstanding action
//                (kind, target SP, leg), scans, skipped SPs, failed goals, decision times, path,
//                early return, stop reason, pending notes, the sampler's state
//   models:      the dynamic model (scan count, states zlib-compressed), the static model
//   FNV-1a 64 of all the bytes before it
#include "ess/mission/mission_core.hpp"

#include "ess/common/bytes.hpp"

#include <zlib.h>

#include <cstring>
#include <stdexcept>

namespace ess::mission {

namespace {

constexpr const char* kMagic = "ess-mission-state 1\n";

void putSp(ByteWriter& o, const ScanPosition& s) {
  o.pod<std::int32_t>(s.index);
  o.pod<std::int32_t>(static_cast<std::int32_t>(s.phase));
  o.xy(s.xy);
  o.pod(s.path_m);
  o.pod<std::uint64_t>(s.gain);
  o.pod(s.decision_s);
  o.pod<std::int32_t>(s.part);
}
constexpr std::size_t kSpBytes = 52;

ScanPosition getSp(ByteReader& in, const char* what) {
  ScanPosition s;
  s.index = in.pod<std::int32_t>(what);
  const auto ph = in.pod<std::int32_t>(what);
  if (ph < 0 || ph > static_cast<std::int32_t>(SpPhase::Revisit)) in.fail(std::string("bad SP phase in ") + what);
  s.phase = static_cast<SpPhase>(ph);
  s.xy = in.xy(what);
  s.path_m = in.pod<double>(what);
  s.gain = in.pod<std::uint64_t>(what);
  s.decision_s = in.pod<double>(what);
  s.part = in.pod<std::int32_t>(what);
  return s;
}

// The voxel states, zlib-compressed (level 1: fast; a grid is long runs of a few values).
void putStates(ByteWriter& o, const std::vector<std::uint8_t>& v) {
  o.count(v.size());
  uLongf n = compressBound(static_cast<uLong>(v.size()));
  std::string z(n, '\0');
  if (compress2(reinterpret_cast<Bytef*>(z.data()), &n, v.data(), static_cast<uLong>(v.size()), 1) != Z_OK)
    throw std::runtime_error("mission state: zlib could not compress the models");
  z.resize(n);
  o.str(z);
}

std::vector<std::uint8_t> getStates(ByteReader& in, std::size_t expected, const char* what) {
  const auto n = in.pod<std::uint64_t>(what);
  if (n != expected) in.fail(std::string(what) + " has " + std::to_string(n) + " voxels, the grid " + std::to_string(expected));
  const std::string z = in.str(what);
  std::vector<std::uint8_t> v(expected);
  uLongf got = static_cast<uLongf>(expected);
  if (uncompress(v.data(), &got, reinterpret_cast<const Bytef*>(z.data()), static_cast<uLong>(z.size())) != Z_OK || got != expected)
    in.fail(std::string(what) + " does not decompress");
  for (const std::uint8_t s : v)
    if (s > static_cast<std::uint8_t>(raycast::VoxelState::Unknown)) in.fail(std::string("a voxel of ") + what + " is not a state");
  return v;
}

template <class T>
std::int32_t asInt(T e) {
  return static_cast<std::int32_t>(e);
}

}  // namespace

std::string MissionCore::saveState() const {
  ByteWriter o;
  o.raw(kMagic);
  // Fingerprint.
  const auto& g = dyn_.geometry();
  for (int a = 0; a < 3; ++a) o.pod(g.origin[a]);
  o.pod(g.resolution);
  for (int a = 0; a < 3; ++a) o.pod<std::int32_t>(g.size[a]);
  o.xy(start_);
  o.pod<std::uint64_t>(cfg_.seed);
  o.pod<std::int32_t>(cfg_.total_scans);
  o.pod<std::int32_t>(cfg_.pk_sps);
  o.pod(asInt(cfg_.strategy));
  o.count(pk_plan_.size());
  for (const auto& s : pk_plan_) putSp(o, s);
  // State.
  o.xy(cur_);
  o.xy(heading_);
  o.pod(asInt(phase_));
  o.count(pk_next_);
  o.count(pk_origins_.size());
  for (const auto& v : pk_origins_)
    for (int a = 0; a < 3; ++a) o.pod(v[a]);
  o.count(parts_done_.size());
  for (auto d : parts_done_) o.pod(d);
  o.pod<std::int32_t>(current_part_);
  o.pod(asInt(await_));
  o.pod(asInt(goal_kind_));
  putSp(o, target_);
  o.count(leg_.cells.size());
  for (const auto& c : leg_.cells) {
    o.pod<std::int32_t>(c.x());
    o.pod<std::int32_t>(c.y());
  }
  o.count(leg_.xy.size());
  for (const auto& v : leg_.xy) o.xy(v);
  o.pod(leg_.resolution_m);
  o.pod(leg_.length_m);
  o.pod<std::uint8_t>(at_target_);
  o.count(scans_.size());
  for (const auto& s : scans_) putSp(o, s);
  o.count(skipped_.size());
  for (const auto& s : skipped_) {
    putSp(o, s.sp);
    o.str(s.reason);
    o.xy(s.stopped_xy);
  }
  o.count(failed_goals_.size());
  for (const auto& v : failed_goals_) o.xy(v);
  o.count(decisions_.size());
  for (double d : decisions_) o.pod(d);
  o.pod(path_m_);
  o.pod<std::uint8_t>(returned_early_);
  o.str(stop_reason_);
  o.count(notes_.size());
  for (const auto& n : notes_) o.str(n);
  o.str(rng_.state());
  // Models.
  o.count(dyn_.scanCount());
  putStates(o, dyn_.grid().data());
  putStates(o, stat_.data());
  o.pod(fnv1a64(o.bytes().data(), o.bytes().size()));
  return o.take();
}

void MissionCore::restoreState(const std::string& bytes) {
  const std::size_t magic = std::strlen(kMagic);
  if (bytes.compare(0, magic, kMagic) != 0) throw std::invalid_argument("mission state: not an ess-mission-state 1 file");
  if (bytes.size() < magic + 8) throw std::invalid_argument("mission state: cut short");
  std::uint64_t sum;
  std::memcpy(&sum, &bytes[bytes.size() - 8], 8);
  if (sum != fnv1a64(bytes.data(), bytes.size() - 8)) throw std::invalid_argument("mission state: bad checksum (damaged or cut short)");
  const std::string body = bytes.substr(0, bytes.size() - 8);
  ByteReader in(body, "mission state", magic);
  auto another = [](const std::string& what) { throw std::invalid_argument("mission state: another mission's (" + what + " differs)"); };
  // Fingerprint.
  const auto& g = dyn_.geometry();
  for (int a = 0; a < 3; ++a)
    if (in.pod<double>("grid") != g.origin[a]) another("the grid's origin");
  if (in.pod<double>("grid") != g.resolution) another("the grid's resolution");
  for (int a = 0; a < 3; ++a)
    if (in.pod<std::int32_t>("grid") != g.size[a]) another("the grid's size");
  if (in.xy("start") != start_) another("the start");
  if (in.pod<std::uint64_t>("seed") != cfg_.seed) another("the seed");
  if (in.pod<std::int32_t>("budget") != cfg_.total_scans) another("total_scans");
  if (in.pod<std::int32_t>("budget") != cfg_.pk_sps) another("pk_sps");
  if (in.pod<std::int32_t>("strategy") != asInt(cfg_.strategy)) another("the strategy");
  const std::size_t npk = in.count(1, "PK plan");
  if (npk != pk_plan_.size()) another("the PK plan");
  for (std::size_t k = 0; k < npk; ++k)
    if ((getSp(in, "PK plan").xy - pk_plan_[k].xy).norm() > 1e-9) another("the PK plan");
  // State, into locals first: the core is unchanged when anything is wrong.
  const Eigen::Vector2d cur = in.xy("position"), heading = in.xy("heading");
  const auto phase = in.pod<std::int32_t>("phase");
  if (phase < 0 || phase > asInt(MissionPhase::Done)) throw std::invalid_argument("mission state: bad phase");
  const std::size_t pk_next = in.count(0, "PK progress");
  if (pk_next > pk_plan_.size()) throw std::invalid_argument("mission state: bad PK progress");
  std::vector<Eigen::Vector3d> origins(in.count(24, "PK origins"));
  for (auto& v : origins)
    for (int a = 0; a < 3; ++a) v[a] = in.pod<double>("PK origins");
  std::vector<std::uint8_t> parts(in.count(1, "parts"));
  if (parts.size() != parts_done_.size()) another("the model division");
  for (auto& d : parts) d = in.pod<std::uint8_t>("parts");
  const auto part = in.pod<std::int32_t>("parts");
  const auto await = in.pod<std::int32_t>("action"), goal_kind = in.pod<std::int32_t>("action");
  if (await < 0 || await > asInt(Await::Scan) || goal_kind < 0 || goal_kind > asInt(GoalKind::FinalReturn))
    throw std::invalid_argument("mission state: bad outstanding action");
  const ScanPosition target = getSp(in, "target");
  PlannedPath leg;
  leg.cells.resize(in.count(8, "leg"));
  for (auto& c : leg.cells) {
    c.x() = in.pod<std::int32_t>("leg");
    c.y() = in.pod<std::int32_t>("leg");
  }
  leg.xy.resize(in.count(16, "leg"));
  for (auto& v : leg.xy) v = in.xy("leg");
  leg.resolution_m = in.pod<double>("leg");
  leg.length_m = in.pod<double>("leg");
  const bool at_target = in.pod<std::uint8_t>("action") != 0;
  std::vector<ScanPosition> scans(in.count(kSpBytes, "scans"));
  for (auto& s : scans) s = getSp(in, "scans");
  std::vector<SkippedPosition> skipped(in.count(kSpBytes + 24, "skipped SPs"));
  for (auto& s : skipped) {
    s.sp = getSp(in, "skipped SPs");
    s.reason = in.str("skipped SPs");
    s.stopped_xy = in.xy("skipped SPs");
  }
  std::vector<Eigen::Vector2d> failed(in.count(16, "failed goals"));
  for (auto& v : failed) v = in.xy("failed goals");
  std::vector<double> decisions(in.count(8, "decision times"));
  for (auto& d : decisions) d = in.pod<double>("decision times");
  const double path_m = in.pod<double>("path");
  const bool returned_early = in.pod<std::uint8_t>("path") != 0;
  std::string stop_reason = in.str("stop reason");
  std::vector<std::string> notes(in.count(8, "notes"));
  for (auto& n : notes) n = in.str("notes");
  Rng rng(0);
  if (!rng.setState(in.str("sampler"))) throw std::invalid_argument("mission state: bad sampler state");
  const std::size_t dyn_scans = in.count(0, "dynamic model");
  auto dyn = getStates(in, dyn_.grid().data().size(), "the dynamic model");
  auto stat = getStates(in, stat_.data().size(), "the static model");
  if (in.left() != 0) in.fail(std::to_string(in.left()) + " bytes too many");
  // Commit.
  dyn_.restore(std::move(dyn), dyn_scans);
  stat_.data() = std::move(stat);
  cur_ = cur;
  heading_ = heading;
  phase_ = static_cast<MissionPhase>(phase);
  pk_next_ = pk_next;
  pk_origins_ = std::move(origins);
  parts_done_ = std::move(parts);
  current_part_ = part;
  await_ = static_cast<Await>(await);
  goal_kind_ = static_cast<GoalKind>(goal_kind);
  target_ = target;
  leg_ = std::move(leg);
  at_target_ = at_target;
  scans_ = std::move(scans);
  skipped_ = std::move(skipped);
  failed_goals_ = std::move(failed);
  decisions_ = std::move(decisions);
  path_m_ = path_m;
  returned_early_ = returned_early;
  stop_reason_ = std::move(stop_reason);
  notes_ = std::move(notes);
  rng_ = rng;
}

}  // namespace ess::mission
