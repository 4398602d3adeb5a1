#include "ess/world/disturb.hpp"
#include "ess/world/primitives.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace ess::world;

namespace {
// A sparse hall: a 20 x 15 grid of small objects 3 m apart, categories cycling.
struct Fixture {
  HallConfig hall;
  Layout layout;
  TemplateLibrary lib;
  Scene scene;
  Fixture() {
    hall.x_min_m = -32; hall.x_max_m = 32; hall.y_min_m = -24; hall.y_max_m = 24;
    hall.start_xy = {-31, -23};
    hall.pillars = {{0.0, 1.5}};
    const char* cats[] = {"manipulator", "lifter", "closet"};
    for (const char* c : cats) {
      TemplateModel t;
      t.name = std::string("t_") + c;
      t.category = c;
      t.mesh = prim::boxMinMax({-0.2, -0.2, 0}, {0.2, 0.2, 1});
      lib[t.name] = t;
    }
    int n = 0;
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 15; ++j) {
        LayoutObject o;
        o.name = "obj_" + std::to_string(n);
        o.xyz = {-28.5 + 3.0 * i, -21.0 + 3.0 * j, 0.0};
        o.filename = std::string("t_") + cats[n % 3];
        o.line = n + 2;
        layout.objects.push_back(o);
        ++n;
      }
    scene = buildScene(hall, layout, lib, "fixture");
  }
};

double stddev(const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v) m += x;
  m /= v.size();
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / (v.size() - 1));
}

void expectNoOverlapAndInside(const Fixture& f, const DisturbResult& r) {
  const Scene moved = buildScene(f.hall, r.layout, f.lib, "moved");  // throws if outside the hall
  EXPECT_TRUE(findFootprintOverlaps(moved, 1e-9).empty());
}
}  // namespace

TEST(Disturb, SmallPresetSelectsOneThirdWithSigmaTenCentimetres) {
  Fixture f;
  DisturbConfig cfg;
  cfg.preset = DisturbPreset::Small;
  cfg.seed = 11;
  const auto r = disturbLayout(f.scene, f.layout, cfg);
  EXPECT_EQ(r.num_selected, 100u);  // 300 / 3
  EXPECT_EQ(r.num_shifted + r.num_failed, r.num_selected);
  std::vector<double> dx, dy;
  for (const auto& d : r.deviations)
    if (d.shifted) { dx.push_back(d.dx_m); dy.push_back(d.dy_m); }
  EXPECT_NEAR(stddev(dx), 0.1, 0.02);
  EXPECT_NEAR(stddev(dy), 0.1, 0.02);
  expectNoOverlapAndInside(f, r);
}

TEST(Disturb, MediumAndBigPresets) {
  Fixture f;
  DisturbConfig cfg;
  cfg.preset = DisturbPreset::Medium;
  const auto m = disturbLayout(f.scene, f.layout, cfg);
  EXPECT_EQ(m.num_selected, 200u);
  std::vector<double> dx;
  for (const auto& d : m.deviations)
    if (d.shifted) dx.push_back(d.dx_m);
  EXPECT_NEAR(stddev(dx), 0.5, 0.08);  // sigma^2 = 0.25 m^2
  expectNoOverlapAndInside(f, m);
  cfg.preset = DisturbPreset::Big;
  const auto b = disturbLayout(f.scene, f.layout, cfg);
  EXPECT_EQ(b.num_selected, 300u);
  std::vector<double> by;
  for (const auto& d : b.deviations)
    if (d.shifted) by.push_back(d.dy_m);
  EXPECT_GT(by.size(), 250u);
  EXPECT_NEAR(stddev(by), 1.0, 0.2);  // redraws near neighbours trim the tails a little
  expectNoOverlapAndInside(f, b);
}

TEST(Disturb, NinePresetShiftsThreeManipulatorsFourLiftersTwoOthers) {
  Fixture f;
  DisturbConfig cfg;
  cfg.preset = DisturbPreset::Nine;
  cfg.seed = 3;
  const auto r = disturbLayout(f.scene, f.layout, cfg);
  ASSERT_EQ(r.num_shifted, 9u);
  int manip = 0, lift = 0, other = 0;
  for (std::size_t i = 0; i < r.deviations.size(); ++i) {
    const auto& d = r.deviations[i];
    if (!d.shifted) {
      EXPECT_EQ(d.dx_m, 0.0);
      EXPECT_EQ(d.dy_m, 0.0);
      continue;
    }
    const auto& c = f.scene.objects[i].category;
    (c == "manipulator" ? manip : c == "lifter" ? lift : other)++;
    for (double v : {d.dx_m, d.dy_m}) {
      if (v == 0.0) continue;
      EXPECT_GE(std::fabs(v), 0.10);
      EXPECT_LE(std::fabs(v), 0.20);
    }
    EXPECT_TRUE(d.dx_m != 0.0 || d.dy_m != 0.0);
  }
  EXPECT_EQ(manip, 3);
  EXPECT_EQ(lift, 4);
  EXPECT_EQ(other, 2);
  expectNoOverlapAndInside(f, r);
}

TEST(Disturb, SeededAndReproducible) {
  Fixture f;
  DisturbConfig cfg;
  cfg.preset = DisturbPreset::Small;
  cfg.seed = 5;
  const auto a = disturbLayout(f.scene, f.layout, cfg);
  const auto b = disturbLayout(f.scene, f.layout, cfg);
  cfg.seed = 6;
  const auto c = disturbLayout(f.scene, f.layout, cfg);
  bool differs = false;
  for (std::size_t i = 0; i < a.deviations.size(); ++i) {
    EXPECT_EQ(a.deviations[i].dx_m, b.deviations[i].dx_m);
    EXPECT_EQ(a.deviations[i].dy_m, b.deviations[i].dy_m);
    differs |= a.deviations[i].dx_m != c.deviations[i].dx_m;
  }
  EXPECT_TRUE(differs);
}

TEST(Disturb, CrowdedObjectIsLeftInPlaceAndReported) {
  // Two boxes touching in a hall that is barely bigger: no move of the big preset can fit.
  HallConfig hall;
  hall.x_min_m = 0; hall.x_max_m = 0.81; hall.y_min_m = 0; hall.y_max_m = 0.41;
  hall.start_xy = {0.4, 0.2};
  TemplateLibrary lib;
  TemplateModel t;
  t.name = "b";
  t.category = "closet";
  t.mesh = prim::boxMinMax({-0.2, -0.2, 0}, {0.2, 0.2, 1});
  lib["b"] = t;
  Layout l;
  for (int i = 0; i < 2; ++i) {
    LayoutObject o;
    o.name = "o" + std::to_string(i);
    o.xyz = {0.2 + 0.4 * i + 0.005, 0.205, 0};
    o.filename = "b";
    l.objects.push_back(o);
  }
  const Scene s = buildScene(hall, l, lib, "tight");
  DisturbConfig cfg;
  cfg.preset = DisturbPreset::Big;
  cfg.max_tries_per_object = 50;
  const auto r = disturbLayout(s, l, cfg);
  EXPECT_EQ(r.num_failed, 2u);
  EXPECT_EQ(r.num_shifted, 0u);
  EXPECT_TRUE(r.deviations[0].placement_failed);
  EXPECT_FALSE(r.deviations[0].shifted);
  EXPECT_EQ(r.layout.objects[0].xyz, l.objects[0].xyz);
}

TEST(Disturb, UnknownPresetIsRejected) {
  EXPECT_EQ(parseDisturbPreset("nine"), DisturbPreset::Nine);
  EXPECT_THROW(parseDisturbPreset("huge"), std::invalid_argument);
}
