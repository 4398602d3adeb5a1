#include "ess/pipeline/world_disturb.hpp"

#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/io/csv.hpp"
#include "ess/io/fs.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::pipeline {

DisturbSummary disturbWorld(const io::WorldFiles& w, const world::DisturbConfig& cfg,
                            const std::string& out_dir, bool overwrite) {
  io::refuseOutputOverInputs(out_dir, {w.dir});
  io::StagingDir stage(out_dir, overwrite);
  const world::Scene scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const world::DisturbResult r = world::disturbLayout(scene, w.layout, cfg);

  {
    std::ofstream o(stage.file("layout.tsv"));
    world::writeLayout(o, r.layout);
    if (!o) throw IoError(stage.file("layout.tsv") + ": write failed");
  }
  fs::copy_file(w.ini_path, stage.file("world.ini"));
  fs::create_directories(stage.file("templates"));
  for (const auto& entry : fs::directory_iterator(w.templates_dir)) {
    if (!entry.is_regular_file()) continue;
    fs::copy_file(entry.path(), stage.file("templates/" + entry.path().filename().string()));
  }
  // The 'real' preset's re-posed manipulators and unknown objects (their .parts.ini too).
  io::writeTemplates(stage.file("templates"), r.new_templates);
  DisturbSummary s;
  s.num_objects = r.layout.objects.size();
  s.num_selected = r.num_selected;
  s.num_shifted = r.num_shifted;
  s.num_failed = r.num_failed;
  s.num_removed = r.num_removed;
  s.num_reposed = r.num_reposed;
  s.num_added = r.added.size();
  // The 'real' preset's record: removed and reposed columns, added.csv.
  const bool real = cfg.preset == world::DisturbPreset::Real;
  {
    std::ostringstream csv;
    csv << "name,dx_m,dy_m,dz_m,dyaw_rad,shifted" << (real ? ",removed,reposed" : "") << "\n";
    char buf[256];
    for (const auto& d : r.deviations) {
      std::snprintf(buf, sizeof buf, ",%.6f,%.6f,%.6f,%.6f,%s", d.dx_m, d.dy_m, d.dz_m, d.dyaw_rad,
                    d.shifted ? "yes" : "no");
      csv << io::csvField(d.name) << buf;
      if (real) csv << (d.removed ? ",yes" : ",no") << (d.reposed ? ",yes" : ",no");
      csv << "\n";
      s.max_offset_m = std::max(s.max_offset_m, std::hypot(d.dx_m, d.dy_m));
    }
    io::writeFileAtomic(stage.file("ground_truth.csv"), csv.str());
  }
  if (real) {
    std::ostringstream csv;
    csv << "name,template,x_m,y_m,yaw_rad,size_x_m,size_y_m,height_m\n";
    char buf[256];
    for (const auto& a : r.added) {
      std::snprintf(buf, sizeof buf, ",%.6f,%.6f,%.6f,%.3f,%.3f,%.3f\n", a.x_m, a.y_m, a.yaw_rad, a.size_x_m,
                    a.size_y_m, a.height_m);
      csv << io::csvField(a.name) << "," << io::csvField(a.template_name) << buf;
    }
    io::writeFileAtomic(stage.file("added.csv"), csv.str());
    std::ostringstream rp;
    rp << "name,template,a1_rad,a2_rad,a3_rad,a5_rad\n";
    for (const auto& d : r.deviations) {
      if (!d.reposed) continue;
      std::snprintf(buf, sizeof buf, ",%.6f,%.6f,%.6f,%.6f\n", d.joints.a1_rad, d.joints.a2_rad, d.joints.a3_rad,
                    d.joints.a5_rad);
      rp << io::csvField(d.name) << "," << io::csvField(d.template_name) << buf;
    }
    io::writeFileAtomic(stage.file("reposed.csv"), rp.str());
  }
  Json j = Json::object();
  j["format"] = "ess-disturb/1";
  j["source_world"] = w.dir;
  j["preset"] = world::toString(cfg.preset);
  j["seed"] = static_cast<unsigned long long>(cfg.seed);
  j["objects"] = static_cast<unsigned long>(s.num_objects);
  j["selected"] = static_cast<unsigned long>(s.num_selected);
  j["shifted"] = static_cast<unsigned long>(s.num_shifted);
  j["placement_failed"] = static_cast<unsigned long>(s.num_failed);
  if (real) {
    j["removed"] = static_cast<unsigned long>(s.num_removed);
    j["reposed"] = static_cast<unsigned long>(s.num_reposed);
    j["added"] = static_cast<unsigned long>(s.num_added);
  }
  j["max_offset_m"] = s.max_offset_m;
  io::writeFileAtomic(stage.file("disturb.json"), j.dump(2) + "\n");
  stage.commit();
  return s;
}

}  // namespace ess::pipeline
