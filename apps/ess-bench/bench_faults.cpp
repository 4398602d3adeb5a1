#include "bench_faults.hpp"

#include "ess/io/fs.hpp"
#include "ess/mission_report/mission_report.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sched.h>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

namespace ess::bench {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kSps = 8;

// The mission's parameter files in `dir`: the simulated deployment's, with the SP count and the
// light sensors of the mission tests (tests/lcm/mission_netns.hpp).
void writeMissionFiles(const std::string& src, const std::string& dir) {
  fs::create_directories(dir);
  io::writeFileAtomic(dir + "/nodes.ini", "@include " + src + "/params/deploy/mission.ini\n[controller]\nmax_sps = " +
                                              std::to_string(kSps) +
                                              "\n[leica]\nduration_s = 2\n[scanner.lidar]\npattern = grid\nh_res_deg = 1.0\n"
                                              "v_res_deg = 2.0\n[scanner.terrestrial]\nh_res_deg = 1.0\nv_res_deg = 1.0\n");
  io::writeFileAtomic(dir + "/ess.ini", "@include " + src + "/params/ess.ini\n[pk]\nmax_sps = 3\n[offline]\npk_sps = 3\ntotal_scans = " +
                                            std::to_string(kSps) + "\n");
  std::string d = io::readFile(src + "/params/deploy/sim.ini");
  const auto at = d.find("[deploy]\n");
  if (at == std::string::npos) throw std::runtime_error("params/deploy/sim.ini has no [deploy]");
  d.insert(at + 9, "root = " + src + "\n");
  io::writeFileAtomic(dir + "/sim.ini", d);
}

struct Try {
  bool completed = false;
  int exit_status = -1;
  double wall_s = 0, sim_s = 0, max_pose_error_m = 0;
  std::size_t kills = 0, lost = 0, duplicated = 0, valid = 0, journal = 0, checkpoint = 0, reannounced = 0;
  std::uint64_t received = 0, dropped = 0;  // the channels faults apply to (not SIM_CLOCK, SIM_ACK)
  std::vector<std::string> problems;
};

Try fly(const std::string& src, const std::string& bin, const std::string& dir, const std::string& run, const std::string& faults) {
  Try t;
  std::error_code ec;
  fs::remove_all(run, ec);
  const std::string cell = src + "/datasets/worlds/cell";
  std::vector<std::string> args = {bin + "/ess-launch", dir + "/sim.ini", "--run-dir", run, "--for-s", "900", "--set",
                                   "bin=" + bin + ",params=" + dir + "/nodes.ini,ess_params=" + dir + "/ess.ini,world=" + cell +
                                       ",prior=" + cell + ",markers=" + src + "/params/markers/cell.ini"};
  if (!faults.empty()) args.push_back("--fault=" + faults);
  const auto t0 = Clock::now();
  // Nothing buffered goes with the child (it would print it again at its freopen or exit).
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("faults: fork failed");
  if (pid == 0) {
    const std::string out = run + ".out";
    if (FILE* f = std::freopen(out.c_str(), "w", stderr)) (void)f;
    if (FILE* f = std::freopen(out.c_str(), "a", stdout)) (void)f;
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  t.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  t.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  const auto a = report::auditMissionRun(run, 2, 0.1, true);  // a scan of the FSM's recovery after STUCK: counted
  t.completed = a.completed() && t.exit_status == 0;
  t.problems = a.problems;
  if (t.exit_status != 0) t.problems.push_back("ess-launch exit status " + std::to_string(t.exit_status));
  t.sim_s = a.sim_s;
  t.max_pose_error_m = a.max_pose_error_m;
  t.lost = a.lost() + a.missing + a.bad_checksum;
  t.duplicated = a.duplicated;
  t.checkpoint = a.recovery_scans;
  t.reannounced = a.reannounced;
  t.valid = a.valid;
  t.journal = a.journal_scans;
  if (fs::exists(run + "/faults.json")) {
    const auto j = Json::parse(io::readFile(run + "/faults.json"));
    for (const auto& k : j.at("kills")) t.kills += !k.at("process").is_null();
    for (const auto& p : j.at("processes"))
      for (const auto& [ch, n] : p.at("channels").items())
        if (ch != "SIM_CLOCK" && ch != "SIM_ACK" && ch != "(scans)") {
          t.received += n.at("received").get<std::uint64_t>();
          t.dropped += n.at("dropped").get<std::uint64_t>();
        }
  }
  // What stays for a look: the logs, the journal, faults.json; the recordings and scans go.
  for (const auto& e : fs::directory_iterator(run, ec))
    if (e.path().extension() == ".log") fs::remove(e.path(), ec);
  fs::remove_all(run + "/scans", ec);
  std::fprintf(stderr, "faults: %s: %s in %.1f s wall, %.1f s simulated, %zu kills, %zu/%zu scans valid%s\n", run.c_str(),
               t.completed ? "completed" : "NOT completed", t.wall_s, t.sim_s, t.kills, t.valid, t.journal,
               t.problems.empty() ? "" : (" (" + t.problems.front() + ")").c_str());
  return t;
}

void summarize(Json& j, const std::string& key, const std::vector<Try>& tries, const std::string& faults) {
  std::size_t completed = 0, lost = 0, duplicated = 0, kills = 0, checkpoint = 0, reannounced = 0;
  std::uint64_t received = 0, dropped = 0;
  double wall = 0, sim = 0, max_err = 0;
  Json per = Json::array();
  for (const auto& t : tries) {
    completed += t.completed;
    lost += t.lost;
    duplicated += t.duplicated;
    checkpoint += t.checkpoint;
    reannounced += t.reannounced;
    kills += t.kills;
    received += t.received;
    dropped += t.dropped;
    wall += t.wall_s;
    sim += t.sim_s;
    max_err = std::max(max_err, t.max_pose_error_m);
    per.push_back({{"completed", t.completed}, {"wall_s", t.wall_s}, {"sim_s", t.sim_s}, {"kills", t.kills}, {"scans_valid", t.valid},
                   {"scans_in_journal", t.journal}, {"recovery_scans", t.checkpoint}, {"scans_announced_again", t.reannounced},
                   {"problems", t.problems}});
  }
  const double n = static_cast<double>(tries.size());
  j[key + ".faults"] = faults;
  j[key + ".tries"] = tries.size();
  j[key + ".missions_completed"] = completed;
  j[key + ".scans_lost"] = lost;
  j[key + ".scans_duplicated"] = duplicated;
  j[key + ".recovery_scans"] = checkpoint;  // at the safe checkpoint, or where it stood, after STUCK
  j[key + ".scans_announced_again"] = reannounced;
  j[key + ".kills"] = kills;
  j[key + ".messages_received"] = received;
  j[key + ".messages_dropped"] = dropped;
  j[key + ".drop_fraction_measured"] = received ? static_cast<double>(dropped) / static_cast<double>(received) : 0.0;
  j[key + ".wall_s_mean"] = wall / n;
  j[key + ".sim_s_mean"] = sim / n;
  j[key + ".max_scan_pose_error_m"] = max_err;
  j[key + ".per_try"] = per;
}
}  // namespace

Json benchFaults(const std::string& source_dir, const std::string& scratch_dir) {
  Json j = Json::object();
  bool netns = unshare(CLONE_NEWNET) == 0 && std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") == 0;
  if (!netns) throw std::runtime_error("faults: cannot make a private network namespace (root or user namespaces needed)");
  setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7667?ttl=0", 1);
  const std::string src = fs::absolute(source_dir).lexically_normal().string();
  const std::string bin = fs::read_symlink("/proc/self/exe").parent_path().string();
  const std::string dir = fs::absolute(scratch_dir).string() + "/faults";
  writeMissionFiles(src, dir);
  const int tries = std::getenv("ESS_BENCH_FAULT_TRIES") ? std::max(1, std::atoi(std::getenv("ESS_BENCH_FAULT_TRIES"))) : 5;
  j["faults.mission"] = "cell world, " + std::to_string(kSps) + " SPs, params/deploy/sim.ini, light sensors (as the mission tests)";
  const Try base = fly(src, bin, dir, dir + "/baseline", "");
  j["faults.baseline_completed"] = base.completed;
  j["faults.baseline_wall_s"] = base.wall_s;
  j["faults.baseline_sim_s"] = base.sim_s;
  j["faults.baseline_scans_valid"] = base.valid;
  j["faults.baseline_max_scan_pose_error_m"] = base.max_pose_error_m;
  std::vector<Try> spec, stress;
  for (int k = 0; k < tries; ++k) {
    const std::string f = "drop=0.1,kill_period_s=600,seed=" + std::to_string(k + 1);
    spec.push_back(fly(src, bin, dir, dir + "/spec_" + std::to_string(k + 1), f));
  }
  summarize(j, "faults", spec, "drop=0.1,kill_period_s=600");
  for (int k = 0; k < tries; ++k) {
    const std::string f = "drop=0.1,kill_period_s=60,seed=" + std::to_string(k + 101);
    stress.push_back(fly(src, bin, dir, dir + "/stress_" + std::to_string(k + 1), f));
  }
  summarize(j, "faults_stress", stress, "drop=0.1,kill_period_s=60");
  j["faults.target_scans_lost"] = 0;
  j["faults.target_missions_completed"] = tries;
  return j;
}

}  // namespace ess::bench
