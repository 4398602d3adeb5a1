#include "ess/pipeline/world_generate.hpp"

#include "ess/common/log.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/grid_io.hpp"
#include "ess/io/mesh_io.hpp"
#include "ess/pipeline/pictures.hpp"
#include "ess/world/projection.hpp"
#include "ess/world/sampling.hpp"
#include "ess/world/voxel_grid.hpp"

#include <filesystem>
#include <map>
#include <stdexcept>

namespace fs = std::filesystem;

namespace ess::pipeline {
namespace {

Json vec3(const Eigen::Vector3d& v) {
  Json a = Json::array();
  for (int k = 0; k < 3; ++k) a.push_back(v[k]);
  return a;
}

// Faces that rest on the floor facing down can never be scanned: leave them out of the reference.
world::Mesh visibleSurface(const world::Mesh& m) {
  world::Mesh out;
  out.vertices = m.vertices;
  for (const auto& f : m.faces) {
    const Eigen::Vector3d& a = m.vertices[f[0]];
    const Eigen::Vector3d n = (m.vertices[f[1]] - a).cross(m.vertices[f[2]] - a);
    const double zmax = std::max({a.z(), m.vertices[f[1]].z(), m.vertices[f[2]].z()});
    if (n.norm() > 0 && n.z() / n.norm() < -0.99 && zmax < 0.005) continue;
    out.faces.push_back(f);
  }
  return out;
}

}  // namespace

void declare(params::Schema& s, GenerateOptions& o) {
  s.section("generate", "Parameters of `ess-world generate`. Command-line flags override them.");
  s.number("resolution_m", o.resolution_m, "m", params::atLeast(0.005),
           "voxel edge of the occupancy model and OctoMap (thesis: 0.1 factory, 0.02 cell)");
  s.number("density_per_m2", o.density_per_m2, "points per m^2", params::positive(),
           "reference cloud density (10000 = 1 point per cm^2, App. A.3)");
  s.number("projection_z_min_m", o.projection_z_min_m, "m", params::any(),
           "lower end of the z band projected into the 2D grid (Sec. 3.3.1; the robot drives over anything lower)");
  s.number("projection_z_max_m", o.projection_z_max_m, "m", params::any(),
           "upper end of the projected band (the robot is no taller)");
  s.count("seed", o.seed, "integer", "seed of the surface sampling");
  s.boolean("write_cloud_ply", o.write_cloud_ply, "also write the reference cloud as PLY (PCD is always written)");
  s.boolean("skip_hidden_bottoms", o.skip_hidden_bottoms, "leave out faces that face down onto the floor (never visible)");
  s.check([&o] {
    if (!(o.projection_z_max_m > o.projection_z_min_m))
      throw std::invalid_argument("projection z band is empty (projection_z_max_m must exceed projection_z_min_m)");
    // The floor's voxels have their centre at resolution / 2: inside the band they would make the
    // whole 2D map an obstacle.
    if (0.5 * o.resolution_m >= o.projection_z_min_m - 1e-9)
      throw std::invalid_argument("resolution_m = " + params::formatNumber(o.resolution_m) +
                                  " puts the floor voxels' centres (z " + params::formatNumber(0.5 * o.resolution_m) +
                                  ") inside the projection band from projection_z_min_m = " +
                                  params::formatNumber(o.projection_z_min_m) +
                                  ": use a finer resolution or raise projection_z_min_m");
  });
}

void GenerateOptions::checkValid() const {
  GenerateOptions copy = *this;
  params::Schema s;
  declare(s, copy);
  s.validate();
}

Json generateWorld(const io::WorldFiles& w, const std::string& out_dir, const GenerateOptions& opt,
                   const StepProgress& progress) {
  opt.checkValid();
  io::refuseOutputOverInputs(out_dir, {w.dir});
  auto report = [&](const std::string& step, std::size_t d, std::size_t t) {
    if (progress) progress(step, d, t);
  };
  io::StagingDir stage(out_dir, opt.overwrite);

  const world::Scene scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const auto overlaps = world::findFootprintOverlaps(scene);
  for (const auto& [a, b] : overlaps)
    log::warn(w.layout_path, ":", w.layout.objects[a].line, ": object '", scene.objects[a].name,
              "' overlaps ", b >= 0 ? "'" + scene.objects[b].name + "'" : std::string("a pillar"));

  // Mesh with a per-face object id (-1: hall shell).
  world::Mesh mesh = scene.shell;
  std::vector<std::int32_t> face_ids(scene.shell.numTriangles(), -1);
  for (const auto& o : scene.objects) {
    mesh.append(o.mesh);
    face_ids.insert(face_ids.end(), o.mesh.numTriangles(), o.id);
  }
  io::writePly(stage.file("mesh.ply"), mesh, &face_ids);

  // Reference cloud of the objects (App. A.3).
  world::LabeledCloud cloud;
  std::mt19937_64 rng(opt.seed);
  std::vector<std::size_t> points_per_object(scene.objects.size(), 0);
  double sampled_area = 0;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto before = cloud.size();
    const world::Mesh surf = opt.skip_hidden_bottoms ? visibleSurface(scene.objects[i].mesh) : scene.objects[i].mesh;
    sampled_area += surf.area();
    world::sampleSurface(surf, opt.density_per_m2, scene.objects[i].id, rng, cloud);
    points_per_object[i] = cloud.size() - before;
    report("sampling", i + 1, scene.objects.size());
  }
  io::writePcd(stage.file("reference_cloud.pcd"), cloud);
  if (opt.write_cloud_ply) io::writeCloudPly(stage.file("reference_cloud.ply"), cloud);

  // Voxel model: shell and objects, surface voxels.
  const world::GridGeometry geom = world::checkedCovering(scene.bounds(), opt.resolution_m, "[generate] resolution_m (--resolution)");
  world::VoxelGrid grid(geom);
  world::voxelizeSurface(scene.shell, grid);
  const std::size_t shell_voxels = grid.countOccupied();
  std::vector<std::size_t> voxels_per_object(scene.objects.size(), 0);
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    voxels_per_object[i] = world::voxelizeSurface(scene.objects[i].mesh, grid);
    report("voxelizing", i + 1, scene.objects.size());
  }
  const std::size_t occupied = grid.countOccupied();
  io::writeGrid(stage.file("occupancy.grid"), grid);
  report("octomap", 0, 1);
  const std::size_t bt_voxels = io::writeOctomapBt(stage.file("world.bt"), grid);
  report("octomap", 1, 1);

  const world::Grid2D proj = world::projectOccupancy(grid, opt.projection_z_min_m, opt.projection_z_max_m);
  io::writeGridMap(stage.file("projection.pgm"), stage.file("projection.yaml"), proj);
  drawProjectionPicture(stage.file("projection.png"), proj, scene,
                        fs::path(w.dir).filename().string() + ": 2D projection z " +
                            std::to_string(opt.projection_z_min_m).substr(0, 4) + "-" +
                            std::to_string(opt.projection_z_max_m).substr(0, 4) + " m");

  fs::copy_file(w.layout_path, stage.file("layout.tsv"));
  fs::copy_file(w.ini_path, stage.file("world.ini"));

  // Manifest.
  Json m = Json::object();
  m["format"] = "ess-world-manifest/1";
  m["world_dir"] = w.dir;
  m["resolution_m"] = opt.resolution_m;
  m["density_per_m2"] = opt.density_per_m2;
  m["seed"] = static_cast<unsigned long long>(opt.seed);
  Json& hall = m["hall"];
  hall["x_min_m"] = w.hall.x_min_m;
  hall["x_max_m"] = w.hall.x_max_m;
  hall["y_min_m"] = w.hall.y_min_m;
  hall["y_max_m"] = w.hall.y_max_m;
  hall["height_m"] = w.hall.height_m;
  hall["size_m"] = vec3({w.hall.x_max_m - w.hall.x_min_m, w.hall.y_max_m - w.hall.y_min_m, w.hall.height_m});
  hall["pillars"] = static_cast<unsigned long>(w.hall.pillars.size());
  hall["start_xy_m"] = Json::array({w.hall.start_xy.x(), w.hall.start_xy.y()});
  Json& counts = m["counts"];
  counts["objects"] = static_cast<unsigned long>(scene.objects.size());
  counts["templates"] = static_cast<unsigned long>(w.templates.size());
  counts["triangles"] = static_cast<unsigned long>(mesh.numTriangles());
  counts["reference_points"] = static_cast<unsigned long>(cloud.size());
  counts["reference_area_m2"] = sampled_area;
  counts["occupied_voxels"] = static_cast<unsigned long>(occupied);
  counts["shell_voxels"] = static_cast<unsigned long>(shell_voxels);
  counts["octomap_voxels"] = static_cast<unsigned long>(bt_voxels);
  counts["projection_occupied_cells"] = static_cast<unsigned long>(proj.countOccupied());
  counts["footprint_overlaps"] = static_cast<unsigned long>(overlaps.size());
  std::map<std::string, std::size_t> by_cat;
  for (const auto& o : scene.objects) ++by_cat[o.category];
  Json& cats = m["categories"];
  for (const auto& [c, n] : by_cat) cats[c] = static_cast<unsigned long>(n);
  Json& g = m["grid"];
  g["origin_m"] = vec3(geom.origin);
  g["size"] = Json::array({geom.size.x(), geom.size.y(), geom.size.z()});
  Json& tpl = m["templates"];
  tpl = Json::array();
  for (const auto& [name, t] : w.templates) {
    Json j = Json::object();
    j["name"] = name;
    j["category"] = t.category;
    j["triangles"] = static_cast<unsigned long>(t.mesh.numTriangles());
    const auto b = t.mesh.bounds();
    j["bbox_min_m"] = vec3(b.min);
    j["bbox_max_m"] = vec3(b.max);
    tpl.push_back(j);
  }
  Json& objs = m["objects"];
  objs = Json::array();
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& o = scene.objects[i];
    const auto& row = w.layout.objects[i];
    Json j = Json::object();
    j["id"] = o.id;
    j["name"] = o.name;
    j["template"] = o.template_name;
    j["category"] = o.category;
    j["xyz_m"] = vec3(row.xyz);
    j["rpy_rad"] = vec3(row.rpy);
    j["bbox_min_m"] = vec3(o.bounds.min);
    j["bbox_max_m"] = vec3(o.bounds.max);
    j["triangles"] = static_cast<unsigned long>(o.mesh.numTriangles());
    j["reference_points"] = static_cast<unsigned long>(points_per_object[i]);
    j["new_voxels"] = static_cast<unsigned long>(voxels_per_object[i]);
    objs.push_back(j);
  }
  Json& files = m["files"];
  files["mesh"] = "mesh.ply";
  files["reference_cloud_pcd"] = "reference_cloud.pcd";
  if (opt.write_cloud_ply) files["reference_cloud_ply"] = "reference_cloud.ply";
  files["occupancy_grid"] = "occupancy.grid";
  files["octomap"] = "world.bt";
  files["projection_grid"] = "projection.pgm";
  files["projection_yaml"] = "projection.yaml";
  files["projection_png"] = "projection.png";
  io::writeFileAtomic(stage.file("manifest.json"), m.dump(2) + "\n");
  stage.commit();
  return m;
}

}  // namespace ess::pipeline
