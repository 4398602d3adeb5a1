// Generators of the two default worlds (datasets/worlds/factory, datasets/worlds/cell).
//
// The factory hall (50 x 34 x 10 m) is organised as a grid of blocks separated by straight
// drivable aisles. Horizontal aisles (y bands, all crossing the hall from wall to wall):
//   H1 [13.75, 15.95] between the north cell row and the north wall equipment,
//   H2a [4.7, 7.28] and H2b [-0.9, 2.1] on both sides of an island band [2.1, 4.7] (lifters,
//   filtration stations, storage), H3 [-8.45, -6.2] and H4 [-15.95, -13.7].
// Vertical aisles (x bands): V1 [-24.7, -21.8] (the start area; cabinets on the west wall beside
//   the north and middle rows narrow it to 2.2 m there), V2 [-15.2, -13.0], V3 [-4.9, 2.2] (two
//   lanes of 2.5 m around a column of equipment at x in [-2.35, -0.35]) and V4 [18.06, 20.4].
// Cell rows (car body lines along x, manipulators on both sides facing the line):
//   north row, lines at y = 10.6 / 10.5924 / 10.65 (the cells of Fig. A.3 around x = -9 and
//   x = 2..18), middle row, line y = -3.6 (the cell of kuka_type6 and kuka_type6_1), south row,
//   line y = -11.1. Each row has a cell in block W [-21.8, -15.2], block B [-13, -4.9] and
//   block A [2.2, 18.06]; block E [20.4, 24.7] along the east wall holds storage and utilities.
// Cabinets, closets, racks and cable channels line the north and south walls.
//
// Everything is placed with explicit coordinates; the only computation is the packing of wall
// rows, which uses the template footprints so that the objects' backs sit 5 cm from the wall
// margin. All numbers are rounded to 4 decimals, as in the thesis's configuration file.

#include "ess/world/factory_layout.hpp"

#include "ess/world/footprint.hpp"
#include "ess/world/templates.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace ess::world {
namespace {

constexpr double kUp = 1.5708;     // local +x (a manipulator's arm) points to world +y
constexpr double kDown = -1.5708;  // local +x points to world -y
constexpr double kPiR = 3.1416;    // rotated by half a turn

double round4(double v) {
  const double r = std::round(v * 1e4) / 1e4;
  return r == 0.0 ? 0.0 : r;  // no "-0"
}

/// Footprint bounds of every catalogue template, in the template frame.
struct TemplateExtents {
  std::map<std::string, Polygon2> footprints;

  static const TemplateExtents& get() {
    static const TemplateExtents instance = [] {
      TemplateExtents e;
      for (const auto& t : buildTemplateCatalogue()) e.footprints[t.name] = footprintOf(t.mesh);
      return e;
    }();
    return instance;
  }
  /// Axis-aligned bounds of the template's footprint rotated by `rz` (about its origin).
  std::pair<Eigen::Vector2d, Eigen::Vector2d> bounds(const std::string& name, double rz) const {
    const auto it = footprints.find(name);
    if (it == footprints.end()) throw std::logic_error("factory_layout: unknown template " + name);
    return polygonBounds(transformFootprint(it->second, 0, 0, rz));
  }
};

/// Collects layout rows; names are given explicitly (the rows of Fig. A.3) or assigned at the end
/// following the thesis convention (first free of `template`, `template_1`, `template_2`, ...).
class LayoutBuilder {
 public:
  /// Places the template origin at (x, y).
  void add(const std::string& tmpl, double x, double y, double rz, const std::string& name = "") {
    // Generated manipulators are mounted slightly off the nominal yaw, like the rows of Fig. A.3
    // (up to +-0.006 rad: a few millimetres at the tool).
    if (name.empty() && tmpl.rfind("kuka_type", 0) == 0) {
      rz += 0.002 * static_cast<double>((num_jittered_ * 5) % 7 - 3);
      ++num_jittered_;
    }
    Row r;
    r.tmpl = tmpl;
    r.name = name;
    r.x = round4(x);
    r.y = round4(y);
    r.rz = round4(rz);
    rows_.push_back(r);
  }
  /// Places the template so that its rotated footprint's bounding box is anchored at (x, y):
  /// ax = -1 puts the box's min x at x, 0 its centre, +1 its max x; likewise ay for y.
  void addAnchored(const std::string& tmpl, double rz, double x, int ax, double y, int ay) {
    const auto [lo, hi] = TemplateExtents::get().bounds(tmpl, round4(rz));
    const double ox = ax < 0 ? x - lo.x() : ax > 0 ? x - hi.x() : x - 0.5 * (lo.x() + hi.x());
    const double oy = ay < 0 ? y - lo.y() : ay > 0 ? y - hi.y() : y - 0.5 * (lo.y() + hi.y());
    add(tmpl, ox, oy, rz);
  }
  /// Width (x) and depth (y) of the template's rotated footprint box.
  static Eigen::Vector2d size(const std::string& tmpl, double rz) {
    const auto [lo, hi] = TemplateExtents::get().bounds(tmpl, round4(rz));
    return hi - lo;
  }

  /// A row of objects along a wall between x0 and x1, cycling through `cycle`, `gap` apart,
  /// skipping the intervals in `keep_free` (pillars). The objects' backs are at `y_back`
  /// (north wall: max y = y_back with rz = 0; south wall: min y = y_back with rz = pi).
  /// Returns the number placed (at most `max_count`).
  int wallRow(double x0, double x1, double y_back, bool north, const std::vector<std::string>& cycle,
              const std::vector<std::pair<double, double>>& keep_free, double gap = 0.2,
              int max_count = 1000) {
    const double rz = north ? 0.0 : kPiR;
    double x = x0;
    int placed = 0;
    std::size_t k = 0;
    int misses = 0;
    while (placed < max_count && misses < static_cast<int>(cycle.size())) {
      const std::string& t = cycle[k % cycle.size()];
      const double w = size(t, rz).x();
      double start = x;
      for (const auto& [a, b] : keep_free)
        if (start < b + gap && start + w > a - gap) start = std::max(start, b + gap);
      if (start + w > x1) {  // does not fit: try the next template of the cycle
        ++misses;
        ++k;
        continue;
      }
      misses = 0;
      addAnchored(t, rz, start, -1, y_back, north ? +1 : -1);
      x = start + w + gap;
      ++placed;
      ++k;
    }
    return placed;
  }

  Layout finish() {
    std::set<std::string> used;
    for (const auto& r : rows_)
      if (!r.name.empty() && !used.insert(r.name).second)
        throw std::logic_error("factory_layout: duplicate name " + r.name);
    std::map<std::string, int> next;
    for (auto& r : rows_) {
      if (!r.name.empty()) continue;
      int& k = next[r.tmpl];
      for (;; ++k) {
        const std::string n = k == 0 ? r.tmpl : r.tmpl + "_" + std::to_string(k);
        if (used.insert(n).second) {
          r.name = n;
          ++k;
          break;
        }
      }
    }
    // Sort as the thesis's file: by template, then by instance number.
    auto index = [](const Row& r) {
      if (r.name == r.tmpl) return 0;
      return std::stoi(r.name.substr(r.tmpl.size() + 1));
    };
    std::stable_sort(rows_.begin(), rows_.end(), [&](const Row& a, const Row& b) {
      if (a.tmpl != b.tmpl) return a.tmpl < b.tmpl;
      return index(a) < index(b);
    });
    Layout layout;
    for (const auto& r : rows_) {
      LayoutObject o;
      o.name = r.name;
      o.xyz = Eigen::Vector3d(r.x, r.y, 0.0);
      o.rpy = Eigen::Vector3d(0.0, 0.0, r.rz);
      o.filename = r.tmpl;
      layout.objects.push_back(o);
    }
    return layout;
  }

 private:
  struct Row {
    std::string tmpl, name;
    double x = 0, y = 0, rz = 0;
  };
  std::vector<Row> rows_;
  int num_jittered_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Factory hall.

void northRow(LayoutBuilder& b) {
  // --- Cell NW: block W, line y = 10.6.
  b.add("cable_channel_long", -21.6, 10.6, kUp);
  b.add("type_tag_reader", -21.0, 10.6, 0.0);
  b.add("car_body_holder", -18.2, 10.6, 0.0);
  b.add("kuka_type1", -19.5, 8.45, kUp);
  b.add("kuka_type8", -16.9, 8.45, kUp);
  b.add("kuka_type7", -19.5, 12.8, kDown);
  b.add("kuka_type2", -16.9, 12.8, kDown);
  b.add("robot_controller", -20.7, 8.5, kUp);
  b.add("welding_gun", -18.2, 8.5, kUp);
  b.add("robot_controller", -15.75, 8.5, kUp);
  b.add("robot_controller", -20.7, 12.8, kDown);
  b.add("welding_gun", -18.2, 12.8, kDown);
  b.add("robot_controller", -15.75, 12.8, kDown);
  b.add("cable_channel_long", -18.3, 7.5, 0.0);

  // --- Cell B (Fig. A.3: kuka_type2_7, kuka_type2_8): block B, line y = 10.5924.
  b.add("cable_channel_long", -12.8, 10.6, kUp);
  b.add("type_tag_reader", -12.2, 10.5924, 0.0);
  b.add("car_body_holder", -8.945, 10.5924, 0.0);
  b.add("kuka_type2", -8.945, 12.6574, -1.5708, "kuka_type2_7");
  b.add("kuka_type2", -8.945, 8.5274, 1.5708, "kuka_type2_8");
  b.add("kuka_type5", -11.2, 8.45, kUp);
  b.add("kuka_type4", -6.7, 8.45, kUp);
  b.add("kuka_type6", -11.2, 12.8, kDown);
  b.add("kuka_type2", -6.7, 12.8, kDown);
  b.add("robot_controller", -12.1, 8.5, kUp);
  b.add("welding_gun", -10.15, 8.5, kUp);
  b.add("robot_controller", -7.8, 8.5, kUp);
  b.add("welding_gun_double", -5.6, 8.6, kUp);
  b.add("robot_controller", -12.1, 12.8, kDown);
  b.add("welding_gun", -10.1, 12.8, kDown);
  b.add("robot_controller", -7.8, 12.8, kDown);
  b.add("robot_controller", -5.6, 12.8, kDown);
  b.add("cable_channel_long", -9.5, 7.5, 0.0);

  // --- Cell A (Fig. A.3): block A, three car body holders along y = 10.65.
  b.add("type_tag_reader", 2.45, 10.65, 0.0);
  b.add("car_body_holder", 5.1, 10.65, 0.0);
  b.add("car_body_holder_loaded", 10.1, 10.65, 0.0);
  b.add("car_body_holder", 15.1, 10.65, 0.0);
  b.add("type_tag_reader", 17.8, 10.65, kPiR);
  // south side, facing +y
  b.add("kuka_type6", 3.4495, 8.3918, 1.5738, "kuka_type6_3");
  b.add("kuka_type7", 5.6, 8.45, kUp);
  b.add("kuka_type5", 7.7852, 8.2891, 1.5388, "kuka_type5_3");
  b.add("kuka_type4", 10.4534, 8.5385, 1.5588, "kuka_type4_1");
  b.add("kuka_type3", 11.5638, 8.9201, 1.5678, "kuka_type3");
  b.add("kuka_type2", 13.776, 8.4221, 1.5708, "kuka_type2_6");
  b.add("kuka_type5", 16.315, 8.4544, 1.5758, "kuka_type5_1");
  // north side, facing -y
  b.add("kuka_type6", 3.4465, 12.9949, -1.5758, "kuka_type6_2");
  b.add("kuka_type3", 5.5788, 12.6981, -1.5528, "kuka_type3_1");
  b.add("kuka_type5", 7.7502, 13.1519, -1.5738, "kuka_type5_2");
  b.add("kuka_type4", 10.2246, 12.8751, -1.5828, "kuka_type4");
  b.add("kuka_type1", 13.3, 12.85, kDown);
  b.add("kuka_type5", 16.2972, 12.9563, -1.5688, "kuka_type5");
  // controllers and parked welding guns between the robots
  b.add("robot_controller", 4.55, 8.45, kUp);
  b.add("welding_gun", 6.6, 8.45, kUp);
  b.add("welding_gun_double", 9.1, 8.5, kUp);
  b.add("robot_controller", 12.65, 8.45, kUp);
  b.add("welding_gun", 15.0, 8.45, kUp);
  b.add("robot_controller", 17.45, 8.45, kUp);
  b.add("robot_controller", 4.5, 12.9, kDown);
  b.add("welding_gun", 6.75, 12.9, kDown);
  b.add("robot_controller", 9.0, 12.9, kDown);
  b.add("welding_gun_double", 11.75, 12.9, kDown);
  b.add("robot_controller", 14.8, 12.9, kDown);
  b.add("welding_gun", 17.4, 12.9, kDown);
  b.add("cable_channel_long", 5.5, 7.45, 0.0);
  b.add("cable_channel_long", 11.8, 7.45, 0.0);
  b.add("cable_channel_short", 16.4, 7.45, 0.0);

  // --- Block E north: pallet storage and shelf racks along the east wall.
  b.addAnchored("shelf_rack", kUp, 24.65, +1, 7.9, -1);
  b.addAnchored("shelf_rack", kUp, 24.65, +1, 10.75, -1);
  const char* pallets[] = {"pallet_stack", "pallet_with_boxes", "euro_pallet", "pallet_stack",
                           "euro_pallet", "pallet_with_boxes"};
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 2; ++col)
      b.addAnchored(pallets[row * 2 + col], 0.0, 20.6 + col * 1.4, -1, 7.9 + row * 1.0, -1);
  b.addAnchored("compressor", 0.0, 20.6, -1, 11.2, -1);
  b.addAnchored("water_cooler", 0.0, 20.6, -1, 12.2, -1);
  b.addAnchored("barrel", 0.0, 22.2, -1, 12.6, -1);
}

void islandBand(LayoutBuilder& b) {
  // Block W
  b.add("pallet_with_boxes", -21.0, 3.4, 0.0);
  b.add("lifter", -18.5, 3.4, 0.0);
  b.add("parts_bin", -16.0, 3.4, 0.0);
  // Block B (pillar at (-8, 3.4))
  b.add("filtration_station", -11.8, 3.4, 0.0);
  b.add("pallet_stack", -9.7, 3.4, 0.0);
  b.add("pallet_stack", -6.9, 3.4, 0.0);
  b.add("euro_pallet", -5.6, 3.4, 0.0);
  // V3 island
  b.add("lifter", -1.35, 3.4, kUp);
  // Block A (pillar at (10, 3.4))
  b.add("water_cooler", 3.2, 3.4, 0.0);
  b.add("compressor", 5.0, 3.4, 0.0);
  b.add("scrap_container", 7.3, 3.4, 0.0);
  b.add("column_round", 8.9, 3.4, 0.0);
  b.add("tool_rack", 11.8, 3.4, 0.0);
  b.add("filtration_station", 14.2, 3.4, 0.0);
  b.add("glue_station", 16.3, 3.4, 0.0);
  b.add("trolley", 17.6, 3.4, 1.3);
  // Block E
  b.add("barrel", 20.9, 3.0, 0.4);
  b.add("barrel", 20.9, 3.8, 2.1);
  b.add("column_square", 22.0, 3.4, 0.0);
  b.add("filtration_station", 23.9, 3.4, kUp);
}

void middleRow(LayoutBuilder& b) {
  // --- Cell M-W: block W, line y = -3.6.
  b.add("cable_channel_short", -21.6, -3.6, kUp);
  b.add("type_tag_reader", -21.0, -3.6, 0.0);
  b.add("car_body_holder_loaded", -18.2, -3.6, 0.0);
  b.add("kuka_type2", -19.5, -1.55, kDown);
  b.add("kuka_type4", -16.9, -1.55, kDown);
  b.add("kuka_type3", -19.5, -5.65, kUp);
  b.add("kuka_type7", -16.9, -5.65, kUp);
  b.add("robot_controller", -20.7, -1.5, kDown);
  b.add("welding_gun", -18.2, -1.5, kDown);
  b.add("robot_controller", -15.75, -1.5, kDown);
  b.add("robot_controller", -20.7, -5.6, kUp);
  b.add("welding_gun", -18.2, -5.6, kUp);
  b.add("robot_controller", -15.75, -5.6, kUp);

  // --- Cell C (Fig. A.3: kuka_type6, kuka_type6_1): block B, line y = -3.6.
  b.add("cable_channel_short", -12.8, -3.6, kUp);
  b.add("type_tag_reader", -12.2, -3.6, 0.0);
  b.add("car_body_holder", -8.945, -3.6, 0.0);
  b.add("kuka_type6", -9.045, -1.4675, -1.5708, "kuka_type6");
  b.add("kuka_type6", -8.8134, -5.6674, 0.7854, "kuka_type6_1");
  b.add("kuka_type2", -11.2, -1.55, kDown);
  b.add("kuka_type4", -11.2, -5.65, kUp);
  b.add("robot_controller", -12.1, -1.5, kDown);
  b.add("welding_gun", -10.1, -1.5, kDown);
  b.add("robot_controller", -7.8, -1.5, kDown);
  b.add("welding_gun_double", -5.6, -1.6, kDown);
  b.add("robot_controller", -12.1, -5.6, kUp);
  b.add("welding_gun", -6.5, -5.6, kUp);

  // --- Cell M-A: block A, conveyor line y = -3.6 ending at a lifter.
  b.add("type_tag_reader", 2.45, -3.6, 0.0);
  b.add("conveyor", 8.0, -3.6, 0.0);
  b.add("lifter", 15.0, -3.6, 0.0);
  b.add("kuka_type5", 4.5, -1.55, kDown);
  b.add("kuka_type8", 9.5, -1.55, kDown);
  b.add("kuka_type5", 4.5, -5.65, kUp);
  b.add("kuka_type2", 9.5, -5.65, kUp);
  b.add("robot_controller", 5.6, -1.5, kDown);
  b.add("workbench", 7.3, -1.4, kPiR);
  b.add("robot_controller", 10.7, -1.5, kDown);
  b.add("glue_station", 12.5, -1.5, 0.0);
  b.add("robot_controller", 5.6, -5.6, kUp);
  b.add("table", 7.3, -5.6, 0.0);
  b.add("robot_controller", 10.7, -5.6, kUp);
  b.add("tool_changer", 12.4, -5.6, 0.0);
  b.add("trolley", 17.3, -3.6, 1.75);

  // --- Block E middle: cabinets against the east wall, bins and utilities.
  b.addAnchored("closet_large", kDown, 24.65, +1, -1.1, +1);
  b.addAnchored("control_cabinet_double", kDown, 24.65, +1, -3.1, +1);
  b.addAnchored("electrical_cabinet", kDown, 24.65, +1, -5.0, +1);
  b.addAnchored("parts_bin", 0.0, 20.6, -1, -1.1, +1);
  b.addAnchored("parts_bin", 0.0, 20.6, -1, -2.2, +1);
  b.addAnchored("pallet_with_boxes", 0.0, 20.6, -1, -3.3, +1);
  b.addAnchored("barrel", 0.0, 20.6, -1, -4.3, +1);
  b.addAnchored("barrel", 0.0, 21.4, -1, -4.3, +1);
  b.addAnchored("compressor", 0.0, 20.6, -1, -5.2, +1);
}

void southRow(LayoutBuilder& b) {
  // --- Block W: pallet and rack storage (the start position lies west of it).
  const char* top[] = {"pallet_stack", "euro_pallet", "pallet_with_boxes", "pallet_stack",
                       "euro_pallet"};
  for (int i = 0; i < 5; ++i) b.add(top[i], -21.1 + 1.3 * i, -9.0, 0.0);
  b.add("shelf_rack", -20.2, -11.1, 0.0);
  b.add("shelf_rack", -16.8, -11.1, 0.0);
  b.add("parts_bin", -21.1, -13.2, 0.0);
  b.add("euro_pallet", -19.75, -13.2, 0.0);
  b.add("barrel", -18.6, -13.2, 0.0);
  b.add("barrel", -17.9, -13.2, 0.0);
  b.add("parts_bin", -16.5, -13.2, 0.0);

  // --- Cell S-B: block B, line y = -11.1.
  b.add("cable_channel_short", -12.8, -11.1, kUp);
  b.add("type_tag_reader", -12.2, -11.1, 0.0);
  b.add("car_body_holder_loaded", -8.95, -11.1, 0.0);
  b.add("kuka_type6", -11.2, -9.1, kDown);
  b.add("kuka_type2", -6.7, -9.1, kDown);
  b.add("kuka_type3", -11.2, -13.1, kUp);
  b.add("kuka_type2", -6.7, -13.1, kUp);
  b.add("robot_controller", -10.0, -9.05, kDown);
  b.add("welding_gun_double", -8.95, -13.05, kUp);
  b.add("robot_controller", -7.8, -9.05, kDown);
  b.add("robot_controller", -10.1, -13.1, kUp);
  b.add("robot_controller", -5.6, -13.1, kUp);
  b.add("welding_gun", -5.6, -9.05, kDown);

  // --- Cell S-A: block A, conveyor line y = -11.1 ending at a lifter.
  b.add("conveyor", 8.0, -11.1, kPiR);
  b.add("lifter", 15.0, -11.1, 0.0);
  b.add("kuka_type1", 4.5, -9.1, kDown);
  b.add("kuka_type2", 9.5, -9.1, kDown);
  b.add("kuka_type4", 4.5, -13.1, kUp);
  b.add("kuka_type6", 9.5, -13.1, kUp);
  b.add("robot_controller", 5.6, -9.05, kDown);
  b.add("table", 7.3, -9.1, 0.0);
  b.add("robot_controller", 10.7, -9.05, kDown);
  b.add("operator_panel", 12.3, -9.1, 0.0);
  b.add("robot_controller", 5.6, -13.1, kUp);
  b.add("welding_gun_double", 7.3, -13.05, kUp);
  b.add("robot_controller", 10.7, -13.1, kUp);
  b.add("tool_changer", 12.4, -13.2, 0.0);
  b.add("trolley", 17.3, -11.1, -1.4);

  // --- Block E south.
  b.addAnchored("shelf_rack", kUp, 24.65, +1, -8.6, +1);
  b.addAnchored("shelf_rack", kUp, 24.65, +1, -11.45, +1);
  b.addAnchored("pallet_stack", 0.0, 20.6, -1, -8.6, +1);
  b.addAnchored("pallet_stack", 0.0, 22.0, -1, -8.6, +1);
  b.addAnchored("euro_pallet", 0.0, 20.6, -1, -9.6, +1);
  b.addAnchored("pallet_with_boxes", 0.0, 22.0, -1, -9.6, +1);
  b.addAnchored("scrap_container", 0.0, 20.6, -1, -11.0, +1);
  b.addAnchored("parts_bin", 0.0, 20.6, -1, -12.5, +1);
  b.addAnchored("euro_pallet", 0.0, 22.0, -1, -12.5, +1);
}

void centralAndWestEquipment(LayoutBuilder& b) {
  // V3 lifter island continued through the cell rows: x in [-2.35, -0.35], two lanes each side.
  const double xc = -1.35;
  b.addAnchored("workbench", kUp, xc, 0, 8.0, -1);
  b.addAnchored("table", kUp, xc, 0, 10.2, -1);
  b.addAnchored("tool_rack", kUp, xc, 0, 12.0, -1);
  b.addAnchored("shelf_rack", kUp, xc, 0, -1.2, +1);
  b.addAnchored("pallet_stack", 0.0, xc, 0, -4.2, +1);
  b.addAnchored("euro_pallet", 0.0, xc, 0, -5.3, +1);
  b.addAnchored("compressor", kUp, xc, 0, -8.7, +1);
  b.addAnchored("water_cooler", 0.0, xc, 0, -10.5, +1);
  b.addAnchored("parts_bin", 0.0, xc, 0, -11.85, +1);
  b.addAnchored("barrel", 0.0, xc, 0, -13.0, +1);
  // Safety fence posts around the lifter of block W and the rack storage of the south row.
  for (double x : {-20.05, -16.95})
    for (double y : {2.3, 4.5}) b.add("safety_fence_post", x, y, 0.0);
  for (double x : {-21.7, -15.3})
    for (double y : {-10.0, -12.25}) b.add("safety_fence_post", x, y, 0.0);
  // West wall, beside the north and middle cells (doors facing +x).
  b.addAnchored("closet_large", kUp, -24.65, -1, 8.2, -1);
  b.addAnchored("control_cabinet_double", kUp, -24.65, -1, 10.0, -1);
  b.addAnchored("electrical_cabinet", kUp, -24.65, -1, 11.8, -1);
  b.addAnchored("closet_large", kUp, -24.65, -1, -6.0, -1);
  b.addAnchored("control_cabinet", kUp, -24.65, -1, -4.2, -1);
  b.addAnchored("closet_small", kUp, -24.65, -1, -3.2, -1);
  b.addAnchored("cable_channel_wide", kUp, -24.65, -1, -12.0, -1);
}

void wallRows(LayoutBuilder& b, const std::vector<Eigen::Vector2d>& pillars) {
  std::vector<std::pair<double, double>> north_free, south_free;
  for (const auto& p : pillars) {
    if (p.y() > 15.5) north_free.emplace_back(p.x() - 0.25, p.x() + 0.25);
    if (p.y() < -15.5) south_free.emplace_back(p.x() - 0.25, p.x() + 0.25);
  }
  const std::vector<std::string> north_w = {"closet_large", "control_cabinet", "closet_small",
                                            "electrical_cabinet"};
  const std::vector<std::string> north_b = {"control_cabinet_double", "tool_rack", "closet_small",
                                            "cable_channel_short", "control_cabinet"};
  const std::vector<std::string> north_a = {"closet_large", "electrical_cabinet", "control_cabinet",
                                            "cable_channel_long", "closet_small",
                                            "control_cabinet_double", "tool_rack"};
  const std::vector<std::string> south_w = {"tool_rack", "closet_small", "electrical_cabinet"};
  const std::vector<std::string> south_b = {"closet_large", "control_cabinet", "cable_channel_wide",
                                            "electrical_cabinet"};
  const std::vector<std::string> south_a = {"control_cabinet_double", "closet_small",
                                            "cable_channel_long", "tool_rack", "closet_large",
                                            "control_cabinet"};
  const double yn = 16.65, ys = -16.65;
  b.wallRow(-21.8, -15.2, yn, true, north_w, north_free);
  b.wallRow(-13.0, -4.9, yn, true, north_b, north_free);
  b.wallRow(-2.35, -0.35, yn, true, {"barrel", "operator_panel"}, north_free, 0.15);
  b.wallRow(2.2, 18.06, yn, true, north_a, north_free);
  b.wallRow(20.4, 24.65, yn, true, {"closet_large", "control_cabinet_double"}, north_free);
  b.wallRow(-21.8, -15.2, ys, false, south_w, south_free);
  b.wallRow(-13.0, -4.9, ys, false, south_b, south_free);
  b.wallRow(-2.35, -0.35, ys, false, {"operator_panel", "barrel"}, south_free, 0.15);
  b.wallRow(2.2, 18.06, ys, false, south_a, south_free);
  b.wallRow(20.4, 24.65, ys, false, {"electrical_cabinet", "closet_large"}, south_free);
}

// ---------------------------------------------------------------------------------------------

}  // namespace

GeneratedWorld generateFactoryWorld() {
  GeneratedWorld w;
  HallConfig& h = w.hall;
  h.x_min_m = -25.0;
  h.x_max_m = 25.0;
  h.y_min_m = -17.0;
  h.y_max_m = 17.0;
  h.height_m = 10.0;
  h.pillar_size_m = 0.5;
  // Pillars in the wall rows and in the island band, never in an aisle.
  h.pillars = {{-18.5, 16.35}, {-1.35, 16.35}, {10.0, 16.35}, {-18.5, -16.35},
               {-1.35, -16.35}, {10.0, -16.35}, {-8.0, 3.4},   {10.0, 3.4}};
  h.start_xy = Eigen::Vector2d(-22.95, -14.95);

  LayoutBuilder b;
  northRow(b);
  islandBand(b);
  middleRow(b);
  southRow(b);
  centralAndWestEquipment(b);
  wallRows(b, h.pillars);
  w.layout = b.finish();
  return w;
}

GeneratedWorld generateCellWorld() {
  GeneratedWorld w;
  HallConfig& h = w.hall;
  h.x_min_m = -7.5;
  h.x_max_m = 7.5;
  h.y_min_m = -6.0;
  h.y_max_m = 6.0;
  h.height_m = 10.0;
  h.pillar_size_m = 0.5;
  h.pillars = {{-7.0, 5.5}, {7.0, 5.5}, {-7.0, -5.5}, {7.0, -5.5}};
  h.start_xy = Eigen::Vector2d(-5.95, -4.45);

  LayoutBuilder b;
  // The cell: a car body holder on y = 0, eight manipulators (one of each type) facing it.
  b.add("car_body_holder", 0.0, 0.0, 0.0);
  b.add("type_tag_reader", -2.9, 0.0, 0.0);
  const double xs[] = {-3.3, -1.1, 1.1, 3.3};
  const char* south[] = {"kuka_type1", "kuka_type3", "kuka_type5", "kuka_type7"};
  const char* north[] = {"kuka_type2", "kuka_type4", "kuka_type6", "kuka_type8"};
  for (int i = 0; i < 4; ++i) {
    b.add(south[i], xs[i], -2.1, kUp);
    b.add(north[i], xs[i], 2.1, kDown);
  }
  b.add("welding_gun", -2.2, -2.15, kUp);
  b.add("robot_controller", 0.0, -2.15, kUp);
  b.add("welding_gun_double", 2.2, -2.15, kUp);
  b.add("robot_controller", -2.2, 2.15, kDown);
  b.add("welding_gun", 0.0, 2.15, kDown);
  b.add("robot_controller", 2.2, 2.15, kDown);
  // North wall: cabinets and a cable channel.
  b.wallRow(-6.2, 6.2, 5.65, true,
            {"closet_large", "control_cabinet", "electrical_cabinet", "cable_channel_short",
             "control_cabinet_double"},
            {{-7.25, -6.75}, {6.75, 7.25}}, 0.4, 5);
  // South wall: storage (the start corner, south-west, stays free).
  b.wallRow(-3.8, 6.2, -5.65, false, {"tool_rack", "closet_small", "pallet_stack", "euro_pallet"},
            {{6.75, 7.25}}, 0.4, 4);
  // East end: table and trolley; west end: pallets.
  b.addAnchored("table", kUp, 7.15, +1, 0.0, 0);
  b.addAnchored("parts_bin", kUp, -7.15, -1, 1.2, 0);
  b.addAnchored("cable_channel_short", kUp, -7.15, -1, -1.6, 0);
  w.layout = b.finish();
  return w;
}

GeneratedWorld generateCorridorWorld() {
  GeneratedWorld w;
  HallConfig& h = w.hall;
  h.x_min_m = -30.0;
  h.x_max_m = 30.0;
  h.y_min_m = -2.0;
  h.y_max_m = 2.0;
  h.height_m = 4.0;
  h.pillar_size_m = 0.5;
  h.pillars = {{-29.6, -1.6}, {29.6, 1.6}};  // in the end corners only
  h.start_xy = Eigen::Vector2d(-27.0, 0.0);
  LayoutBuilder b;
  // Two features only, each by an end wall: the middle of the aisle is two parallel walls.
  b.addAnchored("euro_pallet", 0.0, -29.95, -1, 1.95, 1);
  b.addAnchored("euro_pallet", 0.0, 29.95, 1, -1.95, -1);
  w.layout = b.finish();
  return w;
}

}  // namespace ess::world
