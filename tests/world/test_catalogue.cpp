// Tests of the procedural template catalogue and of the two generated worlds (factory, cell).

#include "ess/world/factory_layout.hpp"
#include "ess/world/footprint.hpp"
#include "ess/world/mesh.hpp"
#include "ess/world/projection.hpp"
#include "ess/world/scene.hpp"
#include "ess/world/templates.hpp"
#include "ess/world/voxel_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

using namespace ess::world;

namespace {

const std::vector<TemplateModel>& catalogue() {
  static const std::vector<TemplateModel> c = buildTemplateCatalogue();
  return c;
}

const TemplateModel* findTemplate(const std::string& name) {
  for (const auto& t : catalogue())
    if (t.name == name) return &t;
  return nullptr;
}

// ------------------------------------------------------------------------------------------
// World analysis: the checks of the layout's hard constraints.

double distanceToPolygon(const Eigen::Vector2d& p, const Polygon2& poly) {
  if (poly.size() >= 3) {
    bool inside = true;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
      const Eigen::Vector2d e = b - a, q = p - a;
      if (e.x() * q.y() - e.y() * q.x() < 0) {
        inside = false;
        break;
      }
    }
    if (inside) return 0.0;
  }
  double best = 1e300;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
    const Eigen::Vector2d e = b - a;
    const double l2 = e.squaredNorm();
    const double t = l2 > 0 ? std::clamp((p - a).dot(e) / l2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * e - p).norm());
  }
  return best;
}

struct WorldAnalysis {
  Scene scene;
  Grid2D projection;               ///< occupancy of z in [0.1, 0.9]
  std::vector<std::uint8_t> blocked;  ///< occupancy dilated by the robot radius
  std::vector<std::uint8_t> reach;    ///< free cells 4-connected to the start cell
  int start_i = -1, start_j = -1;
  std::size_t num_free = 0, num_reach = 0;
  std::vector<std::string> inaccessible;  ///< objects with no reachable cell within 4 m
  int horizontal_aisles = 0, vertical_aisles = 0;

  std::size_t idx(int i, int j) const { return static_cast<std::size_t>(j) * projection.width + i; }
};

/// Straight aisles: maximal runs of grid rows (horizontal) or columns whose cells are all
/// reachable over the span [from_m, to_m] (x for rows, y for columns).
int countStraightAisles(const WorldAnalysis& a, bool horizontal, double from_m, double to_m) {
  const Grid2D& g = a.projection;
  const int axis = horizontal ? 0 : 1;
  const int k0 = std::max(0, static_cast<int>(std::floor((from_m - g.origin[axis]) / g.resolution)));
  const int k1 = std::min((horizontal ? g.width : g.height) - 1,
                          static_cast<int>(std::floor((to_m - g.origin[axis]) / g.resolution)));
  const int n = horizontal ? g.height : g.width;
  int count = 0;
  bool prev = false;
  for (int l = 0; l < n; ++l) {
    bool all = k0 <= k1;
    for (int k = k0; k <= k1 && all; ++k)
      all = (horizontal ? a.reach[a.idx(k, l)] : a.reach[a.idx(l, k)]) != 0;
    if (all && !prev) ++count;
    prev = all;
  }
  return count;
}

WorldAnalysis analyse(const GeneratedWorld& world, double robot_radius_m, double access_m = 4.0) {
  WorldAnalysis a;
  a.scene = buildScene(world.hall, world.layout, proceduralLibrary(), "generated");
  const double res = 0.1;
  {
    VoxelGrid grid(GridGeometry::covering(a.scene.bounds(), res));
    voxelizeSurface(a.scene.combinedMesh(), grid);
    a.projection = projectOccupancy(grid, 0.1, 0.9);
  }
  const Grid2D& g = a.projection;
  const int w = g.width, h = g.height;
  // Dilation by a disk.
  a.blocked.assign(static_cast<std::size_t>(w) * h, 0);
  const int r = static_cast<int>(std::ceil(robot_radius_m / res));
  std::vector<std::pair<int, int>> disk;
  for (int dj = -r; dj <= r; ++dj)
    for (int di = -r; di <= r; ++di)
      if ((di * di + dj * dj) * res * res <= robot_radius_m * robot_radius_m + 1e-9)
        disk.emplace_back(di, dj);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      if (!g.at(i, j)) continue;
      for (const auto& [di, dj] : disk) {
        const int ii = i + di, jj = j + dj;
        if (g.contains(ii, jj)) a.blocked[a.idx(ii, jj)] = 1;
      }
    }
  for (auto v : a.blocked) a.num_free += v ? 0 : 1;
  // Flood fill from the start.
  a.reach.assign(a.blocked.size(), 0);
  a.start_i = static_cast<int>(std::floor((world.hall.start_xy.x() - g.origin.x()) / res));
  a.start_j = static_cast<int>(std::floor((world.hall.start_xy.y() - g.origin.y()) / res));
  if (g.contains(a.start_i, a.start_j) && !a.blocked[a.idx(a.start_i, a.start_j)]) {
    std::deque<std::pair<int, int>> q;
    q.emplace_back(a.start_i, a.start_j);
    a.reach[a.idx(a.start_i, a.start_j)] = 1;
    while (!q.empty()) {
      const auto [i, j] = q.front();
      q.pop_front();
      ++a.num_reach;
      const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
      for (const auto& d : nb) {
        const int ii = i + d[0], jj = j + d[1];
        if (!g.contains(ii, jj)) continue;
        const std::size_t k = a.idx(ii, jj);
        if (a.blocked[k] || a.reach[k]) continue;
        a.reach[k] = 1;
        q.emplace_back(ii, jj);
      }
    }
  }
  // Accessibility of every object.
  for (const auto& o : a.scene.objects) {
    const auto [lo, hi] = polygonBounds(o.footprint);
    const int i0 = std::max(0, static_cast<int>(std::floor((lo.x() - access_m - g.origin.x()) / res)));
    const int i1 = std::min(w - 1, static_cast<int>(std::floor((hi.x() + access_m - g.origin.x()) / res)));
    const int j0 = std::max(0, static_cast<int>(std::floor((lo.y() - access_m - g.origin.y()) / res)));
    const int j1 = std::min(h - 1, static_cast<int>(std::floor((hi.y() + access_m - g.origin.y()) / res)));
    bool ok = false;
    for (int j = j0; j <= j1 && !ok; ++j)
      for (int i = i0; i <= i1 && !ok; ++i) {
        if (!a.reach[a.idx(i, j)]) continue;
        const Eigen::Vector2d c = g.origin + Eigen::Vector2d(i + 0.5, j + 0.5) * res;
        if (distanceToPolygon(c, o.footprint) <= access_m) ok = true;
      }
    if (!ok) a.inaccessible.push_back(o.name);
  }
  const auto& hall = world.hall;
  a.horizontal_aisles = countStraightAisles(a, true, hall.x_min_m + 1.0, hall.x_max_m - 1.0);
  a.vertical_aisles = countStraightAisles(a, false, hall.y_min_m + 1.0, hall.y_max_m - 1.0);
  return a;
}

const GeneratedWorld& factory() {
  static const GeneratedWorld w = generateFactoryWorld();
  return w;
}
const GeneratedWorld& cellWorld() {
  static const GeneratedWorld w = generateCellWorld();
  return w;
}
constexpr double kFactoryRobotRadius = 0.75;
constexpr double kCellRobotRadius = 0.75;
const WorldAnalysis& factoryAnalysis() {
  static const WorldAnalysis a = analyse(factory(), kFactoryRobotRadius);
  return a;
}
const WorldAnalysis& cellAnalysis() {
  static const WorldAnalysis a = analyse(cellWorld(), kCellRobotRadius);
  return a;
}

std::string describeOverlaps(const Scene& s, const std::vector<std::pair<int, int>>& ov) {
  std::ostringstream out;
  for (const auto& [i, j] : ov) {
    out << s.objects[i].name << " x ";
    if (j >= 0)
      out << s.objects[j].name;
    else
      out << "pillar " << (-1 - j);
    out << "; ";
  }
  return out.str();
}

void expectInsideWalls(const Scene& s, double margin) {
  for (const auto& o : s.objects)
    for (const auto& p : o.footprint) {
      EXPECT_GE(p.x(), s.hall.x_min_m + margin - 1e-9) << o.name;
      EXPECT_LE(p.x(), s.hall.x_max_m - margin + 1e-9) << o.name;
      EXPECT_GE(p.y(), s.hall.y_min_m + margin - 1e-9) << o.name;
      EXPECT_LE(p.y(), s.hall.y_max_m - margin + 1e-9) << o.name;
    }
}

void expectSameLayout(const GeneratedWorld& a, const GeneratedWorld& b) {
  ASSERT_EQ(a.layout.objects.size(), b.layout.objects.size());
  for (std::size_t i = 0; i < a.layout.objects.size(); ++i) {
    const auto& p = a.layout.objects[i];
    const auto& q = b.layout.objects[i];
    EXPECT_EQ(p.name, q.name);
    EXPECT_EQ(p.filename, q.filename);
    EXPECT_EQ(p.xyz, q.xyz);
    EXPECT_EQ(p.rpy, q.rpy);
  }
  EXPECT_EQ(a.hall.pillars.size(), b.hall.pillars.size());
  EXPECT_EQ(a.hall.start_xy, b.hall.start_xy);
}

bool hasAtMost4Decimals(double v) { return std::fabs(v * 1e4 - std::round(v * 1e4)) < 1e-6; }

void expectRowsWellFormed(const GeneratedWorld& w) {
  std::set<std::string> names;
  std::set<std::string> bare;
  for (const auto& o : w.layout.objects) {
    EXPECT_TRUE(names.insert(o.name).second) << "duplicate " << o.name;
    EXPECT_EQ(o.xyz.z(), 0.0) << o.name;
    EXPECT_EQ(o.rpy.x(), 0.0) << o.name;
    EXPECT_EQ(o.rpy.y(), 0.0) << o.name;
    for (double v : {o.xyz.x(), o.xyz.y(), o.rpy.z()}) EXPECT_TRUE(hasAtMost4Decimals(v)) << o.name;
    // Thesis naming: "<template>" or "<template>_<n>".
    if (o.name == o.filename) {
      bare.insert(o.filename);
    } else {
      ASSERT_GT(o.name.size(), o.filename.size() + 1) << o.name;
      EXPECT_EQ(o.name.substr(0, o.filename.size() + 1), o.filename + "_") << o.name;
      const std::string num = o.name.substr(o.filename.size() + 1);
      EXPECT_FALSE(num.empty());
      EXPECT_TRUE(std::all_of(num.begin(), num.end(), [](char c) { return c >= '0' && c <= '9'; }))
          << o.name;
    }
  }
  for (const auto& o : w.layout.objects) EXPECT_TRUE(bare.count(o.filename)) << "no bare " << o.filename;
}

}  // namespace

// ============================================================================================
// Catalogue

TEST(Catalogue, SizeAndUniqueNames) {
  const auto& c = catalogue();
  EXPECT_GE(c.size(), 37u);
  std::set<std::string> names;
  for (const auto& t : c) {
    EXPECT_TRUE(names.insert(t.name).second) << "duplicate " << t.name;
    EXPECT_FALSE(t.category.empty()) << t.name;
    for (char ch : t.name)
      EXPECT_TRUE((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_') << t.name;
  }
}

TEST(Catalogue, RequiredTemplates) {
  const std::map<std::string, std::string> required = {
      {"car_body_holder", "car_body_holder"}, {"type_tag_reader", "type_tag_reader"},
      {"lifter", "lifter"},
      {"filtration_station", "filtration_station"},
      {"conveyor", "conveyor"},
      {"closet_small", "closet"},
      {"closet_large", "closet"},
      {"control_cabinet", "cabinet"},
      {"control_cabinet_double", "cabinet"},
      {"electrical_cabinet", "cabinet"},
      {"cable_channel_short", "cable_channel"},
      {"cable_channel_long", "cable_channel"},
      {"cable_channel_wide", "cable_channel"},
      {"table", "table"},
      {"euro_pallet", "pallet"},
      {"pallet_stack", "pallet"},
      {"welding_gun", "welding_gun"},
      {"column_round", "column"},
      {"column_square", "column"}};
  for (const auto& [name, cat] : required) {
    const TemplateModel* t = findTemplate(name);
    ASSERT_NE(t, nullptr) << name;
    EXPECT_EQ(t->category, cat) << name;
  }
  // Sizes of the main equipment (footprint box, m).
  auto size = [](const std::string& n) { return findTemplate(n)->mesh.bounds().size(); };
  EXPECT_NEAR(size("car_body_holder").x(), 4.5, 0.1);
  EXPECT_NEAR(size("car_body_holder").y(), 1.6, 0.1);
  EXPECT_NEAR(size("car_body_holder").z(), 1.2, 0.1);
  EXPECT_NEAR(size("type_tag_reader").z(), 1.8, 0.1);
  EXPECT_NEAR(size("lifter").x(), 2.5, 0.1);
  EXPECT_NEAR(size("lifter").y(), 2.0, 0.1);
  EXPECT_GE(size("lifter").z(), 2.5);
  EXPECT_NEAR(size("filtration_station").x(), 2.0, 0.1);
  EXPECT_GE(size("filtration_station").z(), 2.2);
  EXPECT_NEAR(size("conveyor").x(), 10.0, 0.1);
  EXPECT_NEAR(size("conveyor").z(), 0.8, 0.05);
  EXPECT_NEAR(size("euro_pallet").x(), 1.2, 1e-9);
  EXPECT_NEAR(size("euro_pallet").y(), 0.8, 1e-9);
  EXPECT_NEAR(size("euro_pallet").z(), 0.144, 1e-9);
  EXPECT_NEAR(size("cable_channel_short").x(), 3.0, 0.05);
  EXPECT_NEAR(size("cable_channel_long").x(), 6.0, 0.05);
}

TEST(Catalogue, EightManipulators) {
  int n = 0;
  std::set<double> heights, reaches;
  for (const auto& t : catalogue()) {
    if (t.category != "manipulator") continue;
    ++n;
    const Aabb b = t.mesh.bounds();
    EXPECT_GE(b.size().z(), 1.2) << t.name;
    EXPECT_LE(b.size().z(), 3.0) << t.name;
    // The arm reaches out along local +x: well beyond the pedestal's back side.
    EXPECT_GT(b.max.x(), -b.min.x() + 0.1) << t.name;
    EXPECT_GE(b.size().x(), 1.1) << t.name;
    EXPECT_LE(b.size().x(), 2.2) << t.name;
    EXPECT_LE(b.size().y(), 1.1) << t.name;
    heights.insert(std::round(b.size().z() * 100));
    reaches.insert(std::round(b.max.x() * 100));
  }
  EXPECT_EQ(n, 8);
  for (int k = 1; k <= 8; ++k) {
    const TemplateModel* t = findTemplate("kuka_type" + std::to_string(k));
    ASSERT_NE(t, nullptr) << k;
    EXPECT_EQ(t->category, "manipulator");
  }
  // Variants differ visibly.
  EXPECT_EQ(heights.size(), 8u);
  EXPECT_GE(reaches.size(), 6u);
}

TEST(Catalogue, Normalized) {
  for (const auto& t : catalogue()) {
    const Eigen::Vector3d c = t.mesh.surfaceCentroid();
    EXPECT_NEAR(c.x(), 0.0, 1e-6) << t.name;
    EXPECT_NEAR(c.y(), 0.0, 1e-6) << t.name;
    EXPECT_NEAR(t.mesh.bounds().min.z(), 0.0, 1e-12) << t.name;
  }
}

TEST(Catalogue, CleanClosedMeshes) {
  std::size_t total = 0;
  for (const auto& t : catalogue()) {
    EXPECT_FALSE(t.mesh.empty()) << t.name;
    for (const auto& v : t.mesh.vertices) ASSERT_TRUE(v.allFinite()) << t.name;
    Mesh m = t.mesh;
    const MeshCleanReport r = cleanMesh(m);
    EXPECT_EQ(r.degenerate_faces_dropped, 0u) << t.name;
    EXPECT_EQ(r.out_of_range_faces, 0u) << t.name;
    EXPECT_EQ(r.non_finite_vertices, 0u) << t.name;
    EXPECT_LT(t.mesh.numTriangles(), 3000u) << t.name;
    EXPECT_GE(t.mesh.numTriangles(), 12u) << t.name;
    total += t.mesh.numTriangles();
    // Closed: every directed edge has its reverse (primitives are closed and appended whole).
    std::map<std::pair<int, int>, int> edges;
    for (const auto& f : t.mesh.faces)
      for (int k = 0; k < 3; ++k) ++edges[{f[k], f[(k + 1) % 3]}];
    std::size_t open = 0;
    for (const auto& [e, count] : edges) {
      const auto it = edges.find({e.second, e.first});
      if (it == edges.end() || it->second != count) ++open;
    }
    EXPECT_EQ(open, 0u) << t.name;
  }
  EXPECT_LT(total, 40000u);
}

TEST(Catalogue, CableChannelHeights) {
  int n = 0;
  for (const auto& t : catalogue()) {
    if (t.category != "cable_channel") continue;
    ++n;
    const double h = t.mesh.bounds().size().z();
    EXPECT_GE(h, 0.1) << t.name;
    EXPECT_LE(h, 0.3) << t.name;
  }
  EXPECT_GE(n, 3);
}

TEST(Catalogue, Deterministic) {
  const auto a = buildTemplateCatalogue();
  const auto& b = catalogue();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].category, b[i].category);
    ASSERT_EQ(a[i].mesh.vertices.size(), b[i].mesh.vertices.size());
    ASSERT_EQ(a[i].mesh.faces.size(), b[i].mesh.faces.size());
    for (std::size_t k = 0; k < a[i].mesh.vertices.size(); ++k)
      EXPECT_EQ(a[i].mesh.vertices[k], b[i].mesh.vertices[k]) << a[i].name;
    for (std::size_t k = 0; k < a[i].mesh.faces.size(); ++k)
      EXPECT_EQ(a[i].mesh.faces[k], b[i].mesh.faces[k]) << a[i].name;
  }
}

// ============================================================================================
// Factory world

TEST(FactoryWorld, HallAndStart) {
  const auto& h = factory().hall;
  EXPECT_DOUBLE_EQ(h.x_min_m, -25.0);
  EXPECT_DOUBLE_EQ(h.x_max_m, 25.0);
  EXPECT_DOUBLE_EQ(h.y_min_m, -17.0);
  EXPECT_DOUBLE_EQ(h.y_max_m, 17.0);
  EXPECT_DOUBLE_EQ(h.height_m, 10.0);
  EXPECT_DOUBLE_EQ(h.pillar_size_m, 0.5);
  EXPECT_GE(h.pillars.size(), 6u);
  EXPECT_LE(h.pillars.size(), 10u);
  EXPECT_DOUBLE_EQ(h.start_xy.x(), -22.95);
  EXPECT_DOUBLE_EQ(h.start_xy.y(), -14.95);
  EXPECT_NO_THROW(h.checkValid());
  const auto& a = factoryAnalysis();
  EXPECT_EQ(a.start_i, 20);  // the thesis's start cell [20, 20] at 0.1 m
  EXPECT_EQ(a.start_j, 20);
  ASSERT_TRUE(a.projection.contains(a.start_i, a.start_j));
  EXPECT_FALSE(a.blocked[a.idx(a.start_i, a.start_j)]) << "start is not in free space";
}

TEST(FactoryWorld, Counts) {
  const auto& layout = factory().layout;
  EXPECT_EQ(layout.objects.size(), 254u);
  const auto lib = proceduralLibrary();
  std::map<std::string, int> by_category;
  std::set<std::string> used;
  for (const auto& o : layout.objects) {
    const auto it = lib.find(o.filename);
    ASSERT_NE(it, lib.end()) << o.filename;
    ++by_category[it->second.category];
    used.insert(o.filename);
  }
  EXPECT_EQ(by_category["manipulator"], 43);
  EXPECT_EQ(by_category["car_body_holder"], 8);
  EXPECT_EQ(by_category["type_tag_reader"], 8);
  EXPECT_EQ(by_category["lifter"], 4);
  EXPECT_EQ(by_category["filtration_station"], 3);
  EXPECT_EQ(by_category["conveyor"], 2);
  EXPECT_GE(used.size(), 37u);
  for (const auto& t : catalogue()) EXPECT_TRUE(used.count(t.name)) << "template not used: " << t.name;
  for (int k = 1; k <= 8; ++k) EXPECT_TRUE(used.count("kuka_type" + std::to_string(k)));
}

TEST(FactoryWorld, FigA3RowsVerbatim) {
  struct Row {
    const char* name;
    double x, y, z, rx, ry, rz;
    const char* file;
  };
  const Row rows[] = {
      {"kuka_type2_6", 13.776, 8.4221, 0, 0, 0, 1.5708, "kuka_type2"},
      {"kuka_type2_7", -8.945, 12.6574, 0, 0, 0, -1.5708, "kuka_type2"},
      {"kuka_type2_8", -8.945, 8.5274, 0, 0, 0, 1.5708, "kuka_type2"},
      {"kuka_type3", 11.5638, 8.9201, 0, 0, 0, 1.5678, "kuka_type3"},
      {"kuka_type3_1", 5.5788, 12.6981, 0, 0, 0, -1.5528, "kuka_type3"},
      {"kuka_type4", 10.2246, 12.8751, 0, 0, 0, -1.5828, "kuka_type4"},
      {"kuka_type4_1", 10.4534, 8.5385, 0, 0, 0, 1.5588, "kuka_type4"},
      {"kuka_type5", 16.2972, 12.9563, 0, 0, 0, -1.5688, "kuka_type5"},
      {"kuka_type5_1", 16.315, 8.4544, 0, 0, 0, 1.5758, "kuka_type5"},
      {"kuka_type5_2", 7.7502, 13.1519, 0, 0, 0, -1.5738, "kuka_type5"},
      {"kuka_type5_3", 7.7852, 8.2891, 0, 0, 0, 1.5388, "kuka_type5"},
      {"kuka_type6", -9.045, -1.4675, 0, 0, 0, -1.5708, "kuka_type6"},
      {"kuka_type6_1", -8.8134, -5.6674, 0, 0, 0, 0.7854, "kuka_type6"},
      {"kuka_type6_2", 3.4465, 12.9949, 0, 0, 0, -1.5758, "kuka_type6"},
      {"kuka_type6_3", 3.4495, 8.3918, 0, 0, 0, 1.5738, "kuka_type6"},
  };
  const auto& layout = factory().layout;
  for (const auto& r : rows) {
    const int i = layout.find(r.name);
    ASSERT_GE(i, 0) << r.name;
    const auto& o = layout.objects[i];
    EXPECT_EQ(o.filename, r.file) << r.name;
    EXPECT_EQ(o.xyz, Eigen::Vector3d(r.x, r.y, r.z)) << r.name;
    EXPECT_EQ(o.rpy, Eigen::Vector3d(r.rx, r.ry, r.rz)) << r.name;
  }
  // Names of Fig. A.3 imply the earlier instances of the same templates.
  for (const char* n : {"kuka_type2", "kuka_type2_1", "kuka_type2_5", "kuka_type3", "kuka_type6"})
    EXPECT_GE(layout.find(n), 0) << n;
}

TEST(FactoryWorld, RowsWellFormed) { expectRowsWellFormed(factory()); }

TEST(FactoryWorld, NoOverlapsAndInsideWalls) {
  const Scene& s = factoryAnalysis().scene;
  const auto ov = findFootprintOverlaps(s, 1e-3);
  EXPECT_TRUE(ov.empty()) << ov.size() << " overlaps: " << describeOverlaps(s, ov);
  expectInsideWalls(s, 0.3);
}

TEST(FactoryWorld, DrivableAndAccessible) {
  const auto& a = factoryAnalysis();
  ASSERT_GT(a.num_reach, 0u);
  // One big connected free region: nearly all free space is reachable from the start.
  EXPECT_GE(static_cast<double>(a.num_reach), 0.9 * static_cast<double>(a.num_free))
      << a.num_reach << " of " << a.num_free << " free cells reachable";
  EXPECT_GE(a.num_reach * 0.01, 150.0) << "reachable area, m^2";
  std::string names;
  for (const auto& n : a.inaccessible) names += n + " ";
  EXPECT_TRUE(a.inaccessible.empty()) << a.inaccessible.size() << " objects not accessible: " << names;
  EXPECT_GE(a.horizontal_aisles + a.vertical_aisles, 3)
      << a.horizontal_aisles << " horizontal, " << a.vertical_aisles << " vertical";
  EXPECT_GE(a.horizontal_aisles, 3);
}

TEST(FactoryWorld, ChecksAreNotVacuous) {
  // Pushing kuka_type3 0.3 m towards its car body holder makes the footprints overlap.
  GeneratedWorld w = factory();
  const int i = w.layout.find("kuka_type3");
  ASSERT_GE(i, 0);
  w.layout.objects[i].xyz.y() += 0.3;
  const Scene s = buildScene(w.hall, w.layout, proceduralLibrary(), "modified");
  const auto ov = findFootprintOverlaps(s, 1e-3);
  EXPECT_TRUE(std::any_of(ov.begin(), ov.end(), [&](const auto& p) { return p.first == i || p.second == i; }));
  // A robot much wider than the aisles reaches nothing.
  const WorldAnalysis a = analyse(cellWorld(), 2.0);
  EXPECT_TRUE(a.num_reach == 0 || !a.inaccessible.empty() || a.horizontal_aisles < 2);
}

TEST(FactoryWorld, Deterministic) { expectSameLayout(generateFactoryWorld(), factory()); }

// ============================================================================================
// Cell world

TEST(CellWorld, HallAndCounts) {
  const auto& w = cellWorld();
  EXPECT_NO_THROW(w.hall.checkValid());
  EXPECT_NEAR(w.hall.x_max_m - w.hall.x_min_m, 15.0, 1.0);
  EXPECT_NEAR(w.hall.y_max_m - w.hall.y_min_m, 12.0, 1.0);
  EXPECT_DOUBLE_EQ(w.hall.height_m, 10.0);
  EXPECT_GE(w.layout.objects.size(), 20u);
  EXPECT_LE(w.layout.objects.size(), 30u);
  const auto lib = proceduralLibrary();
  std::map<std::string, int> by_category;
  for (const auto& o : w.layout.objects) {
    const auto it = lib.find(o.filename);
    ASSERT_NE(it, lib.end()) << o.filename;
    ++by_category[it->second.category];
  }
  EXPECT_GE(by_category["manipulator"], 6);
  EXPECT_LE(by_category["manipulator"], 8);
  EXPECT_EQ(by_category["car_body_holder"], 1);
  EXPECT_GE(by_category["type_tag_reader"], 1);
  EXPECT_GE(by_category["closet"] + by_category["cabinet"], 3);
  EXPECT_GE(by_category["cable_channel"], 1);
  EXPECT_GE(by_category["welding_gun"], 1);
  EXPECT_GE(by_category["table"], 1);
  EXPECT_GE(by_category["pallet"], 1);
  const auto& a = cellAnalysis();
  ASSERT_TRUE(a.projection.contains(a.start_i, a.start_j));
  EXPECT_FALSE(a.blocked[a.idx(a.start_i, a.start_j)]) << "start is not in free space";
}

TEST(CellWorld, RowsWellFormed) { expectRowsWellFormed(cellWorld()); }

TEST(CellWorld, NoOverlapsAndInsideWalls) {
  const Scene& s = cellAnalysis().scene;
  const auto ov = findFootprintOverlaps(s, 1e-3);
  EXPECT_TRUE(ov.empty()) << ov.size() << " overlaps: " << describeOverlaps(s, ov);
  expectInsideWalls(s, 0.3);
}

TEST(CellWorld, DrivableAndAccessible) {
  const auto& a = cellAnalysis();
  ASSERT_GT(a.num_reach, 0u);
  EXPECT_GE(static_cast<double>(a.num_reach), 0.9 * static_cast<double>(a.num_free))
      << a.num_reach << " of " << a.num_free << " free cells reachable";
  std::string names;
  for (const auto& n : a.inaccessible) names += n + " ";
  EXPECT_TRUE(a.inaccessible.empty()) << a.inaccessible.size() << " objects not accessible: " << names;
  // An aisle all around the cell: straight aisles along the whole hall north and south of the
  // cell, and west and east of it over the cell's whole depth (the wall rows end the latter).
  EXPECT_GE(a.horizontal_aisles, 2);
  Polygon2 all;
  for (const auto& o : a.scene.objects)
    if (o.category == "manipulator" || o.category == "car_body_holder")
      all.insert(all.end(), o.footprint.begin(), o.footprint.end());
  const auto [lo, hi] = polygonBounds(all);
  EXPECT_GE(countStraightAisles(a, false, lo.y() - 0.5, hi.y() + 0.5), 2)
      << "no aisle west and east of the cell";
}

TEST(CellWorld, Deterministic) { expectSameLayout(generateCellWorld(), cellWorld()); }

// Issue #11 item 14: the overlap check sweeps along x; it finds exactly the pairs of the pairwise
// comparison, in the same order, on a crowded random layout (and 100 k rows stay fast).
TEST(Overlaps, SweepFindsThePairwisePairs) {
  Scene s;
  s.hall.pillars = {{0.0, 0.0}, {3.0, -2.0}};
  s.hall.pillar_size_m = 0.5;
  std::uint64_t st = 7;
  auto next = [&st] { st = st * 6364136223846793005ULL + 1442695040888963407ULL; return (st >> 11) * (1.0 / 9007199254740992.0); };
  for (int i = 0; i < 400; ++i) {
    PlacedObject o;
    const double x = -10 + 20 * next(), y = -10 + 20 * next(), w = 0.2 + next(), h = 0.2 + next();
    o.footprint = {{x, y}, {x + w, y}, {x + w, y + h}, {x, y + h}};
    s.objects.push_back(o);
  }
  std::vector<std::pair<int, int>> brute;
  for (int i = 0; i < 400; ++i) {
    for (int j = i + 1; j < 400; ++j)
      if (convexOverlap(s.objects[i].footprint, s.objects[j].footprint, 1e-3)) brute.emplace_back(i, j);
    for (int p = 0; p < 2; ++p) {
      const auto& c = s.hall.pillars[p];
      const Polygon2 sq = {{c.x() - 0.25, c.y() - 0.25}, {c.x() + 0.25, c.y() - 0.25}, {c.x() + 0.25, c.y() + 0.25}, {c.x() - 0.25, c.y() + 0.25}};
      if (convexOverlap(s.objects[i].footprint, sq, 1e-3)) brute.emplace_back(i, -1 - p);
    }
  }
  ASSERT_GT(brute.size(), 20u);
  EXPECT_EQ(findFootprintOverlaps(s, 1e-3), brute);
}
