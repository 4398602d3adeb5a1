#include "ess/pipeline/sweep.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/common/log.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/sps_csv.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pictures.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "ini.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <functional>
#include <map>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::pipeline {
namespace {

// Keys a [variant.NAME] section may set, applied over the base parameters.
void applyVariant(const detail::Ini& ini, const std::string& sec, OfflineParams& p) {
  if (ini.has(sec, "strategy")) p.mission.strategy = static_cast<Strategy>(ini.choice(sec, "strategy", {"ess_pk", "ess_nopk", "frontier"}, 0));
  p.mission.pk_sps = static_cast<int>(ini.integer(sec, "pk_sps", p.mission.pk_sps));
  p.mission.total_scans = static_cast<int>(ini.integer(sec, "total_scans", p.mission.total_scans));
  p.terrestrial_res_deg = ini.number(sec, "terrestrial_res_deg", p.terrestrial_res_deg);
  p.save_scans = ini.boolean(sec, "save_scans", p.save_scans);
  auto& pk = p.mission.pk;
  if (ini.has(sec, "visibility")) pk.visibility = static_cast<pk::VisibilityMode>(ini.choice(sec, "visibility", {"2d", "3d_forward", "3d_exact"}, 1));
  if (ini.has(sec, "first_sp")) pk.first_sp = static_cast<pk::FirstSp>(ini.choice(sec, "first_sp", {"start", "best"}, 0));
  pk.parts_x = static_cast<int>(ini.integer(sec, "parts_x", pk.parts_x));
  pk.parts_y = static_cast<int>(ini.integer(sec, "parts_y", pk.parts_y));
}

std::string fmt(double v, int prec = 3) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::vector<std::vector<std::string>> readCsv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cols;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) cols.push_back(c);
    rows.push_back(cols);
  }
  return rows;
}

// A relative path in a matrix: as given when it exists from the current directory, else relative
// to the repository holding the matrix (params/experiments/x.ini -> ../../).
std::string resolve(const std::string& matrix, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute() || fs::exists(p)) return p;
  const fs::path cand = fs::path(matrix).parent_path() / ".." / ".." / p;
  return fs::exists(cand) ? fs::weakly_canonical(cand).string() : p;
}

}  // namespace

std::vector<SweepRun> expandSweep(const std::string& path) {
  const detail::Ini ini(path);
  if (!ini.hasSection("sweep")) throw ParseError(path, 0, "no [sweep] section");
  const std::string s = "sweep";
  auto words = [&](const char* k, const char* fallback) {
    auto v = ini.list(s, k);
    if (v.empty() && fallback) v = {fallback};
    return v;
  };
  auto worlds = words("worlds", nullptr);
  for (auto& w : worlds) w = resolve(path, w);
  if (worlds.empty()) throw ParseError(path, 0, "[sweep] worlds is empty");
  for (const auto& w : worlds)
    if (!fs::is_directory(w)) throw ParseError(path, 0, "[sweep] worlds: '" + w + "' is not a world directory");
  const auto dists = words("disturbances", "medium");
  for (const auto& d : dists) {
    try { world::parseDisturbPreset(d); } catch (const std::invalid_argument& e) { throw ParseError(path, 0, std::string("[sweep] disturbances: ") + e.what()); }
  }
  const auto combs = words("ang_combs", "0"), heights = words("sensor_heights_m", "1.0"), seeds = words("seeds", "1");
  const auto variants = words("variants", nullptr);
  if (variants.empty()) throw ParseError(path, 0, "[sweep] variants is empty");
  for (const auto& v : variants)
    if (!ini.hasSection("variant." + v)) throw ParseError(path, 0, "[sweep] variants: no section [variant." + v + "]");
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
                throw ParseError(path, 0, "[sweep] ang_combs, sensor_heights_m and seeds must be numbers");
              }
              if (r.ang_comb < 0 || r.ang_comb > 2) throw ParseError(path, 0, "[sweep] ang_combs must be 0, 1 or 2");
              r.id = fs::path(w).filename().string() + "_" + d + "_comb" + c + "_h" + h + "_s" + sd + "_" + v;
              runs.push_back(r);
            }
  return runs;
}

SweepSummary runSweep(const std::string& matrix, const std::string& out,
                      const std::function<void(std::size_t, std::size_t, const std::string&)>& progress) {
  const auto runs = expandSweep(matrix);
  const detail::Ini ini(matrix);
  const std::string base =
      ini.has("sweep", "params") ? resolve(matrix, ini.string("sweep", "params", "")) : defaultParamsPath("ess.ini");
  fs::create_directories(out + "/worlds");
  SweepSummary S;
  S.runs = runs.size();
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const auto& r = runs[k];
    const std::string dir = out + "/" + r.id;
    if (fs::exists(dir + "/summary.json")) {
      ++S.skipped;
      if (progress) progress(k + 1, runs.size(), r.id + " (done before)");
      continue;
    }
    const std::string truth = out + "/worlds/" + fs::path(r.world).filename().string() + "_" + r.disturbance + "_s" + std::to_string(r.seed);
    if (!fs::exists(truth + "/layout.tsv")) {
      world::DisturbConfig dc;
      dc.preset = world::parseDisturbPreset(r.disturbance);
      dc.seed = static_cast<std::uint64_t>(r.seed);
      disturbWorld(io::loadWorld(r.world), dc, truth, true);
    }
    OfflineParams p = readOfflineParams(base);
    p.ang_comb = r.ang_comb;
    p.sensor_height_m = r.sensor_height_m;
    p.mission.seed = static_cast<std::uint64_t>(r.seed);
    p.mission.pk.seed = static_cast<std::uint64_t>(r.seed);
    if (ini.has("sweep", "total_scans")) p.mission.total_scans = static_cast<int>(ini.integer("sweep", "total_scans", 25));
    if (ini.has("sweep", "terrestrial_res_deg")) p.terrestrial_res_deg = ini.number("sweep", "terrestrial_res_deg", 0);
    if (ini.has("sweep", "save_scans")) p.save_scans = ini.boolean("sweep", "save_scans", false);
    applyVariant(ini, "variant." + r.variant, p);
    if (fs::exists(dir)) fs::remove_all(dir);  // an unfinished run starts again
    const auto res = runOffline(r.world, truth, p, dir);
    Json j = Json::object();
    j["run"] = r.id;
    j["variant"] = r.variant;
    j["strategy"] = toString(p.mission.strategy);
    j["nbs.num_scans"] = static_cast<unsigned long>(res.scans.size());
    j["nbs.path_length_m"] = res.path_length_m;
    j["nbs.mean_decision_s"] = res.mean_decision_s;
    if (!res.scans.empty()) {
      j["coverage.S_M_terrestrial"] = res.scans.back().SM_terrestrial;
      j["coverage.S_M_lidar"] = res.scans.back().SM_lidar;
    }
    io::writeFileAtomic(dir + "/summary.json", j.dump(2) + "\n");  // written last: marks the run done
    ++S.done;
    if (progress) progress(k + 1, runs.size(), r.id);
  }

  // One CSV of every scan of every run.
  std::ostringstream csv;
  csv << "run,variant,world,disturbance,ang_comb,sensor_height_m,seed,scan,phase,path_m,S_terrestrial,S_M_terrestrial,S_lidar,S_M_lidar\n";
  // Mean S_M terrestrial per (variant, comb) and scan; final values per run.
  std::map<std::pair<std::string, int>, std::vector<std::pair<double, int>>> curves;
  std::ostringstream runs_table;
  runs_table << "| run | scans | S_M terrestrial | S_M LiDAR | path (m) |\n|---|---|---|---|---|\n";
  for (const auto& r : runs) {
    const std::string dir = out + "/" + r.id;
    const auto m = readCsv(dir + "/metrics.csv");
    const auto sp = io::readSpsCsv(dir + "/sps.csv");
    auto& curve = curves[{r.variant, r.ang_comb}];
    for (std::size_t i = 1; i < m.size() && i <= sp.size(); ++i) {
      const io::SpsRow& s = sp[i - 1];
      csv << r.id << "," << r.variant << "," << fs::path(r.world).filename().string() << "," << r.disturbance << "," << r.ang_comb
          << "," << r.sensor_height_m << "," << r.seed << "," << m[i][0] << "," << s.phase << ","
          << (s.path_m ? fmt(*s.path_m) : std::string()) << "," << m[i][1]
          << "," << m[i][2] << "," << m[i][3] << "," << m[i][4] << "\n";
      if (curve.size() < i) curve.emplace_back(0.0, 0);
      curve[i - 1].first += std::stod(m[i][2]);
      curve[i - 1].second += 1;
    }
    const auto j = Json::parse(io::readFile(dir + "/summary.json"));
    runs_table << "| " << r.id << " | " << j.find("nbs.num_scans")->number() << " | "
               << fmt(j.find("coverage.S_M_terrestrial") ? j.find("coverage.S_M_terrestrial")->number() : 0) << " | "
               << fmt(j.find("coverage.S_M_lidar") ? j.find("coverage.S_M_lidar")->number() : 0) << " | "
               << fmt(j.find("nbs.path_length_m")->number(), 1) << " |\n";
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
      const Json* v = j.find("coverage.S_M_terrestrial");
      if (!v) continue;
      auto& a = acc[key(r)];
      a.resize(vnames.size(), {0.0, 0});
      const auto k = static_cast<std::size_t>(std::find(vnames.begin(), vnames.end(), r.variant) - vnames.begin());
      a[k].first += v->number();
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
     << runs.size() << " runs (" << S.done << " run now, " << S.skipped << " finished before). Per-scan metrics: `results.csv`; "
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
  md << "\n## Runs\n\n" << runs_table.str();
  S.markdown = out + "/summary.md";
  io::writeFileAtomic(S.markdown, md.str());
  return S;
}

}  // namespace ess::pipeline
