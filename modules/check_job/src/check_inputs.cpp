// Input files of the check job: scans, ground truth, the true layout (evaluation only).
#include "ess/check_job/check_inputs.hpp"

#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/io/fs.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::checkjob {
namespace {

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string w;
  while (std::getline(ss, w, ',')) f.push_back(w);
  return f;
}

// One data row of ground_truth.csv (after the header).
std::pair<std::string, check::TruthOffset> parseTruthRow(const std::vector<std::string>& f, const std::string& path,
                                                         int ln) {
  if (f.size() != 6) throw ParseError(path, ln, "expected 6 columns, found " + std::to_string(f.size()));
  check::TruthOffset t;
  double* v[4] = {&t.dx_m, &t.dy_m, &t.dz_m, &t.dyaw_rad};
  const char* col[4] = {"dx_m", "dy_m", "dz_m", "dyaw_rad"};
  for (int k = 0; k < 4; ++k) {
    char* end = nullptr;
    *v[k] = std::strtod(f[k + 1].c_str(), &end);
    if (f[k + 1].empty() || *end != '\0' || !std::isfinite(*v[k]))
      throw ParseError(path, ln, std::string("column ") + col[k] + ": '" + f[k + 1] + "' is not a number");
  }
  if (f[5] != "yes" && f[5] != "no") throw ParseError(path, ln, "column shifted: '" + f[5] + "' is not yes or no");
  t.shifted = f[5] == "yes";
  if (f[0].empty()) throw ParseError(path, ln, "empty name");
  return {f[0], t};
}

}  // namespace

TruthMap readGroundTruth(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open the ground truth");
  TruthMap out;
  std::string line;
  int ln = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto f = splitCsv(line);
    if (!header) {
      if (f.size() < 6 || f[0] != "name" || f[1] != "dx_m" || f[2] != "dy_m")
        throw ParseError(path, ln, "expected the header name,dx_m,dy_m,dz_m,dyaw_rad,shifted");
      header = true;
      continue;
    }
    auto row = parseTruthRow(f, path, ln);
    if (!out.emplace(row).second) throw ParseError(path, ln, "duplicate name '" + row.first + "'");
  }
  if (!header) throw ParseError(path, 0, "empty ground truth (no header)");
  return out;
}

std::vector<std::string> listScans(const std::string& run_dir) {
  if (!fs::is_directory(run_dir)) throw IoError(run_dir + ": not a directory");
  const std::string dir = fs::is_directory(run_dir + "/scans") ? run_dir + "/scans" : run_dir;
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const auto ext = e.path().extension().string();
    if (ext == ".ply" || ext == ".pcd") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) throw IoError(run_dir + ": no scans (expected scans/*.pcd)");
  return out;
}

RunScans resolveRunScans(const std::string& run_dir, std::vector<std::string> files, const std::string& poses_file,
                         bool use_estimated) {
  RunScans R;
  R.run_dir = run_dir;
  R.poses_file = poses_file;
  if (R.poses_file.empty() && fs::is_regular_file(run_dir + "/registration/poses.csv"))
    R.poses_file = run_dir + "/registration/poses.csv";
  std::map<std::string, io::ScanPoseRow> poses;
  if (!R.poses_file.empty())
    for (auto& row : io::readScanPoses(R.poses_file)) poses[row.scan] = row;
  // Every header first: a bad scan, or scans of different scanners, fail before any data is read.
  std::vector<io::ScanHeader> headers;
  const std::vector<std::string> same = {"sensor", "h_res_deg", "v_res_deg"};
  auto metaOf = [](const io::ScanHeader& h, const std::string& k) { return h.meta.count(k) ? h.meta.at(k) : "?"; };
  for (const auto& f : files) {
    headers.push_back(io::readScanHeader(f));
    const auto& h = headers.back(), &h0 = headers.front();
    if (h.rows != h0.rows || h.cols != h0.cols)
      throw ParseError(f, 0, "a " + std::to_string(h.rows) + " x " + std::to_string(h.cols) + " grid beside the " +
                                 std::to_string(h0.rows) + " x " + std::to_string(h0.cols) + " of " + files.front() +
                                 ": scans of different scanners are not mixed");
    for (const auto& k : same)
      if (metaOf(h, k) != metaOf(h0, k))
        throw ParseError(f, 0, "meta " + k + " '" + metaOf(h, k) + "' differs from " + files.front() + "'s '" + metaOf(h0, k) +
                                   "': scans of different scanners are not mixed");
  }
  std::vector<std::string> refused;
  for (std::size_t k = 0; k < files.size(); ++k) {
    const std::string name = fs::path(files[k]).filename().string();
    ScanInput in;
    in.path = files[k];
    const auto it = poses.find(name);
    if (it != poses.end()) {
      if (!it->second.registered) {
        R.failed.push_back(name);
        continue;
      }
      in.pose = it->second.pose;
      in.source = io::PoseKind::Registered;
      poses.erase(it);
    } else {
      in.pose = headers[k].pose;
      in.source = headers[k].pose_kind;
      if (in.source == io::PoseKind::Estimated && !use_estimated) {
        refused.push_back(name);
        continue;
      }
    }
    ++(in.source == io::PoseKind::Registered ? R.registered : in.source == io::PoseKind::Estimated ? R.estimated : R.ground_truth);
    R.scans.push_back(in);
  }
  if (!refused.empty())
    throw ParseError(files.front(), 0,
                     std::to_string(refused.size()) + " scan(s) of " + run_dir + " carry only an unregistered estimated pose (" +
                         refused.front() + (refused.size() > 1 ? ", ..." : "") + ")" +
                         (R.poses_file.empty() ? std::string(" and there is no registration/poses.csv")
                                               : " and " + R.poses_file + " does not name them") +
                         ": register the scans (ess-register), give --poses FILE, or check on the estimated poses with "
                         "--use-estimated-poses (the report then says so)");
  for (const auto& [name, row] : poses)
    R.notes.push_back(R.poses_file + ":" + std::to_string(row.line) + " names " + name + ", which is not among the scans");
  if (!R.failed.empty()) {
    std::string l;
    for (const auto& f : R.failed) l += (l.empty() ? "" : ", ") + f;
    R.notes.push_back(std::to_string(R.failed.size()) + " scan(s) left out: their registration failed (" + l + ")");
  }
  if (R.ground_truth > 0)
    R.notes.push_back(std::to_string(R.ground_truth) + " scan(s) carry the simulator's ground-truth pose (flagged ground_truth: "
                      "ess-leica until a localization pose is published); used as they are");
  if (R.estimated > 0)
    R.notes.push_back("WARNING: " + std::to_string(R.estimated) + " scan(s) checked on their UNREGISTERED estimated poses "
                      "(--use-estimated-poses): pose errors of centimetres make objects look shifted or unseen");
  if (R.scans.empty()) throw ParseError(files.front(), 0, run_dir + ": no scan left to check (every registration failed)");
  return R;
}

TruthInput readTruthInput(const std::string& truth) {
  TruthInput t;
  const bool dir = fs::is_directory(truth);
  t.csv_path = dir ? truth + "/ground_truth.csv" : truth;
  t.offsets = readGroundTruth(t.csv_path);
  if (dir && fs::is_regular_file(truth + "/layout.tsv")) t.layout_path = truth + "/layout.tsv";
  if (dir && fs::is_regular_file(truth + "/disturb.json"))
    if (const auto dj = Json::parse(io::readFile(truth + "/disturb.json")); jsonFind(dj, "preset")) t.preset = dj.at("preset").get<std::string>();
  return t;
}

void requireTruthCoversPrior(const world::Layout& prior, const TruthInput& truth) {
  std::vector<std::string> missing, unknown;
  std::set<std::string> names;
  for (const auto& o : prior.objects) {
    names.insert(o.name);
    if (!truth.offsets.count(o.name)) missing.push_back(o.name);
  }
  for (const auto& [name, _] : truth.offsets)
    if (!names.count(name)) unknown.push_back(name);
  auto some = [](const std::vector<std::string>& v) {
    std::string s;
    for (std::size_t i = 0; i < v.size() && i < 3; ++i) s += (i ? ", '" : "'") + v[i] + "'";
    return v.size() > 3 ? s + ", ..." : s;
  };
  std::string why;
  if (!missing.empty())
    why += std::to_string(missing.size()) + " of the prior's " + std::to_string(prior.objects.size()) +
           " objects have no row (" + some(missing) + ")";
  if (!unknown.empty())
    why += (why.empty() ? "" : "; ") + std::to_string(unknown.size()) + " rows name no object of the prior (" + some(unknown) + ")";
  if (!why.empty()) throw ParseError(truth.csv_path, 0, why + ": the accuracy would not be over the hall's objects");
}

world::Layout trueLayout(const world::Layout& prior, const TruthInput& truth) {
  world::Layout out = prior;
  if (!truth.layout_path.empty()) {
    std::ifstream in(truth.layout_path);
    if (!in) throw IoError(truth.layout_path + ": cannot open the true layout");
    const world::Layout moved = world::parseLayout(in, truth.layout_path);
    for (auto& o : out.objects) {
      const int k = moved.find(o.name);
      if (k < 0) continue;
      o.xyz = moved.objects[static_cast<std::size_t>(k)].xyz;
      o.rpy = moved.objects[static_cast<std::size_t>(k)].rpy;
    }
    return out;
  }
  for (auto& o : out.objects) {
    const auto it = truth.offsets.find(o.name);
    if (it == truth.offsets.end()) continue;
    o.xyz += Eigen::Vector3d(it->second.dx_m, it->second.dy_m, it->second.dz_m);
    o.rpy.z() += it->second.dyaw_rad;
  }
  return out;
}

}  // namespace ess::checkjob
