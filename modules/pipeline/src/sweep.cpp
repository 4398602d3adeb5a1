#include "ess/pipeline/sweep.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/common/log.hpp"
#include "ess/io/csv.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pictures.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "ess/io/params_file.hpp"
#include "ess/pipeline/ess_params.hpp"

#include <cstdio>
#include <sys/wait.h>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::pipeline {
namespace {

// What a matrix's [sweep] section and its [variant.NAME] sections may set, declared once. Keys
// left out keep the base parameters' values; an unknown key is an error naming FILE:LINE.
struct Overrides {
  std::optional<double> total_scans, terrestrial_res_deg, pk_sps, parts_x, parts_y;
  std::string strategy, visibility, first_sp, save_scans;
};

params::Schema overrideSchema(const std::string& section, Overrides& o, bool variant) {
  params::Schema s;
  s.section(section);
  s.optionalNumber("total_scans", o.total_scans, "count", params::atLeast(1), "scans per mission");
  s.optionalNumber("terrestrial_res_deg", o.terrestrial_res_deg, "deg", params::positive(),
                   "the terrestrial scanner's resolution both ways, instead of the Ang comb's");
  s.text("save_scans", o.save_scans, "true | false: save the terrestrial scans");
  if (variant) {
    s.text("strategy", o.strategy, "ess_pk | ess_nopk | frontier");
    s.optionalNumber("pk_sps", o.pk_sps, "count", params::atLeast(1), "SPs of the PK phase");
    s.text("visibility", o.visibility, "2d | 3d_forward | 3d_exact");
    s.text("first_sp", o.first_sp, "start | best");
    s.optionalNumber("parts_x", o.parts_x, "count", params::between(1, 64), "model division along x");
    s.optionalNumber("parts_y", o.parts_y, "count", params::between(1, 64), "model division along y");
  }
  return s;
}

// Applies the overrides through the base file's own declarations, so that their ranges and
// names hold in matrices too.
void applyOverrides(const params::Document& doc, const std::string& section, EssParams& p) {
  params::Schema full;
  declare(full, p);
  auto set = [&](const char* sec, const char* key, const std::string& key_in_matrix) {
    const params::Entry* e = doc.find(section, key_in_matrix);
    if (!e) return;
    try {
      full.field(sec, key)->set(e->value);
    } catch (const std::invalid_argument& ex) {
      throw ParseError(e->file, e->line, "[" + section + "] " + key_in_matrix + " = '" + e->value + "' " + ex.what());
    }
  };
  set("offline", "total_scans", "total_scans");
  set("offline", "save_scans", "save_scans");
  set("offline", "strategy", "strategy");
  set("offline", "pk_sps", "pk_sps");
  set("pk", "visibility", "visibility");
  set("pk", "first_sp", "first_sp");
  set("pk", "parts_x", "parts_x");
  set("pk", "parts_y", "parts_y");
  set("scanner.terrestrial", "h_res_deg", "terrestrial_res_deg");
  set("scanner.terrestrial", "v_res_deg", "terrestrial_res_deg");
}

std::string fmt(double v, int prec = 3) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// A relative path in a matrix: as given when it exists from the current directory, else relative
// to the repository holding the matrix (params/experiments/x.ini -> ../../).
std::string resolve(const std::string& matrix, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute() || fs::exists(p)) return p;
  const fs::path cand = fs::path(matrix).parent_path() / ".." / ".." / p;
  return fs::exists(cand) ? fs::weakly_canonical(cand).string() : p;
}

// [sweep]: the matrix.
struct MatrixSpec {
  std::string params;
  std::vector<std::string> worlds, disturbances{"medium"}, ang_combs{"0"}, heights{"1.0"}, seeds{"1"}, variants;
  Overrides overrides;
};

params::Schema matrixSchema(MatrixSpec& m) {
  params::Schema s = overrideSchema("sweep", m.overrides, false);
  s.section("sweep");
  s.text("params", m.params, "the base parameter file (default params/ess.ini)");
  s.words("worlds", m.worlds, "prior world directories (the truth is each one disturbed by each preset and seed)");
  s.words("disturbances", m.disturbances, "disturbance presets (small, medium, big, nine)");
  s.words("ang_combs", m.ang_combs, "Ang combs of Tab. 4.4 (0, 1, 2)");
  s.words("sensor_heights_m", m.heights, "heights of both scanners, m");
  s.words("seeds", m.seeds, "seeds");
  s.words("variants", m.variants, "the [variant.NAME] sections to run");
  return s;
}

// Reads a matrix: [sweep] and its [variant.NAME] sections, every key checked.
params::Document readMatrix(const std::string& path, MatrixSpec& m) {
  const params::Document doc = io::readParamsFile(path);
  if (!doc.hasSection("sweep")) throw ParseError(path, 0, "no [sweep] section");
  const params::Schema s = matrixSchema(m);
  s.apply(doc);
  auto known = s.known();
  for (const auto& v : m.variants) {
    Overrides o;
    const params::Schema vs = overrideSchema("variant." + v, o, true);
    for (const auto& e : doc.entries())
      if (e.section == "variant." + v && vs.field(e.section, e.key)) e.used = true;
    known["variant." + v] = vs.known()["variant." + v];
    if (!doc.hasSection("variant." + v)) doc.fail("sweep", "[sweep] variants: no section [variant." + v + "]");
  }
  doc.rejectUnused(known);
  return doc;
}

}  // namespace

std::vector<SweepRun> expandSweep(const std::string& path) {
  MatrixSpec m;
  const params::Document doc = readMatrix(path, m);
  auto worlds = m.worlds;
  for (auto& w : worlds) w = resolve(path, w);
  if (worlds.empty()) doc.fail("sweep", "[sweep] worlds is empty");
  for (const auto& w : worlds)
    if (!fs::is_directory(w)) doc.fail("sweep", "[sweep] worlds: '" + w + "' is not a world directory");
  const auto& dists = m.disturbances;
  for (const auto& d : dists) {
    try { world::parseDisturbPreset(d); } catch (const std::invalid_argument& e) { doc.fail("sweep", std::string("[sweep] disturbances: ") + e.what()); }
  }
  const auto &combs = m.ang_combs, &heights = m.heights, &seeds = m.seeds, &variants = m.variants;
  if (variants.empty()) doc.fail("sweep", "[sweep] variants is empty");
  std::vector<SweepRun> runs;
  for (const auto& w : worlds)
    for (const auto& d : dists)
      for (const auto& c : combs)
        for (const auto& h : heights)
          for (const auto& sd : seeds)
            for (const auto& v : variants) {
              SweepRun r;
              r.world = w;
              r.disturbance = d;
              r.variant = v;
              try {
                r.ang_comb = std::stoi(c);
                r.sensor_height_m = std::stod(h);
                r.seed = std::stoi(sd);
              } catch (...) {
                doc.fail("sweep", "[sweep] ang_combs, sensor_heights_m and seeds must be numbers");
              }
              if (r.ang_comb < 0 || r.ang_comb > 2) doc.fail("sweep", "[sweep] ang_combs must be 0, 1 or 2");
              r.id = fs::path(w).filename().string() + "_" + d + "_comb" + c + "_h" + h + "_s" + sd + "_" + v;
              runs.push_back(r);
            }
  return runs;
}

namespace {

std::string truthDirOf(const SweepRun& r, const std::string& out) {
  return out + "/worlds/" + fs::path(r.world).filename().string() + "_" + r.disturbance + "_s" + std::to_string(r.seed);
}

// The disturbed truth world of a run, shared by the runs with the same world, preset and seed. It
// is built under a name of this process's own and renamed into place, so that runs in parallel
// (processes on this machine or on others sharing the directory) never see a partial one; the
// content depends only on the world, preset and seed, so whichever process renames first wins.
void prepareTruth(const SweepRun& r, const std::string& truth) {
  if (fs::exists(truth + "/layout.tsv")) return;
  const std::string tmp = truth + ".part-" + std::to_string(::getpid());
  world::DisturbConfig dc;
  dc.preset = world::parseDisturbPreset(r.disturbance);
  dc.seed = static_cast<std::uint64_t>(r.seed);
  disturbWorld(io::loadWorld(r.world), dc, tmp, true);
  std::error_code ec;
  fs::rename(tmp, truth, ec);
  if (ec) {
    fs::remove_all(tmp, ec);
    if (!fs::exists(truth + "/layout.tsv")) throw IoError("cannot create the truth world " + truth);
  }
}

struct Matrix {
  std::vector<SweepRun> runs;
  MatrixSpec spec;
  params::Document doc;
  std::string base;
};

Matrix loadMatrix(const std::string& matrix) {
  Matrix M;
  M.runs = expandSweep(matrix);
  M.doc = readMatrix(matrix, M.spec);
  M.base = !M.spec.params.empty() ? resolve(matrix, M.spec.params) : defaultParamsPath("ess.ini");
  return M;
}

bool runDone(const std::string& out, const SweepRun& r) { return fs::exists(out + "/" + r.id + "/summary.json"); }

// One run into out/<id> (and its truth world under out/worlds/): nothing else is written, so runs
// may go in any order and on any engine.
// The parameters of one run: the base file, the run's settings, [sweep], then its variant.
OfflineParams runParams(const Matrix& M, const SweepRun& r) {
  EssParams ep = readEssParams(M.base);
  sim::applyAngComb(ep.sensors, r.ang_comb);
  ep.sensors.robot.terrestrial_height_m = ep.sensors.robot.lidar_height_m = r.sensor_height_m;
  ep.mission.seed = static_cast<std::uint64_t>(r.seed);
  ep.mission.pk.seed = static_cast<std::uint64_t>(r.seed);
  applyOverrides(M.doc, "sweep", ep);
  applyOverrides(M.doc, "variant." + r.variant, ep);
  return ep.offline();
}

void runOne(const Matrix& M, const SweepRun& r, const std::string& out) {
  const std::string dir = out + "/" + r.id;
  const std::string truth = truthDirOf(r, out);
  fs::create_directories(out + "/worlds");
  prepareTruth(r, truth);
  const OfflineParams p = runParams(M, r);
  if (fs::exists(dir)) fs::remove_all(dir);  // an unfinished run starts again
  const auto res = runOffline(r.world, truth, p, dir);
  Json j = Json::object();
  j["run"] = r.id;
  j["variant"] = r.variant;
  j["strategy"] = toString(p.mission.strategy);
  j["nbs.num_scans"] = static_cast<unsigned long>(res.scans.size());
  j["nbs.path_length_m"] = res.path_length_m;
  j["nbs.mission_time_s"] = res.mission_time_s;
  j["nbs.mean_decision_s"] = res.mean_decision_s;
  if (!res.scans.empty()) {
    j["coverage.S_M_terrestrial"] = res.scans.back().SM_terrestrial;
    j["coverage.S_M_lidar"] = res.scans.back().SM_lidar;
  }
  j.update(profileJson(res.profile));  // wall times: not merged into results.csv
  io::writeFileAtomic(dir + "/summary.json", j.dump(2) + "\n");  // written last: marks the run done
  markOfflineDone(dir);
}

SweepSummary mergeRuns(const Matrix& M, const std::string& matrix, const std::string& out, SweepSummary S);

}  // namespace

bool runSweepRun(const std::string& matrix, const std::string& out, const std::string& id) {
  const Matrix M = loadMatrix(matrix);
  for (const auto& r : M.runs)
    if (r.id == id) {
      if (runDone(out, r)) return false;
      runOne(M, r, out);
      return true;
    }
  throw UsageError("sweep: no run '" + id + "' in " + matrix + " (--write-tasks lists the runs)");
}

SweepSummary mergeSweep(const std::string& matrix, const std::string& out) {
  const Matrix M = loadMatrix(matrix);
  SweepSummary S;
  S.runs = M.runs.size();
  std::vector<std::string> missing;
  for (const auto& r : M.runs)
    if (!runDone(out, r)) missing.push_back(r.id);
  if (!missing.empty())
    throw IoError("sweep: " + std::to_string(missing.size()) + " of " + std::to_string(M.runs.size()) +
                  " runs are not finished in " + out + " (first: " + missing.front() + ")");
  S.skipped = M.runs.size();
  return mergeRuns(M, matrix, out, S);
}

std::string selfExecutable() {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("ess-offline") : p.string();
}

namespace {
std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

std::size_t writeSweepTasks(const std::string& matrix, const std::string& out, const std::string& tasks_file,
                            const std::string& slurm_script) {
  const Matrix M = loadMatrix(matrix);
  const std::string exe = shellQuote(selfExecutable());
  const std::string mat = shellQuote(fs::absolute(matrix).string()), dir = shellQuote(fs::absolute(out).string());
  std::ostringstream t;
  std::size_t n = 0;
  for (const auto& r : M.runs) {
    t << exe << " sweep " << mat << " --out " << dir << " --run " << shellQuote(r.id) << "\n";
    ++n;
  }
  io::writeFileAtomic(tasks_file, t.str());
  if (!slurm_script.empty()) {
    std::ostringstream sl;
    sl << "#!/bin/bash\n"
       << "# Slurm array job: one mission of " << fs::path(matrix).filename().string() << " per task (" << n
       << " tasks), each writing only its own run directory under " << fs::absolute(out).string() << ".\n"
       << "# Submit: jid=$(sbatch --parsable " << fs::path(slurm_script).filename().string() << ")\n"
       << "# Merge:  sbatch --dependency=afterok:$jid --wrap \"" << selfExecutable() << " sweep "
       << fs::absolute(matrix).string() << " --out " << fs::absolute(out).string() << " --merge\"\n"
       << "#SBATCH --job-name=ess-sweep\n#SBATCH --array=1-" << n << "\n#SBATCH --cpus-per-task=1\n"
       << "#SBATCH --output=" << fs::absolute(out).string() << "/slurm-%A_%a.log\n"
       << "set -euo pipefail\n"
       << "line=$(sed -n \"${SLURM_ARRAY_TASK_ID}p\" " << shellQuote(fs::absolute(tasks_file).string()) << ")\n"
       << "exec bash -c \"$line\"\n";
    io::writeFileAtomic(slurm_script, sl.str());
    fs::permissions(slurm_script, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  }
  return n;
}

SweepSummary runSweep(const std::string& matrix, const std::string& out,
                      const std::function<void(std::size_t, std::size_t, const std::string&)>& progress, int jobs) {
  const Matrix M = loadMatrix(matrix);
  const auto& runs = M.runs;
  fs::create_directories(out + "/worlds");
  SweepSummary S;
  S.runs = runs.size();
  std::vector<std::size_t> todo;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    if (runDone(out, runs[k])) {
      ++S.skipped;
      if (progress) progress(k + 1, runs.size(), runs[k].id + " (done before)");
    } else {
      todo.push_back(k);
    }
  }
  if (jobs <= 1) {
    for (std::size_t k : todo) {
      runOne(M, runs[k], out);
      ++S.done;
      if (progress) progress(k + 1, runs.size(), runs[k].id);
    }
  } else {
    // Each mission in a child process of its own (the missions hold large models and Embree
    // scenes; a process each keeps them apart and a crash to one run), at most `jobs` at once.
    std::map<pid_t, std::size_t> running;
    std::vector<std::string> failed;
    std::size_t next = 0;
    const auto reap = [&] {
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, 0);
      if (pid <= 0) return;
      const auto it = running.find(pid);
      if (it == running.end()) return;
      const std::size_t k = it->second;
      running.erase(it);
      if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
        ++S.done;
        if (progress) progress(S.done + S.skipped, runs.size(), runs[k].id);
      } else {
        failed.push_back(runs[k].id);
        log::error("sweep: run ", runs[k].id, " failed");
      }
    };
    while (next < todo.size() || !running.empty()) {
      if (next < todo.size() && static_cast<int>(running.size()) < jobs) {
        const std::size_t k = todo[next++];
        std::fflush(nullptr);
        const pid_t pid = ::fork();
        if (pid < 0) throw IoError("sweep: fork failed");
        if (pid == 0) {
          int code = 0;
          try {
            runOne(M, runs[k], out);
          } catch (const std::exception& e) {
            log::error("sweep: ", runs[k].id, ": ", e.what());
            code = 1;
          }
          std::fflush(nullptr);
          ::_exit(code);
        }
        running[pid] = k;
      } else {
        reap();
      }
    }
    if (!failed.empty())
      throw IoError("sweep: " + std::to_string(failed.size()) + " runs failed (first: " + failed.front() +
                    "); see sweep.log; rerun to retry them");
  }
  return mergeRuns(M, matrix, out, S);
}

namespace {

// Fig. 4.11 (Sec. 4.2.2): how far the final S_M (terrestrial) of each variant moves with the sensor
// height and with the model disturbance, each averaged over the other settings; and Fig. 4.12's
// middle row, the 3D prior against the 2D one on the same settings. The thesis found the settings'
// influence "almost the same"; here that is a spread of at most kAlmostSameSm.
constexpr double kAlmostSameSm = 0.05;

std::string settingsInfluence(const std::vector<SweepRun>& runs, const std::vector<double>& final_sm) {
  std::vector<std::string> variants;  // in the matrix's order
  for (const auto& r : runs)
    if (std::find(variants.begin(), variants.end(), r.variant) == variants.end()) variants.push_back(r.variant);
  std::ostringstream md;
  md << "\n## The sensor height and the model disturbance (Fig. 4.11)\n\n"
     << "The thesis (Sec. 4.2.2): the similarity score \"is almost the same for both sensor z coordinate values and all "
        "three model versions\". Here: the final S_M (terrestrial) of each variant for each value of the setting, mean "
        "over the runs with that value; the spread is the largest minus the smallest, and \"almost the same\" is a "
        "spread of at most "
     << fmt(kAlmostSameSm, 2) << ".\n\n";
  struct Setting {
    const char* name;
    std::function<std::string(const SweepRun&)> value;
  };
  const Setting settings[] = {
      {"sensor height", [](const SweepRun& r) { return fmt(r.sensor_height_m, 1) + " m"; }},
      {"model disturbance", [](const SweepRun& r) { return r.disturbance; }},
  };
  for (const auto& st : settings) {
    std::vector<std::string> values;  // in the matrix's order
    for (const auto& r : runs)
      if (std::find(values.begin(), values.end(), st.value(r)) == values.end()) values.push_back(st.value(r));
    if (values.size() < 2) {
      md << "- " << st.name << ": one value only (" << (values.empty() ? std::string("none") : values[0])
         << "), not compared.\n\n";
      continue;
    }
    md << "| variant |";
    for (const auto& v : values) md << " " << st.name << " " << v << " |";
    md << " spread |\n|---|";
    for (std::size_t i = 0; i <= values.size(); ++i) md << "---|";
    md << "\n";
    std::map<std::pair<std::string, std::string>, std::pair<double, int>> cells;  // (variant, value): sum, runs
    for (std::size_t i = 0; i < runs.size(); ++i) {
      auto& c = cells[{runs[i].variant, st.value(runs[i])}];
      c.first += final_sm[i];
      c.second += 1;
    }
    double worst = -1, spread_sum = 0;
    int compared = 0;
    std::string worst_variant;
    for (const auto& var : variants) {
      md << "| " << var << " |";
      double lo = 1e9, hi = -1e9;
      int present = 0;
      for (const auto& v : values) {
        const auto c = cells.find({var, v});
        if (c == cells.end()) {
          md << " - |";
          continue;
        }
        const double m = c->second.first / c->second.second;
        md << " " << fmt(m) << " |";
        lo = std::min(lo, m);
        hi = std::max(hi, m);
        ++present;
      }
      if (present < 2) {
        md << " - |\n";
        continue;
      }
      const double spread = hi - lo;
      md << " " << fmt(spread) << " |\n";
      spread_sum += spread;
      ++compared;
      if (spread > worst) worst = spread, worst_variant = var;
    }
    if (!compared) continue;
    const bool same = worst <= kAlmostSameSm;
    md << "\n- The " << st.name << ": the largest spread is " << fmt(worst) << " (`" << worst_variant
       << "`), the mean spread " << fmt(spread_sum / compared) << " over " << compared << (compared == 1 ? " variant: " : " variants: ")
       << (same ? "almost the same, as in Fig. 4.11" : "not almost the same, unlike Fig. 4.11") << ".\n\n";
  }
  // Fig. 4.12, middle row: each X_3d against X_2d on the same world, disturbance, comb, height, seed.
  int pairs = 0, higher = 0;
  double diff = 0;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::string& v = runs[i].variant;
    if (v.size() < 3 || v.compare(v.size() - 3, 3, "_3d") != 0) continue;
    const std::string v2 = v.substr(0, v.size() - 3) + "_2d";
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const auto &a = runs[i], &b = runs[k];
      if (b.variant != v2 || b.world != a.world || b.disturbance != a.disturbance || b.ang_comb != a.ang_comb ||
          b.sensor_height_m != a.sensor_height_m || b.seed != a.seed)
        continue;
      ++pairs;
      higher += final_sm[i] > final_sm[k];
      diff += final_sm[i] - final_sm[k];
    }
  }
  if (pairs)
    md << "- The prior's dimensionality (Fig. 4.12, middle row; the thesis: the 3D prior's scores \"are higher in most "
          "cases\"): the `_3d` variant ends higher than its `_2d` twin in "
       << higher << " of " << pairs << " runs on the same settings, by " << fmt(diff / pairs, 4) << " on average: "
       << (2 * higher > pairs ? "as in the thesis" : "unlike the thesis") << ".\n";
  return md.str();
}

SweepSummary mergeRuns(const Matrix& M, const std::string& matrix, const std::string& out, SweepSummary S) {
  const auto& runs = M.runs;
  // One CSV of every scan of every run.
  std::ostringstream csv;
  csv << "run,variant,world,disturbance,ang_comb,sensor_height_m,seed,scan,phase,path_m,S_terrestrial,S_M_terrestrial,S_lidar,S_M_lidar,mission_time_s\n";
  // Coverage against simulated mission time (driving + scanning) per (variant, comb): per run the
  // (time at the end of each scan, S_M terrestrial) steps.
  std::map<std::pair<std::string, int>, std::vector<std::vector<std::pair<double, double>>>> timed;
  // Mean S_M terrestrial per (variant, comb) and scan; final values per run.
  std::map<std::pair<std::string, int>, std::vector<std::pair<double, int>>> curves;
  std::vector<double> final_sm;    // per run, in the matrix's order: the last scan's S_M terrestrial
  std::ostringstream runs_table;
  runs_table << "| run | scans | S_M terrestrial | H_o / G_o | M_f / G_o | S_M LiDAR | path (m) |\n"
                "|---|---|---|---|---|---|---|\n";
  for (const auto& r : runs) {
    const std::string dir = out + "/" + r.id;
    const auto m = io::readCsvFile(dir + "/metrics.csv");
    const auto sp = io::readSpsCsv(dir + "/sps.csv");
    auto& curve = curves[{r.variant, r.ang_comb}];
    const OfflineParams rp = runParams(M, r);
    auto& steps = timed[{r.variant, r.ang_comb}].emplace_back();
    for (std::size_t i = 1; i < m.size() && i <= sp.size(); ++i) {
      const io::SpsRow& s = sp[i - 1];
      // The simulated time when this scan ends: the path driven to its SP at the robot's speed,
      // plus the scans done so far (this one included).
      const double t_s = (s.path_m ? *s.path_m : 0.0) / rp.mission.robot_speed_mps +
                         static_cast<double>(i) * rp.mission.scan_duration_s;
      steps.emplace_back(t_s, std::stod(m[i][2]));
      csv << io::csvField(r.id) << "," << io::csvField(r.variant) << "," << io::csvField(fs::path(r.world).filename().string())
          << "," << io::csvField(r.disturbance) << "," << r.ang_comb << "," << r.sensor_height_m << "," << r.seed << ","
          << m[i][0] << "," << io::csvField(s.phase) << ","
          << (s.path_m ? fmt(*s.path_m) : std::string()) << "," << m[i][1]
          << "," << m[i][2] << "," << m[i][3] << "," << m[i][4] << "," << fmt(t_s, 1) << "\n";
      if (curve.size() < i) curve.emplace_back(0.0, 0);
      curve[i - 1].first += std::stod(m[i][2]);
      curve[i - 1].second += 1;
    }
    const auto j = Json::parse(io::readFile(dir + "/summary.json"));
    final_sm.push_back(jsonNumber(j, "coverage.S_M_terrestrial"));
    if (const Json* w = jsonFind(j, "profile.total_s")) {
      S.mission_wall_s += w->get<double>();
      auto& by = S.wall_by_world[fs::path(r.world).filename().string()];
      by.first += w->get<double>();
      by.second += 1;
    }
    // S_M's terms after the last scan, by the header's names ("-" for a metrics.csv without them).
    std::string ho = "-", mf = "-";
    if (m.size() > 1) {
      const auto col = [&](const char* name) -> std::optional<double> {
        const auto it = std::find(m[0].begin(), m[0].end(), name);
        const auto k = static_cast<std::size_t>(it - m[0].begin());
        if (it == m[0].end() || k >= m.back().size()) return std::nullopt;
        return std::stod(m.back()[k]);
      };
      const auto H_o = col("H_o_terrestrial"), M_f = col("M_f_terrestrial"), G_o = col("G_o");
      if (H_o && M_f && G_o && *G_o > 0) {
        ho = fmt(*H_o / *G_o);
        mf = fmt(*M_f / *G_o);
      }
    }
    runs_table << "| " << r.id << " | " << j.at("nbs.num_scans").get<double>() << " | "
               << fmt(jsonNumber(j, "coverage.S_M_terrestrial")) << " | " << ho << " | " << mf << " | "
               << fmt(jsonNumber(j, "coverage.S_M_lidar")) << " | "
               << fmt(j.at("nbs.path_length_m").get<double>(), 1) << " |\n";
  }
  S.csv = out + "/results.csv";
  io::writeFileAtomic(S.csv, csv.str());

  // Fig. 4.13: S_M of the terrestrial model against the scan number, per variant and Ang comb.
  std::vector<std::vector<double>> series;
  std::vector<std::string> names;
  std::map<std::pair<std::string, int>, std::vector<double>> mean;
  for (const auto& [key, c] : curves) {
    std::vector<double> v;
    for (const auto& [sum, n] : c) v.push_back(n ? sum / n : 0.0);
    mean[key] = v;
    series.push_back(v);
    names.push_back(key.first + " comb" + std::to_string(key.second));
  }
  drawSeriesPlot(out + "/fig_4_13_coverage.png", series, names, "scan number", "S_M terrestrial (mean over runs)",
                 "Evolution of the similarity score S_M per strategy and angular resolution (Fig. 4.13)");

  // Fig. 4.11 and 4.12: the final S_M of each variant against the settings (sensor height,
  // disturbance, Ang comb), averaged over the other settings.
  std::vector<std::string> vnames;
  for (const auto& r : runs)
    if (std::find(vnames.begin(), vnames.end(), r.variant) == vnames.end()) vnames.push_back(r.variant);
  auto finalBy = [&](const std::function<std::string(const SweepRun&)>& key, const std::string& file, const std::string& title) {
    std::map<std::string, std::vector<std::pair<double, int>>> acc;
    for (const auto& r : runs) {
      const auto j = Json::parse(io::readFile(out + "/" + r.id + "/summary.json"));
      const Json* v = jsonFind(j, "coverage.S_M_terrestrial");
      if (!v) continue;
      auto& a = acc[key(r)];
      a.resize(vnames.size(), {0.0, 0});
      const auto k = static_cast<std::size_t>(std::find(vnames.begin(), vnames.end(), r.variant) - vnames.begin());
      a[k].first += v->get<double>();
      a[k].second += 1;
    }
    std::vector<std::vector<double>> ser;
    std::vector<std::string> nm;
    for (const auto& [name, a] : acc) {
      std::vector<double> v;
      for (const auto& [sum, c] : a) v.push_back(c ? sum / c : 0.0);
      ser.push_back(v);
      nm.push_back(name);
    }
    drawSeriesPlot(out + "/" + file, ser, nm, "variant", "final S_M terrestrial", title, vnames);
  };
  finalBy([](const SweepRun& r) { return "height " + fmt(r.sensor_height_m, 1) + " m"; }, "fig_4_11_height.png",
          "Final S_M per variant for each sensor height (Fig. 4.11 top)");
  finalBy([](const SweepRun& r) { return r.disturbance; }, "fig_4_11_disturbance.png",
          "Final S_M per variant for each model disturbance (Fig. 4.11 bottom)");
  finalBy([](const SweepRun& r) { return "comb " + std::to_string(r.ang_comb); }, "fig_4_12_strategies.png",
          "Final S_M per strategy variant and angular resolution (Fig. 4.12)");

  // Markdown summary with the comparisons the thesis draws.
  std::ostringstream md;
  md << "# Offline sweep: " << fs::path(matrix).filename().string() << "\n\n"
     << runs.size() << " runs. Per-scan metrics: `results.csv`; "
     << "plots: `fig_4_13_coverage.png` (S_M of the terrestrial model per scan, mean over worlds, disturbances, heights and seeds), `fig_4_11_height.png`, `fig_4_11_disturbance.png`, `fig_4_12_strategies.png` (final S_M per variant).\n\n";
  md << "## Mean S_M (terrestrial) after a given number of scans\n\n| variant | Ang comb | scan 6 | scan 10 | scan 15 | last |\n|---|---|---|---|---|---|\n";
  auto at = [](const std::vector<double>& v, std::size_t k) { return v.empty() ? 0.0 : v[std::min(k, v.size()) - 1]; };
  for (const auto& [key, v] : mean)
    md << "| " << key.first << " | " << key.second << " | " << fmt(at(v, 6)) << " | " << fmt(at(v, 10)) << " | "
       << fmt(at(v, 15)) << " | " << fmt(at(v, v.size())) << " (" << v.size() << ") |\n";
  md << "\n## Findings (computed from the table above)\n\n";
  // PK vs no PK; the LiDAR resolution effect per variant; ESS vs frontier, per comb.
  std::map<int, std::map<std::string, std::vector<double>>> by_comb;
  for (const auto& [key, v] : mean) by_comb[key.second][key.first] = v;
  for (const auto& [comb, vs] : by_comb) {
    for (const auto& [name, v] : vs) {
      if (name == "nopk" || name == "frontier" || vs.find("nopk") == vs.end()) continue;
      const auto& n = vs.at("nopk");
      const std::size_t k = std::min(v.size(), n.size());
      if (!k) continue;
      // Expediting is about the whole curve: its mean over the scans, and the scans ahead.
      double mv = 0, mn = 0;
      int ahead = 0;
      for (std::size_t i = 1; i <= k; ++i) {
        mv += at(v, i);
        mn += at(n, i);
        ahead += at(v, i) > at(n, i);
      }
      mv /= static_cast<double>(k);
      mn /= static_cast<double>(k);
      md << "- Ang comb " << comb << ": `" << name << "` has a mean S_M over the " << k << " scans of " << fmt(mv)
         << " vs `nopk` " << fmt(mn) << ", is ahead at " << ahead << " of " << k << " scans and ends at " << fmt(at(v, k))
         << " vs " << fmt(at(n, k)) << " ("
         << (mv > mn ? "prior knowledge expedites coverage" : "no gain from prior knowledge") << ").\n";
    }
    if (vs.count("frontier")) {
      const auto& f = vs.at("frontier");
      for (const auto& [name, v] : vs) {
        if (name == "frontier") continue;
        const std::size_t k = std::min(v.size(), f.size());
        int wins = 0;
        for (std::size_t i = 1; i <= k; ++i) wins += at(v, i) > at(f, i);
        md << "- Ang comb " << comb << ": `" << name << "` beats the frontier baseline in S_M at " << wins << " of " << k << " scans.\n";
      }
    }
  }
  if (by_comb.count(0) && by_comb.count(1))
    for (const auto& [name, v0] : by_comb[0]) {
      if (!by_comb[1].count(name)) continue;
      const auto& v1 = by_comb[1][name];
      const std::size_t k = std::min(v0.size(), v1.size());
      double mean_diff = 0;
      for (std::size_t i = 1; i <= k; ++i) mean_diff += at(v0, i) - at(v1, i);
      if (k) mean_diff /= static_cast<double>(k);
      md << "- `" << name << "`: the finer LiDAR (comb 0 minus comb 1) changes S_M by " << fmt(mean_diff, 4)
         << " on average over the " << k << " scans and by " << fmt(at(v0, k) - at(v1, k), 4) << " at the last.\n";
    }
  // Coverage against simulated mission time: S_M of the last scan ended by each checkpoint (0
  // before the first), averaged over the runs of a (variant, comb).
  md << "\n## S_M (terrestrial) against simulated mission time (driving + scanning)\n\n"
     << "Mean over the runs of the S_M reached by the scans ended by each time (`mission_time_s` in results.csv).\n\n"
     << "| variant | Ang comb | 0.5 h | 1 h | 1.5 h | 2 h | 3 h | mission time of the last scan (h) |\n|---|---|---|---|---|---|---|---|\n";
  const double checkpoints[] = {1800, 3600, 5400, 7200, 10800};
  std::map<double, std::pair<std::string, double>> best_at;  // checkpoint -> best variant/comb and its S_M
  for (const auto& [key, runs_steps] : timed) {
    md << "| " << key.first << " | " << key.second;
    for (double T : checkpoints) {
      double sum = 0;
      for (const auto& st : runs_steps) {
        double v = 0;
        for (const auto& [t_s, sm] : st)
          if (t_s <= T) v = sm;
        sum += v;
      }
      const double mean_v = runs_steps.empty() ? 0.0 : sum / static_cast<double>(runs_steps.size());
      md << " | " << fmt(mean_v);
      auto& b = best_at[T];
      if (mean_v > b.second) b = {key.first + " (comb " + std::to_string(key.second) + ")", mean_v};
    }
    double last = 0;
    for (const auto& st : runs_steps) last += st.empty() ? 0.0 : st.back().first;
    md << " | " << fmt(runs_steps.empty() ? 0.0 : last / static_cast<double>(runs_steps.size()) / 3600.0, 2) << " |\n";
  }
  for (const auto& [T, b] : best_at)
    if (!b.first.empty()) md << "- After " << fmt(T / 3600.0, 1) << " h of mission time the highest mean S_M is `" << b.first << "`: " << fmt(b.second) << ".\n";
  md << settingsInfluence(runs, final_sm);
  md << "\n## Runs\n\n" << runs_table.str();
  S.markdown = out + "/summary.md";
  io::writeFileAtomic(S.markdown, md.str());
  return S;
}

}  // namespace

}  // namespace ess::pipeline
