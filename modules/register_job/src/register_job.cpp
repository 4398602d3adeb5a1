// The registration job: inputs (checked first), the scans read and prepared two at a time, the
// registration, then the outputs into a staging directory renamed into place.
#include "ess/register_job/register_job.hpp"

#include "ess/check_job/check_inputs.hpp"
#include "ess/common/error.hpp"
#include "ess/common/progress.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/io/world_io.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

namespace ess::regjob {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
using Log = std::function<void(const std::string&)>;

}  // namespace

ScanForRegistration readScanForRegistration(const std::string& path) {
  // The returns only, in the scanner frame (the identity applied), in one read: no grid of NaN
  // cells. A bad grid, pose or header: ParseError naming the file.
  const Eigen::Isometry3d scanner_frame = Eigen::Isometry3d::Identity();
  io::ScanPoints p = io::readScanPoints(path, {}, &scanner_frame);
  const io::ScanHeader& s = p.header;
  if (const std::string why = io::poseProblem(s.pose); !why.empty()) throw ParseError(path, 0, "the scan's pose: " + why);
  if (p.points.empty()) throw ParseError(path, 0, "the scan holds no return");
  ScanForRegistration out;
  out.estimated_pose = s.pose;
  out.pose_kind = io::toString(s.pose_kind);
  out.points_scanner = std::move(p.points);
  out.scanner = "sensor " + (s.meta.count("sensor") ? s.meta.at("sensor") : std::string("?")) + ", " +
                std::to_string(s.rows) + " x " + std::to_string(s.cols) + " cells" +
                (s.meta.count("h_res_deg") ? ", h_res_deg " + s.meta.at("h_res_deg") : std::string()) +
                (s.meta.count("v_res_deg") ? ", v_res_deg " + s.meta.at("v_res_deg") : std::string());
  return out;
}

RegisterJobResult computeRegistration(const RegisterJobOptions& opt, const RegisterParams& params, const Log& log,
                                      bool bars) {
  const auto t0 = Clock::now();
  const Log say = [&](const std::string& s) {
    if (log) log(s);
  };
  params.registration.checkValid();
  RegisterJobResult r;
  r.run_dir = opt.run_dir;
  r.prior_dir = opt.prior_dir;
  r.params = params;
  // Inputs, every error before the scans are read.
  const io::WorldFiles W = io::loadWorld(opt.prior_dir);
  for (const auto& w : W.warnings) say("prior: " + w);
  r.prior = std::make_shared<const world::Scene>(world::buildScene(W.hall, W.layout, W.templates, W.layout_path));
  r.scan_files = checkjob::listScans(opt.run_dir);
  if (r.scan_files.empty()) throw IoError(opt.run_dir + ": no scan (scans/*.ply or *.pcd)");
  say("registering " + std::to_string(r.scan_files.size()) + " scans of " + opt.run_dir);

  // Scans read and prepared on the worker threads, in file order.
  const auto& cfg = params.registration;
  std::vector<std::unique_ptr<registration::PreparedScan>> prepared(r.scan_files.size());
  std::atomic<std::size_t> next{0}, done{0}, points{0};
  std::exception_ptr err;
  std::mutex m;
  std::vector<std::string> scanners(r.scan_files.size());
  r.pose_kinds.assign(r.scan_files.size(), "");
  ProgressBar bar("scans");
  auto work = [&] {
    try {
      for (std::size_t k; (k = next.fetch_add(1)) < r.scan_files.size();) {
        const auto s = readScanForRegistration(r.scan_files[k]);
        {
          std::lock_guard<std::mutex> l(m);
          scanners[k] = s.scanner;
          r.pose_kinds[k] = s.pose_kind;
        }
        points += s.points_scanner.size();
        prepared[k] = std::make_unique<registration::PreparedScan>(
            std::filesystem::path(r.scan_files[k]).filename().string(), s.points_scanner, s.estimated_pose, cfg,
            cfg.seed + k);
        const std::size_t d = ++done;
        std::lock_guard<std::mutex> l(m);
        if (bars) bar(d, r.scan_files.size());
      }
    } catch (...) {
      std::lock_guard<std::mutex> l(m);
      if (!err) err = std::current_exception();
      next = r.scan_files.size();
    }
  };
  {
    std::vector<std::thread> pool;
    for (int t = 1; t < cfg.num_threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
  }
  if (err) std::rethrow_exception(err);
  for (std::size_t k = 1; k < scanners.size(); ++k)
    if (scanners[k] != scanners[0])
      throw ParseError(r.scan_files[k], 0, "a scan of another scanner (" + scanners[k] + ") than " +
                                               r.scan_files[0] + " (" + scanners[0] + "): scans of different scanners are not mixed");
  r.points_read = points;
  r.timings.read_s = since(t0);
  say("scans read and prepared in " + std::to_string(r.timings.read_s) + " s");

  const auto t1 = Clock::now();
  const auto shell = registration::HallShell::fromScene(*r.prior, cfg);
  std::vector<const registration::PreparedScan*> ptrs;
  for (const auto& p : prepared) ptrs.push_back(p.get());
  ProgressBar lbar("links");
  r.result = registration::registerScans(ptrs, shell, cfg, bars ? lbar.fn() : ProgressFn{});
  r.timings.register_s = since(t1);
  r.timings.total_s = since(t0);
  for (const auto& w : r.result.warnings) say("warning: " + w);
  return r;
}

TruthEvaluation evaluateAgainstTruth(const RegisterJobResult& r) {
  TruthEvaluation e;
  std::vector<double> err, before;
  for (std::size_t k = 0; k < r.scan_files.size(); ++k) {
    const io::ScanTruth t = io::readScanTruth(io::truthPathOf(r.scan_files[k]));
    const auto& s = r.result.scans[k];
    before.push_back((s.initial_pose.translation() - t.pose.translation()).norm());
    if (s.status != registration::ScanStatus::Registered) continue;
    err.push_back((s.pose.translation() - t.pose.translation()).norm());
    const Eigen::Matrix3d E = s.pose.rotation() * t.pose.rotation().transpose();
    e.yaw_error_rad_max = std::max(e.yaw_error_rad_max, std::abs(std::atan2(E(1, 0), E(0, 0))));
    e.angle_error_rad_max = std::max(e.angle_error_rad_max, Eigen::AngleAxisd(E).angle());
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  e.done = true;
  e.scans = err.size();
  e.pose_error_m_median = median(err);
  e.pose_error_m_max = err.empty() ? 0.0 : *std::max_element(err.begin(), err.end());
  e.estimated_pose_error_m_median = median(before);
  return e;
}

void mergeSummary(const std::string& path, const Json& keys) {
  Json s = std::filesystem::exists(path) ? Json::parse(io::readFile(path)) : Json::object();
  for (const auto& [k, v] : keys.items()) s[k] = v;
  io::writeFileAtomic(path, s.dump(2) + "\n");
}

std::size_t exportPly(const std::string& run_dir, const std::string& out_dir, bool overwrite, const Log& log) {
  const auto files = checkjob::listScans(run_dir);
  if (files.empty()) throw IoError(run_dir + ": no scan (scans/*.pcd)");
  std::map<std::string, Eigen::Isometry3d> registered;
  const std::string poses = run_dir + "/registration/poses.csv";
  if (std::filesystem::exists(poses))
    for (const auto& row : io::readScanPoses(poses))
      if (row.registered) registered[row.scan] = row.pose;
  const std::string scans_dir = std::filesystem::is_directory(run_dir + "/scans") ? run_dir + "/scans" : run_dir;
  io::refuseOutputOverInputs(out_dir, {scans_dir});
  io::StagingDir out(out_dir, overwrite);
  for (const auto& f : files) {
    const std::string name = std::filesystem::path(f).filename().string();
    const auto it = registered.find(name);
    const std::string ply = std::filesystem::path(name).replace_extension(".ply").string();
    const std::size_t n = io::exportScanPly(f, out.file(ply), it == registered.end() ? nullptr : &it->second);
    if (log) log(ply + ": " + std::to_string(n) + " points at its " + (it == registered.end() ? "file's" : "registered") + " pose");
  }
  out.commit();
  return files.size();
}

RegisterJobResult runRegisterJob(const RegisterJobOptions& opt, const RegisterParams& params, const Log& log,
                                 bool bars) {
  // The output may lie in the mission directory (<mission>/registration, where ess-check looks),
  // never over its scans or the prior.
  const std::string scans_dir =
      std::filesystem::is_directory(opt.run_dir + "/scans") ? opt.run_dir + "/scans" : opt.run_dir;
  io::refuseOutputOverInputs(opt.out_dir, {scans_dir, opt.prior_dir});
  io::StagingDir out(opt.out_dir, opt.overwrite);  // fails now when it exists
  RegisterJobResult r = computeRegistration(opt, params, log, bars);
  if (opt.evaluate_truth) r.truth = evaluateAgainstTruth(r);  // after: the registration never saw it
  io::writeFileAtomic(out.file("poses.csv"), posesCsv(r));
  drawLinks(out.file("links.png"), r);
  io::writeFileAtomic(out.file("report.md"), reportMarkdown(r));
  io::writeFileAtomic(out.file("report.html"), reportHtml(r, out.file("links.png")));
  io::writeFileAtomic(out.file("summary.json"), summaryJson(r).dump(2) + "\n");
  out.commit();
  return r;
}

}  // namespace ess::regjob
