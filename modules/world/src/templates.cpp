// The procedural template catalogue: factory equipment of a car body shop (App. A.2: 37 templates,
// 8 of them industrial six-axis manipulators) built from closed primitives at realistic sizes.
//
// Conventions: metres; each template is modelled in its own frame (its "front" or main direction
// along local +x where it has one; a manipulator's arm reaches out along +x from its pedestal) and
// then normalized (x-y surface centroid at the origin, bottom at z = 0).

#include "ess/world/templates.hpp"

#include "ess/world/primitives.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace ess::world {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
double deg(double d) { return d * kPi / 180.0; }

/// Accumulates primitives into one mesh.
class Builder {
 public:
  Builder& add(const Mesh& m) {
    mesh_.append(m);
    return *this;
  }
  /// Axis-aligned box from corners.
  Builder& boxMM(double x0, double y0, double z0, double x1, double y1, double z1) {
    return add(prim::boxMinMax(Vector3d(x0, y0, z0), Vector3d(x1, y1, z1)));
  }
  /// Axis-aligned box from size and centre.
  Builder& boxC(double sx, double sy, double sz, double cx, double cy, double cz) {
    return add(prim::box(Vector3d(sx, sy, sz), Vector3d(cx, cy, cz)));
  }
  /// Box of `size` whose local x axis points from a to b (length |b - a| + extra), rotated about
  /// that axis by nothing: the box's local y stays horizontal.
  Builder& beam(const Vector3d& a, const Vector3d& b, double width_y, double height,
                double extra = 0.0) {
    const Vector3d d = b - a;
    const double len = d.norm();
    const Vector3d ux = d / len;
    Vector3d uy = Vector3d::UnitZ().cross(ux);
    if (uy.norm() < 1e-9) uy = Vector3d::UnitY();
    uy.normalize();
    const Vector3d uz = ux.cross(uy);
    Isometry3d pose = Isometry3d::Identity();
    pose.linear().col(0) = ux;
    pose.linear().col(1) = uy;
    pose.linear().col(2) = uz;
    pose.translation() = 0.5 * (a + b);
    return add(prim::box(Vector3d(len + extra, width_y, height), pose));
  }
  Builder& cylZ(double r, double z0, double z1, double cx = 0, double cy = 0, int seg = 16) {
    return add(prim::cylinderZ(r, z0, z1, cx, cy, seg));
  }
  Builder& frustum(double r0, double r1, double z0, double z1, double cx = 0, double cy = 0,
                   int seg = 16) {
    return add(prim::frustumZ(r0, r1, z0, z1, cx, cy, seg));
  }
  Builder& cyl(const Vector3d& a, const Vector3d& b, double r, int seg = 16) {
    return add(prim::cylinderBetween(a, b, r, seg));
  }
  Builder& prismZ(const std::vector<Vector2d>& outline, double z0, double z1) {
    return add(prim::prismZ(outline, z0, z1));
  }
  Builder& prismY(const std::vector<Vector2d>& outline_xz, double y0, double y1) {
    return add(prim::prismY(outline_xz, y0, y1));
  }
  Mesh take() {
    Mesh m = std::move(mesh_);
    mesh_ = Mesh{};
    return m;
  }

 private:
  Mesh mesh_;
};

// ---------------------------------------------------------------------------------------------
// Six-axis manipulators on pedestals.

struct ArmSpec {
  bool round_pedestal = false;
  double ped_w = 0.8;    ///< box side or cylinder diameter
  double ped_h = 0.5;    ///< pedestal height
  double base_r = 0.3;   ///< rotating base (A1) radius
  double base_h = 0.2;
  double sh_off = 0.18;  ///< A2 axis offset from the A1 axis, along +x
  double sh_h = 0.3;     ///< A2 height above the base top
  double sh_w = 0.45;    ///< carousel / shoulder width (y)
  double l1 = 0.7;       ///< upper arm A2-A3
  double l2 = 0.7;       ///< forearm A3-A5
  double th1 = 60;       ///< upper arm elevation from horizontal, deg
  double th2 = 0;        ///< forearm elevation, deg
  double th3 = -60;      ///< wrist/tool direction, deg
  double r1 = 0.11;      ///< upper arm half thickness
  double r2 = 0.08;      ///< forearm radius
  double tool = 0.25;    ///< tool length
  bool gripper = false;  ///< gripper (box jaws) instead of a spot-welding tip
};

// The part fixed to the floor: foot plate, pedestal and the rotating base's drum (A1 turns about
// its axis, so the drum looks the same in every configuration). Its top, in the template frame.
double baseTopZ(const ArmSpec& s) { return s.ped_h + s.base_h - 0.01; }
// Farthest reach of any configuration from the A1 axis (x-y), with the tool and some margin.
double reachOf(const ArmSpec& s) { return s.sh_off + 0.12 + s.l1 + s.l2 + 0.15 + s.tool + 0.2; }

// `q` offsets the template's configuration: A1 turns everything above the base about the A1 axis
// (the template's z axis before normalisation), A2, A3, A5 add to th1, th2, th3.
Mesh buildManipulator(const ArmSpec& spec, const JointPose& q = {}) {
  ArmSpec s = spec;
  s.th1 += q.a2_rad * 180.0 / kPi;
  s.th2 += q.a3_rad * 180.0 / kPi;
  s.th3 += q.a5_rad * 180.0 / kPi;
  Builder b;
  const double hw = 0.5 * s.ped_w;
  // Foot plate and pedestal.
  if (s.round_pedestal) {
    b.cylZ(hw + 0.05, 0.0, 0.03, 0, 0, 24);
    b.cylZ(hw, 0.03, s.ped_h, 0, 0, 24);
    b.cylZ(hw + 0.03, s.ped_h - 0.04, s.ped_h, 0, 0, 24);  // top flange
  } else {
    b.boxMM(-hw - 0.05, -hw - 0.05, 0.0, hw + 0.05, hw + 0.05, 0.03);
    b.boxMM(-hw, -hw, 0.03, hw, hw, s.ped_h);
    // stiffening ribs on the four sides
    b.boxMM(-0.03, -hw - 0.03, 0.03, 0.03, -hw, s.ped_h - 0.1);
    b.boxMM(-0.03, hw, 0.03, 0.03, hw + 0.03, s.ped_h - 0.1);
  }
  const double z_base = s.ped_h;
  // Rotating base (A1) and carousel.
  b.cylZ(s.base_r, z_base, z_base + s.base_h, 0, 0, 24);
  const double z_top = z_base + s.base_h;
  Mesh base = b.take();  // what A1 does not move
  const Vector3d S(s.sh_off, 0.0, z_top + s.sh_h);
  b.boxMM(-0.5 * s.base_r, -0.5 * s.sh_w, z_top, s.sh_off + 0.12, 0.5 * s.sh_w, S.z() + 0.05);
  // A1 motor at the back of the carousel
  b.cyl(Vector3d(-0.45 * s.base_r, 0.25 * s.sh_w, z_top + 0.02),
        Vector3d(-0.45 * s.base_r, 0.25 * s.sh_w, z_top + 0.3), 0.07, 12);
  // Shoulder (A2) housing, axis along y.
  const double ys = 0.5 * s.sh_w + 0.06;
  b.cyl(Vector3d(S.x(), -ys, S.z()), Vector3d(S.x(), ys, S.z()), 1.25 * s.r1, 20);
  // A2 motor sticking out sideways
  b.cyl(Vector3d(S.x(), ys, S.z()), Vector3d(S.x(), ys + 0.15, S.z()), 0.08, 12);
  // Upper arm.
  const Vector3d d1(std::cos(deg(s.th1)), 0.0, std::sin(deg(s.th1)));
  const Vector3d E = S + s.l1 * d1;
  b.beam(S, E, 0.8 * s.sh_w, 2.0 * s.r1);
  // Elbow (A3) housing.
  b.cyl(Vector3d(E.x(), -0.5 * s.sh_w, E.z()), Vector3d(E.x(), 0.5 * s.sh_w, E.z()), 1.15 * s.r1,
        20);
  // Forearm: motor housing behind the elbow, then the tube to the wrist.
  const Vector3d d2(std::cos(deg(s.th2)), 0.0, std::sin(deg(s.th2)));
  const Vector3d W = E + s.l2 * d2;
  b.beam(E - 0.22 * d2, E + 0.25 * s.l2 * d2, 0.55 * s.sh_w, 2.2 * s.r2);
  b.cyl(E + 0.25 * s.l2 * d2, W, s.r2, 16);
  // Wrist (A4-A6), flange and tool.
  const Vector3d d3(std::cos(deg(s.th3)), 0.0, std::sin(deg(s.th3)));
  b.cyl(W - 0.06 * d2, W + 0.06 * d2, 1.2 * s.r2, 16);  // A5 knuckle
  const Vector3d F = W + 0.12 * d3;
  b.cyl(W, F, 0.8 * s.r2, 16);
  b.cyl(F, F + 0.025 * d3, 0.06, 16);  // flange
  const Vector3d T0 = F + 0.025 * d3;
  if (s.gripper) {
    b.beam(T0, T0 + 0.08 * d3, 0.22, 0.16);  // gripper body
    const Vector3d side(0.0, 1.0, 0.0);
    b.beam(T0 + 0.08 * d3 + 0.08 * side, T0 + s.tool * d3 + 0.08 * side, 0.03, 0.06);
    b.beam(T0 + 0.08 * d3 - 0.08 * side, T0 + s.tool * d3 - 0.08 * side, 0.03, 0.06);
  } else {
    b.cyl(T0, T0 + 0.6 * s.tool * d3, 0.045, 12);               // spot-welding gun body
    b.cyl(T0 + 0.6 * s.tool * d3, T0 + s.tool * d3, 0.015, 8);  // electrode arm
  }
  // Energy supply (dress pack) box on top of the upper arm.
  b.beam(S + 0.3 * s.l1 * d1 + Vector3d(0, 0, 1.1 * s.r1), S + 0.8 * s.l1 * d1 + Vector3d(0, 0, 1.1 * s.r1),
         0.12, 0.08);
  Isometry3d turn = Isometry3d::Identity();
  turn.linear() = Eigen::AngleAxisd(q.a1_rad, Vector3d::UnitZ()).toRotationMatrix();
  base.append(b.take().transformed(turn));
  return base;
}

std::vector<std::pair<std::string, ArmSpec>> manipulatorSpecs() {
  std::vector<std::pair<std::string, ArmSpec>> v;
  ArmSpec a;
  // type1: KR 210-like, stretched, tall square pedestal.
  a = ArmSpec{};
  a.ped_w = 0.85; a.ped_h = 0.7; a.base_r = 0.36; a.base_h = 0.22; a.sh_off = 0.2; a.sh_h = 0.3;
  a.sh_w = 0.5; a.l1 = 0.75; a.l2 = 0.7; a.th1 = 70; a.th2 = -8; a.th3 = -70; a.r1 = 0.12;
  a.r2 = 0.09; a.tool = 0.3;
  v.emplace_back("kuka_type1", a);
  // type2: medium robot, arm raised, box pedestal.
  a = ArmSpec{};
  a.ped_w = 0.8; a.ped_h = 0.55; a.base_r = 0.32; a.base_h = 0.2; a.sh_off = 0.18; a.sh_h = 0.28;
  a.sh_w = 0.46; a.l1 = 0.72; a.l2 = 0.72; a.th1 = 75; a.th2 = 5; a.th3 = -70; a.r1 = 0.11;
  a.r2 = 0.08; a.tool = 0.28;
  v.emplace_back("kuka_type2", a);
  // type3: compact robot, folded, round pedestal.
  a = ArmSpec{};
  a.round_pedestal = true; a.ped_w = 0.7; a.ped_h = 0.45; a.base_r = 0.27; a.base_h = 0.18;
  a.sh_off = 0.15; a.sh_h = 0.25; a.sh_w = 0.4; a.l1 = 0.62; a.l2 = 0.6; a.th1 = 82; a.th2 = -35;
  a.th3 = -80; a.r1 = 0.1; a.r2 = 0.07; a.tool = 0.22; a.gripper = true;
  v.emplace_back("kuka_type3", a);
  // type4: low pedestal, arm stretched down to the part.
  a = ArmSpec{};
  a.ped_w = 0.8; a.ped_h = 0.35; a.base_r = 0.34; a.base_h = 0.22; a.sh_off = 0.2; a.sh_h = 0.3;
  a.sh_w = 0.48; a.l1 = 0.8; a.l2 = 0.78; a.th1 = 68; a.th2 = -15; a.th3 = -80; a.r1 = 0.12;
  a.r2 = 0.085; a.tool = 0.3;
  v.emplace_back("kuka_type4", a);
  // type5: tall round pedestal, arm raised high.
  a = ArmSpec{};
  a.round_pedestal = true; a.ped_w = 0.8; a.ped_h = 0.9; a.base_r = 0.33; a.base_h = 0.2;
  a.sh_off = 0.18; a.sh_h = 0.3; a.sh_w = 0.46; a.l1 = 0.7; a.l2 = 0.75; a.th1 = 68; a.th2 = 12;
  a.th3 = -65; a.r1 = 0.11; a.r2 = 0.08; a.tool = 0.3;
  v.emplace_back("kuka_type5", a);
  // type6: medium pedestal, forearm pointing down (folded).
  a = ArmSpec{};
  a.round_pedestal = true; a.ped_w = 0.75; a.ped_h = 0.6; a.base_r = 0.3; a.base_h = 0.2; a.sh_off = 0.17; a.sh_h = 0.27;
  a.sh_w = 0.44; a.l1 = 0.7; a.l2 = 0.7; a.th1 = 75; a.th2 = -20; a.th3 = -85; a.r1 = 0.105;
  a.r2 = 0.08; a.tool = 0.26;
  v.emplace_back("kuka_type6", a);
  // type7: small handling robot with gripper, round pedestal, arm horizontal.
  a = ArmSpec{};
  a.round_pedestal = true; a.ped_w = 0.6; a.ped_h = 0.75; a.base_r = 0.24; a.base_h = 0.16;
  a.sh_off = 0.13; a.sh_h = 0.22; a.sh_w = 0.36; a.l1 = 0.55; a.l2 = 0.6; a.th1 = 70; a.th2 = 0;
  a.th3 = -30; a.r1 = 0.085; a.r2 = 0.065; a.tool = 0.22; a.gripper = true;
  v.emplace_back("kuka_type7", a);
  // type8: heavy robot, high box pedestal, long reach, forearm raised.
  a = ArmSpec{};
  a.ped_w = 0.9; a.ped_h = 0.8; a.base_r = 0.38; a.base_h = 0.24; a.sh_off = 0.22; a.sh_h = 0.32;
  a.sh_w = 0.52; a.l1 = 0.8; a.l2 = 0.7; a.th1 = 68; a.th2 = 20; a.th3 = -70; a.r1 = 0.13;
  a.r2 = 0.095; a.tool = 0.32;
  v.emplace_back("kuka_type8", a);
  return v;
}

// ---------------------------------------------------------------------------------------------
// Car body line equipment.

/// Skeleton fixture holding a car body: 4.5 m (x) x 1.6 m (y) x 1.2 m (z).
void addCarBodyFrame(Builder& b) {
  const double L = 4.5, W = 1.6;
  // Base rails and cross members on the floor.
  for (double y : {-0.5 * W + 0.06, 0.5 * W - 0.06}) b.boxC(L, 0.12, 0.14, 0, y, 0.07);
  for (double x : {-0.5 * L + 0.06, -0.75, 0.75, 0.5 * L - 0.06}) b.boxC(0.12, W - 0.24, 0.12, x, 0, 0.06);
  // Posts with locating pins and support pads.
  for (double x : {-1.7, -0.2, 1.7})
    for (double y : {-0.6, 0.6}) {
      b.boxC(0.1, 0.1, 1.05, x, y, 0.14 + 0.525);
      b.boxC(0.22, 0.18, 0.04, x, y, 1.21);
      b.cylZ(0.02, 1.23, 1.25, x, y, 8);
    }
  // Upper longitudinal rails and a cross tie.
  for (double y : {-0.6, 0.6}) b.boxC(3.5, 0.08, 0.1, 0, y, 0.95);
  b.boxC(0.08, 1.12, 0.08, -0.2, 0, 0.95);
  // Clamp units at the ends.
  for (double x : {-2.05, 2.05}) {
    b.boxC(0.12, 0.3, 0.45, x, 0, 0.14 + 0.225);
    b.boxC(0.2, 0.14, 0.12, x, 0, 0.65);
  }
}

Mesh buildCarBodyHolder() {
  Builder b;
  addCarBodyFrame(b);
  return b.take();
}

Mesh buildCarBodyHolderLoaded() {
  Builder b;
  addCarBodyFrame(b);
  // Simplified body-in-white shell resting on the pads: side profile extruded across the width.
  const double zb = 1.23;
  std::vector<Vector2d> profile = {{-2.2, zb},         {2.2, zb},         {2.22, zb + 0.45},
                                   {1.2, zb + 0.62},   {0.45, zb + 1.12}, {-0.9, zb + 1.16},
                                   {-1.95, zb + 0.75}, {-2.2, zb + 0.55}};
  b.prismY(profile, -0.78, 0.78);
  return b.take();
}

/// Type tag reader: base plate, 1.8 m post, horizontal arm and the reader head.
Mesh buildTypeTagReader() {
  Builder b;
  b.boxC(0.4, 0.4, 0.02, 0, 0, 0.01);
  b.boxC(0.1, 0.1, 1.78, 0, 0, 0.02 + 0.89);
  b.boxC(0.35, 0.06, 0.06, 0.15, 0, 1.6);
  b.boxC(0.14, 0.24, 0.2, 0.3, 0, 1.52);   // reader head
  b.cyl(Vector3d(0.37, 0, 1.52), Vector3d(0.4, 0, 1.52), 0.05, 12);  // lens
  b.boxC(0.16, 0.08, 0.25, 0, 0.09, 1.1);  // junction box
  return b.take();
}

/// Lifter: 2.5 m (x) x 2.0 m (y) frame, four 2.5 m posts, cross beams and a platform.
Mesh buildLifter() {
  Builder b;
  const double hx = 1.25, hy = 1.0, H = 2.5, p = 0.16;
  // Base frame.
  for (double y : {-hy + 0.08, hy - 0.08}) b.boxC(2 * hx, 0.16, 0.12, 0, y, 0.06);
  for (double x : {-hx + 0.08, hx - 0.08}) b.boxC(0.16, 2 * hy - 0.32, 0.12, x, 0, 0.06);
  // Posts and top frame.
  for (double x : {-hx + 0.5 * p, hx - 0.5 * p})
    for (double y : {-hy + 0.5 * p, hy - 0.5 * p}) b.boxC(p, p, H - 0.12, x, y, 0.12 + 0.5 * (H - 0.12));
  for (double y : {-hy + 0.5 * p, hy - 0.5 * p}) b.boxC(2 * hx, p, 0.14, 0, y, H + 0.07);
  for (double x : {-hx + 0.5 * p, hx - 0.5 * p}) b.boxC(p, 2 * hy - 2 * p, 0.14, x, 0, H + 0.07);
  // Drive unit on top, chains (thin boxes) along the posts.
  b.boxC(0.6, 0.4, 0.3, 0, hy - 0.25, H + 0.29);
  b.cyl(Vector3d(-hx + p, hy - 0.25, H + 0.25), Vector3d(hx - p, hy - 0.25, H + 0.25), 0.05, 12);
  for (double x : {-hx + p + 0.04, hx - p - 0.04}) b.boxC(0.03, 0.06, H - 0.3, x, hy - 0.25, 0.15 + 0.5 * (H - 0.3));
  // Platform (raised to the transfer height) with forks.
  b.boxC(2 * hx - 2 * p - 0.04, 1.5, 0.08, 0, -0.1, 0.84);
  for (double y : {-0.5, 0.3}) b.boxC(2 * hx - 2 * p - 0.04, 0.1, 0.12, 0, y, 0.94);
  return b.take();
}

/// Filtration station: 2 m (x) x 1.2 m (y) x 2.2 m unit with ducts on top.
Mesh buildFiltrationStation() {
  Builder b;
  b.boxC(2.0, 1.2, 0.1, 0, 0, 0.05);        // plinth
  b.boxC(1.96, 1.16, 2.1, 0, 0, 0.1 + 1.05);  // housing
  b.boxC(0.9, 0.04, 1.5, -0.45, -0.6, 1.0);   // service door
  b.boxC(0.5, 0.05, 0.3, 0.55, -0.6, 1.7);    // control panel
  // Ducts and filter cartridges.
  b.cylZ(0.22, 2.2, 2.9, -0.55, 0, 20);
  b.cylZ(0.22, 2.2, 2.9, 0.55, 0, 20);
  b.cyl(Vector3d(-0.9, 0, 2.95), Vector3d(0.9, 0, 2.95), 0.18, 20);
  b.cylZ(0.25, 2.2, 2.45, 0.0, 0.0, 20);  // fan
  b.frustum(0.3, 0.12, 2.2, 2.6, 0.0, 0.35, 16);  // exhaust hood
  return b.take();
}

/// Belt conveyor: 10 m (x) x 1.0 m (y), belt at 0.8 m, legs every ~2 m, drive at one end.
Mesh buildConveyor() {
  Builder b;
  const double L = 10.0, W = 1.0;
  b.boxC(L - 0.2, W - 0.1, 0.05, 0, 0, 0.775);  // belt
  for (double y : {-0.5 * W + 0.04, 0.5 * W - 0.04}) b.boxC(L, 0.08, 0.18, 0, y, 0.71);  // side frames
  for (double x : {-0.5 * L + 0.1, 0.5 * L - 0.1})
    b.cyl(Vector3d(x, -0.5 * W + 0.08, 0.75), Vector3d(x, 0.5 * W - 0.08, 0.75), 0.07, 16);  // rollers
  for (int i = 0; i <= 5; ++i) {
    const double x = -0.5 * L + 0.15 + i * (L - 0.3) / 5.0;
    for (double y : {-0.5 * W + 0.06, 0.5 * W - 0.06}) b.boxC(0.08, 0.08, 0.62, x, y, 0.31);
    b.boxC(0.06, W - 0.2, 0.06, x, 0, 0.2);  // cross tie
  }
  b.boxC(0.4, 0.3, 0.35, 0.5 * L - 0.4, 0.5 * W + 0.15, 0.55);  // drive motor + gearbox
  return b.take();
}

// ---------------------------------------------------------------------------------------------
// Cabinets and closets.

/// A cabinet of width w (x), depth d (y), height h; doors face -y. `doors` door panels.
Mesh buildCabinet(double w, double d, double h, int doors, bool roof_duct) {
  Builder b;
  b.boxC(w, d, 0.1, 0, 0, 0.05);                   // plinth
  b.boxC(w, d, h - 0.1, 0, 0, 0.1 + 0.5 * (h - 0.1));  // body
  const double dw = w / doors;
  for (int i = 0; i < doors; ++i) {
    const double cx = -0.5 * w + (i + 0.5) * dw;
    b.boxC(dw - 0.04, 0.02, h - 0.2, cx, -0.5 * d - 0.01, 0.1 + 0.5 * (h - 0.1));  // door
    const double hx = cx + ((i % 2 == 0) ? 0.35 : -0.35) * dw;
    b.boxC(0.03, 0.04, 0.18, hx, -0.5 * d - 0.04, 0.1 + 0.5 * (h - 0.1));  // handle
  }
  if (roof_duct) b.boxC(0.3, 0.3, 0.25, 0.5 * w - 0.25, 0.5 * d - 0.2, h + 0.125);
  return b.take();
}

Mesh buildRobotController() {
  Builder b;
  b.boxC(0.79, 0.55, 0.05, 0, 0, 0.025);
  b.boxC(0.79, 0.55, 1.05, 0, 0, 0.05 + 0.525);
  b.boxC(0.6, 0.02, 0.4, 0, -0.285, 0.75);  // front panel
  b.boxC(0.3, 0.02, 0.3, 0, 0.285, 0.6);    // fan grille
  for (double x : {-0.3, 0.3}) b.boxC(0.04, 0.5, 0.05, x, 0, 1.125);  // lifting lugs
  b.boxC(0.25, 0.1, 0.18, 0.25, -0.33, 0.9);  // teach pendant holder
  return b.take();
}

// ---------------------------------------------------------------------------------------------
// Floor items.

Mesh buildCableChannel(double length, double width, double height) {
  Builder b;
  b.boxC(length, width, height - 0.01, 0, 0, 0.5 * (height - 0.01));   // trough
  b.boxC(length - 0.02, width + 0.02, 0.01, 0, 0, height - 0.005);     // cover
  const int n = std::max(2, static_cast<int>(length / 1.5));
  for (int i = 0; i <= n; ++i) {  // cover joints / clamps
    const double x = -0.5 * length + 0.05 + i * (length - 0.1) / n;
    b.boxC(0.04, width + 0.04, 0.02, x, 0, height - 0.01);
  }
  return b.take();
}

Mesh buildTable(double L, double W, double H, bool workbench) {
  Builder b;
  b.boxC(L, W, 0.04, 0, 0, H - 0.02);  // top
  for (double x : {-0.5 * L + 0.05, 0.5 * L - 0.05})
    for (double y : {-0.5 * W + 0.05, 0.5 * W - 0.05}) b.boxC(0.05, 0.05, H - 0.04, x, y, 0.5 * (H - 0.04));
  for (double y : {-0.5 * W + 0.05, 0.5 * W - 0.05}) b.boxC(L - 0.1, 0.03, 0.05, 0, y, 0.15);  // stretchers
  if (workbench) {
    b.boxC(L, 0.03, 0.8, 0, 0.5 * W - 0.015, H + 0.4);      // perforated back panel
    b.boxC(0.5, W - 0.15, 0.45, 0.5 * L - 0.35, 0, H - 0.265);  // drawer unit
    b.boxC(L - 0.1, W - 0.1, 0.03, 0, 0, 0.2);               // lower shelf
    b.boxC(0.3, 0.2, 0.15, -0.4, 0.1, H + 0.075);            // vice
  }
  return b.take();
}

/// Euro pallet 1.2 m (x) x 0.8 m (y) x 0.144 m at height z0.
void addEuroPallet(Builder& b, double z0) {
  // 9 blocks (0.145 x 0.1 x 0.078) on 3 bottom boards (0.022), 3 stringer boards, 5 top boards.
  for (double y : {-0.35, 0.0, 0.35}) b.boxC(1.2, 0.1, 0.022, 0, y, z0 + 0.011);
  for (double x : {-0.5275, 0.0, 0.5275})
    for (double y : {-0.35, 0.0, 0.35}) b.boxC(0.145, 0.1, 0.078, x, y, z0 + 0.022 + 0.039);
  for (double y : {-0.35, 0.0, 0.35}) b.boxC(1.2, 0.1, 0.022, 0, y, z0 + 0.1 + 0.011);
  for (double x : {-0.5275, -0.2638, 0.0, 0.2638, 0.5275}) b.boxC(0.145, 0.8, 0.022, x, 0, z0 + 0.122 + 0.011);
}

Mesh buildEuroPallet() {
  Builder b;
  addEuroPallet(b, 0.0);
  return b.take();
}

Mesh buildPalletStack() {
  Builder b;
  for (int i = 0; i < 6; ++i) addEuroPallet(b, i * 0.144);
  return b.take();
}

Mesh buildPalletWithBoxes() {
  Builder b;
  addEuroPallet(b, 0.0);
  const double z = 0.144;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) b.boxC(0.58, 0.38, 0.4, -0.3 + 0.6 * i, -0.2 + 0.4 * j, z + 0.2);
  b.boxC(0.58, 0.38, 0.35, -0.3, -0.2, z + 0.4 + 0.175);
  b.boxC(0.58, 0.38, 0.35, 0.3, 0.2, z + 0.4 + 0.175);
  return b.take();
}

/// Spot-welding gun parked on a stand: base plate, post, C-shaped gun.
Mesh buildWeldingGunStand(bool double_gun) {
  Builder b;
  const double w = double_gun ? 1.2 : 0.8;
  b.boxC(w, 0.6, 0.03, 0, 0, 0.015);
  const std::vector<double> xs = double_gun ? std::vector<double>{-0.3, 0.3} : std::vector<double>{0.0};
  for (double x : xs) {
    b.boxC(0.12, 0.12, 1.1, x, 0, 0.03 + 0.55);
    b.boxC(0.3, 0.25, 0.05, x, 0, 1.155);  // cradle
    // C-gun: transformer body, two arms and electrodes.
    b.boxC(0.22, 0.2, 0.3, x, 0, 1.33);
    b.boxC(0.06, 0.5, 0.06, x, -0.33, 1.45);
    b.boxC(0.06, 0.5, 0.06, x, -0.33, 1.22);
    b.cyl(Vector3d(x, -0.56, 1.42), Vector3d(x, -0.56, 1.36), 0.018, 8);
    b.cyl(Vector3d(x, -0.56, 1.25), Vector3d(x, -0.56, 1.31), 0.018, 8);
    b.cyl(Vector3d(x, 0.1, 1.4), Vector3d(x, 0.25, 1.4), 0.05, 12);  // cylinder actuator
  }
  b.boxC(0.25, 0.15, 0.3, 0.5 * w - 0.15, 0.2, 0.2);  // water/air unit
  return b.take();
}

Mesh buildColumnRound() {
  Builder b;
  b.boxC(0.6, 0.6, 0.03, 0, 0, 0.015);
  b.cylZ(0.2, 0.03, 4.0, 0, 0, 24);
  b.cylZ(0.26, 0.03, 0.25, 0, 0, 24);  // collision protection collar
  return b.take();
}

Mesh buildColumnSquare() {
  Builder b;
  b.boxC(0.6, 0.6, 0.03, 0, 0, 0.015);
  b.boxC(0.35, 0.35, 4.0, 0, 0, 0.03 + 2.0);
  for (double s : {-1.0, 1.0}) {  // corner protectors
    b.boxC(0.45, 0.05, 0.8, 0, s * 0.2, 0.43);
  }
  return b.take();
}

Mesh buildToolRack() {
  Builder b;
  const double L = 1.5, D = 0.5, H = 1.8;
  for (double x : {-0.5 * L + 0.03, 0.5 * L - 0.03})
    for (double y : {-0.5 * D + 0.03, 0.5 * D - 0.03}) b.boxC(0.05, 0.05, H, x, y, 0.5 * H);
  for (double z : {0.1, 0.7, 1.3}) b.boxC(L, D, 0.03, 0, 0, z);
  b.boxC(L, 0.02, 0.5, 0, 0.5 * D - 0.01, H - 0.25);  // tool board
  for (int i = 0; i < 4; ++i) b.boxC(0.1, 0.15, 0.25, -0.5 + i * 0.33, 0, 0.7 + 0.14);  // tools
  return b.take();
}

/// Wire-mesh parts container (gitterbox) 1.24 x 0.835 x 0.97 m.
Mesh buildPartsBin() {
  Builder b;
  for (double x : {-0.57, 0.57})
    for (double y : {-0.37, 0.37}) b.boxC(0.1, 0.1, 0.15, x, y, 0.075);  // feet
  b.boxC(1.24, 0.835, 0.04, 0, 0, 0.17);  // floor
  for (double y : {-0.4, 0.4}) b.boxC(1.24, 0.03, 0.78, 0, y, 0.19 + 0.39);
  for (double x : {-0.605, 0.605}) b.boxC(0.03, 0.77, 0.78, x, 0, 0.19 + 0.39);
  b.boxC(1.1, 0.7, 0.3, 0, 0, 0.19 + 0.15);  // parts inside
  return b.take();
}

Mesh buildBarrel() {
  Builder b;
  b.cylZ(0.29, 0.0, 0.88, 0, 0, 24);
  for (double z : {0.0, 0.29, 0.58, 0.86}) b.cylZ(0.3, z, z + 0.02, 0, 0, 24);  // rings
  b.cylZ(0.03, 0.88, 0.9, 0.15, 0.0, 8);  // bung
  return b.take();
}

Mesh buildSafetyFencePost() {
  Builder b;
  b.boxC(0.2, 0.2, 0.01, 0, 0, 0.005);
  b.boxC(0.06, 0.06, 2.2, 0, 0, 0.01 + 1.1);
  for (double z : {0.6, 1.4}) b.boxC(0.1, 0.1, 0.05, 0, 0, z);  // mesh clamps
  return b.take();
}

Mesh buildCompressor() {
  Builder b;
  b.cyl(Vector3d(-0.75, 0, 0.4), Vector3d(0.75, 0, 0.4), 0.25, 20);  // air tank
  for (double x : {-0.55, 0.55}) b.boxC(0.12, 0.4, 0.15, x, 0, 0.075);  // saddles
  b.boxC(0.9, 0.5, 0.45, 0.1, 0, 0.65 + 0.225);  // compressor unit
  b.cylZ(0.12, 1.1, 1.3, -0.15, 0, 16);          // filter
  b.boxC(0.3, 0.08, 0.25, 0.4, -0.29, 0.95);    // pressure switch box
  return b.take();
}

/// Pallet shelf rack 2.7 m (x) x 1.1 m (y) x 3 m, three beam levels, pallets on two of them.
Mesh buildShelfRack() {
  Builder b;
  const double L = 2.7, D = 1.1, H = 3.0;
  for (double x : {-0.5 * L + 0.05, 0.5 * L - 0.05})
    for (double y : {-0.5 * D + 0.05, 0.5 * D - 0.05}) b.boxC(0.09, 0.09, H, x, y, 0.5 * H);
  for (double x : {-0.5 * L + 0.05, 0.5 * L - 0.05})
    for (double z : {0.4, 1.5, 2.6}) b.boxC(0.05, D - 0.1, 0.05, x, 0, z);  // frame bracing
  for (double z : {0.25, 1.35, 2.45})
    for (double y : {-0.5 * D + 0.05, 0.5 * D - 0.05}) b.boxC(L - 0.1, 0.05, 0.12, 0, y, z);
  // Pallets with loads on the first and second levels.
  Builder p;
  addEuroPallet(p, 0.0);
  p.boxC(1.1, 0.75, 0.6, 0, 0, 0.144 + 0.3);
  Mesh pal = p.take();
  Eigen::Isometry3d rot = Eigen::Isometry3d::Identity();
  rot.linear() = Eigen::AngleAxisd(kPi / 2, Vector3d::UnitZ()).toRotationMatrix();
  for (double z : {0.31, 1.41})
    for (double x : {-0.6, 0.6}) {
      Eigen::Isometry3d t = rot;
      t.translation() = Vector3d(x, 0, z);
      b.add(pal.transformed(t));
    }
  return b.take();
}

Mesh buildTrolley() {
  Builder b;
  for (double x : {-0.42, 0.42})
    for (double y : {-0.24, 0.24}) {
      b.cyl(Vector3d(x, y - 0.02, 0.075), Vector3d(x, y + 0.02, 0.075), 0.075, 12);  // wheels
      b.boxC(0.06, 0.06, 0.08, x, y, 0.19);
    }
  b.boxC(1.0, 0.6, 0.05, 0, 0, 0.255);  // lower deck
  b.boxC(1.0, 0.6, 0.04, 0, 0, 0.8);   // upper deck
  for (double x : {-0.47, 0.47})
    for (double y : {-0.27, 0.27}) b.boxC(0.03, 0.03, 0.52, x, y, 0.28 + 0.26);
  b.cyl(Vector3d(-0.5, -0.25, 1.0), Vector3d(-0.5, 0.25, 1.0), 0.015, 8);  // handle
  for (double y : {-0.25, 0.25}) b.boxC(0.03, 0.03, 0.2, -0.5, y, 0.9);
  b.boxC(0.5, 0.4, 0.25, 0.1, 0, 0.82 + 0.125);  // load
  return b.take();
}

/// Glue (sealer) station: drum on a platform, pump, control box.
Mesh buildGlueStation() {
  Builder b;
  b.boxC(1.1, 0.8, 0.08, 0, 0, 0.04);
  b.cylZ(0.29, 0.08, 0.96, -0.2, 0, 24);                               // drum
  b.cylZ(0.3, 0.96, 1.02, -0.2, 0, 24);                                // follower plate
  b.cylZ(0.04, 1.02, 1.7, -0.2, 0, 12);                                // pump rod
  b.boxC(0.12, 0.12, 1.6, 0.3, 0.25, 0.08 + 0.8);                       // column
  b.boxC(0.6, 0.12, 0.12, 0.05, 0.25, 1.75);                           // beam
  b.boxC(0.35, 0.25, 0.5, 0.3, -0.2, 0.08 + 0.25 + 0.3);               // control box
  b.cyl(Vector3d(-0.2, 0.0, 1.5), Vector3d(0.3, 0.25, 1.5), 0.025, 8);  // hose
  return b.take();
}

Mesh buildToolChanger() {
  Builder b;
  b.boxC(1.2, 0.45, 0.03, 0, 0, 0.015);
  for (double x : {-0.5, 0.5}) b.boxC(0.08, 0.08, 1.0, x, 0, 0.03 + 0.5);
  b.boxC(1.2, 0.3, 0.06, 0, 0, 1.06);
  for (double x : {-0.35, 0.0, 0.35}) {
    b.cylZ(0.09, 1.09, 1.25, x, 0, 16);  // parked tools
    b.boxC(0.12, 0.12, 0.15, x, 0, 1.325);
  }
  return b.take();
}

Mesh buildOperatorPanel() {
  Builder b;
  b.boxC(0.4, 0.4, 0.02, 0, 0, 0.01);
  b.cylZ(0.05, 0.02, 1.2, 0, 0, 16);
  b.boxC(0.5, 0.15, 0.35, 0, -0.05, 1.35);  // panel housing
  b.cylZ(0.025, 1.525, 1.6, 0.18, -0.05, 12);  // emergency stop
  b.cylZ(0.03, 1.525, 1.95, -0.18, -0.05, 12);  // signal tower
  return b.take();
}

Mesh buildWaterCooler() {
  Builder b;
  b.boxC(1.2, 0.8, 1.5, 0, 0, 0.75);
  b.cylZ(0.3, 1.5, 1.7, 0.0, 0.0, 24);  // fan shroud
  for (double x : {-0.4, 0.4}) b.cyl(Vector3d(x, 0.4, 0.3), Vector3d(x, 0.55, 0.3), 0.04, 12);  // pipes
  return b.take();
}

Mesh buildScrapContainer() {
  Builder b;
  // Skip: trapezoid side profile (x-z) extruded across y.
  std::vector<Vector2d> profile = {{-0.7, 0.1}, {0.7, 0.1}, {1.0, 1.0}, {-1.0, 1.0}};
  b.prismY(profile, -0.6, 0.6);
  for (double y : {-0.5, 0.5}) b.boxC(1.4, 0.1, 0.1, 0, y, 0.05);  // skids
  return b.take();
}

}  // namespace

std::vector<TemplateModel> buildTemplateCatalogue() {
  std::vector<TemplateModel> out;
  auto put = [&out](const std::string& name, const std::string& category, Mesh mesh) {
    normalizeTemplate(mesh);
    out.push_back(TemplateModel{name, category, std::move(mesh), {}});
  };
  for (const auto& [name, spec] : manipulatorSpecs()) {
    put(name, "manipulator", buildManipulator(spec));
    out.back().parts.base_max_z_m = baseTopZ(spec);
    out.back().parts.reach_m = reachOf(spec);
  }
  put("car_body_holder", "car_body_holder", buildCarBodyHolder());
  put("car_body_holder_loaded", "car_body_holder", buildCarBodyHolderLoaded());
  put("type_tag_reader", "type_tag_reader", buildTypeTagReader());
  put("lifter", "lifter", buildLifter());
  put("filtration_station", "filtration_station", buildFiltrationStation());
  put("conveyor", "conveyor", buildConveyor());
  put("closet_small", "closet", buildCabinet(0.8, 0.5, 1.8, 1, false));
  put("closet_large", "closet", buildCabinet(1.6, 0.6, 2.0, 2, false));
  put("control_cabinet", "cabinet", buildCabinet(0.8, 0.6, 2.0, 1, true));
  put("control_cabinet_double", "cabinet", buildCabinet(1.6, 0.6, 2.0, 2, true));
  put("electrical_cabinet", "cabinet", buildCabinet(1.2, 0.5, 1.8, 2, true));
  put("robot_controller", "cabinet", buildRobotController());
  put("cable_channel_short", "cable_channel", buildCableChannel(3.0, 0.3, 0.15));
  put("cable_channel_long", "cable_channel", buildCableChannel(6.0, 0.3, 0.15));
  put("cable_channel_wide", "cable_channel", buildCableChannel(3.0, 0.6, 0.2));
  put("table", "table", buildTable(1.6, 0.8, 0.9, false));
  put("workbench", "table", buildTable(2.0, 0.8, 0.95, true));
  put("euro_pallet", "pallet", buildEuroPallet());
  put("pallet_stack", "pallet", buildPalletStack());
  put("pallet_with_boxes", "pallet", buildPalletWithBoxes());
  put("welding_gun", "welding_gun", buildWeldingGunStand(false));
  put("welding_gun_double", "welding_gun", buildWeldingGunStand(true));
  put("column_round", "column", buildColumnRound());
  put("column_square", "column", buildColumnSquare());
  put("tool_rack", "rack", buildToolRack());
  put("shelf_rack", "rack", buildShelfRack());
  put("parts_bin", "container", buildPartsBin());
  put("scrap_container", "container", buildScrapContainer());
  put("barrel", "container", buildBarrel());
  put("safety_fence_post", "fence", buildSafetyFencePost());
  put("compressor", "utility", buildCompressor());
  put("water_cooler", "utility", buildWaterCooler());
  put("trolley", "trolley", buildTrolley());
  put("glue_station", "glue_station", buildGlueStation());
  put("tool_changer", "tool_changer", buildToolChanger());
  put("operator_panel", "operator_panel", buildOperatorPanel());
  return out;
}

bool isPoseableManipulator(const std::string& name) {
  for (const auto& [n, spec] : manipulatorSpecs())
    if (n == name) return true;
  return false;
}

TemplateModel reposedManipulator(const std::string& name, const JointPose& q, const std::string& new_name) {
  for (const auto& [n, spec] : manipulatorSpecs()) {
    if (n != name) continue;
    Mesh home = buildManipulator(spec);
    const Eigen::Vector3d t = normalizeTemplate(home);  // the catalogue template's frame
    Mesh posed = buildManipulator(spec, q);
    posed.translate(t);
    TemplateModel m{new_name, "manipulator", std::move(posed), {}};
    m.parts.base_max_z_m = baseTopZ(spec);
    m.parts.reach_m = reachOf(spec);
    return m;
  }
  throw std::invalid_argument("reposedManipulator: '" + name + "' is no manipulator of the built-in catalogue");
}

}  // namespace ess::world
