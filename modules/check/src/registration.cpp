// Per-object pose (Sec. 3.6.2 and beyond): crop, neighbour exclusion, point-to-plane ICP, a coarse
// (x, y, yaw) search when the fit is poor, and the "not enough data" verdict.
#include "ess/check/check.hpp"
#include "ess/common/parallel.hpp"

#include <algorithm>
#include <functional>
#include <map>
#include <tuple>
#include <cmath>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <unordered_set>

namespace ess::check {
namespace {

struct Box {
  Eigen::Vector3f lo, hi;
  bool contains(const Eigen::Vector3f& p) const { return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all(); }
  bool overlaps(const Box& b) const { return (lo.array() <= b.hi.array()).all() && (b.lo.array() <= hi.array()).all(); }
};

Box expand(const world::Aabb& a, double mxy, double mz_lo, double mz_hi) {
  return {(a.min - Eigen::Vector3d(mxy, mxy, mz_lo)).cast<float>(), (a.max + Eigen::Vector3d(mxy, mxy, mz_hi)).cast<float>()};
}

// One point per cell of `cell_m`: a thinned copy at about the model's sample spacing.
std::vector<Eigen::Vector3f> thin(const std::vector<Eigen::Vector3f>& pts, double cell_m) {
  std::unordered_set<std::uint64_t> seen;
  seen.reserve(pts.size());
  std::vector<Eigen::Vector3f> out;
  const double inv = 1.0 / cell_m;
  for (const auto& p : pts) {
    const auto ix = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(p.x() * inv)) + (1 << 20)) & 0x1fffff;
    const auto iy = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(p.y() * inv)) + (1 << 20)) & 0x1fffff;
    const auto iz = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(p.z() * inv)) + (1 << 20)) & 0x1fffff;
    if (seen.insert((ix << 42) | (iy << 21) | iz).second) out.push_back(p);
  }
  return out;
}

std::vector<Eigen::Vector3f> subsample(const std::vector<Eigen::Vector3f>& pts, std::size_t n, std::uint64_t seed) {
  if (pts.size() <= n) return pts;
  std::vector<std::uint32_t> idx(pts.size());
  for (std::uint32_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < n; ++i) {  // partial Fisher-Yates
    std::uniform_int_distribution<std::size_t> u(i, idx.size() - 1);
    std::swap(idx[i], idx[u(rng)]);
  }
  std::vector<Eigen::Vector3f> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(pts[idx[i]]);
  return out;
}

// measured -> model transform of a planar hypothesis: yaw about c, then translation t.
Eigen::Isometry3d planar(const Eigen::Vector3d& c, double tx, double ty, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = c - T.linear() * c + Eigen::Vector3d(tx, ty, 0);
  return T;
}

class Registrar {
 public:
  Registrar(const world::Scene& s, const MeasuredCloud& m, const CheckConfig& c) : scene_(s), measured_(m), cfg_(c) {
    const std::size_t n = s.objects.size();
    // One sampling per template (in its own frame), placed at every object's pose: the outer
    // surface's ray tests run once per template, not per object.
    std::vector<std::size_t> group(n);
    std::vector<std::size_t> firsts;
    {
      std::map<std::tuple<std::string, std::size_t, std::size_t>, std::size_t> first_of;
      for (std::size_t i = 0; i < n; ++i) {
        const auto& o = s.objects[i];
        const auto key = std::make_tuple(o.template_name, o.mesh.vertices.size(), o.mesh.faces.size());
        const auto it = first_of.emplace(key, firsts.size());
        if (it.second) firsts.push_back(i);
        group[i] = it.first->second;
      }
    }
    std::vector<SurfaceSamples> local(firsts.size());
    ess::parallelFor(firsts.size(), c.num_threads, [&](std::size_t g) {
      const auto& o = s.objects[firsts[g]];
      const world::Mesh m = o.mesh.transformed(o.pose.inverse());
      local[g] = sampleWithNormals(m, c.icp_reference_density_per_m2, c.seed * 1000003ULL + firsts[g]);
      if (c.icp_model_exterior_only) local[g] = exteriorSamples(m, local[g]);
    });
    models_.resize(n);
    ess::parallelFor(n, c.num_threads, [&](std::size_t i) {
      const Eigen::Isometry3d& T = s.objects[i].pose;
      const Eigen::Matrix3d R = T.linear();
      const SurfaceSamples& l = local[group[i]];
      SurfaceSamples smp;
      smp.points.reserve(l.points.size());
      smp.normals.reserve(l.normals.size());
      for (std::size_t k = 0; k < l.points.size(); ++k) {
        smp.points.push_back((T * l.points[k].cast<double>()).cast<float>());
        smp.normals.push_back((R * l.normals[k].cast<double>()).cast<float>());
      }
      models_[i] = std::make_unique<SurfaceModel>(std::move(smp));
    });
    crop_.resize(n);
    claim_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      crop_[i] = expand(s.objects[i].bounds, c.crop_margin_m, c.crop_margin_m, c.crop_margin_z_m);
      claim_[i] = expand(s.objects[i].bounds, c.neighbour_claim_m, c.neighbour_claim_m, c.neighbour_claim_m);
    }
    neighbours_.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j)
        if (i != j && crop_[i].overlaps(claim_[j])) neighbours_[i].push_back(static_cast<int>(j));
    spacing_ = 1.0 / std::sqrt(c.icp_reference_density_per_m2);
    // Articulated objects: the base's samples (below the band's top in the template frame).
    base_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& o = s.objects[i];
      if (!o.parts.articulated()) continue;
      SurfaceSamples b;
      const auto& all = models_[i]->samples();
      const Eigen::Isometry3f inv = o.pose.inverse().cast<float>();
      const float top = static_cast<float>(o.parts.base_max_z_m);
      for (std::size_t k = 0; k < all.points.size(); ++k)
        if ((inv * all.points[k]).z() <= top) {
          b.points.push_back(all.points[k]);
          b.normals.push_back(all.normals[k]);
        }
      if (b.points.size() < 50) continue;  // too small a base: judged as a whole
      world::Aabb bb;
      for (const auto& p : b.points) bb.extend(p.cast<double>());
      auto part = std::make_unique<BasePart>();
      part->bounds = bb;
      part->crop = expand(bb, c.crop_margin_m, c.crop_margin_m, 0.0);
      part->model = std::make_unique<SurfaceModel>(std::move(b));
      part->ref = o.pose.translation();  // offsets of the layout origin, as the whole template's
      part->axis = Eigen::Vector3d(bb.center().x(), bb.center().y(), o.pose.translation().z());
      base_[i] = std::move(part);
    }
  }

  bool hasBase(std::size_t i) const { return static_cast<bool>(base_[i]); }

  const std::vector<int>& neighbours(std::size_t i) const { return neighbours_[i]; }

  // Crop points of object i in `box` (thinned to the model spacing; `fine`: to half of it), less
  // the points claimed by the objects in `nbrs`.
  struct Gathered {
    std::vector<Eigen::Vector3f> pts, fine;
    std::size_t crop = 0, excluded = 0;
  };
  Gathered gather(std::size_t i, const Box& box, const std::vector<int>& nbrs, const std::vector<Eigen::Isometry3d>& motion,
                  const std::vector<char>& trusted, const Eigen::Isometry3d& own_inv) const {
    Gathered g;
    const auto idx = measured_.crop(box.lo, box.hi);
    g.crop = idx.size();
    std::vector<Eigen::Vector3f> raw;
    raw.reserve(idx.size());
    for (auto k : idx) raw.push_back(measured_.points()[k]);
    g.pts = thin(raw, spacing_);
    // The seen fraction needs a finer set than the model's spacing (else samples between two
    // thinned points look unseen); claims hardly matter there.
    g.fine = thin(raw, 0.5 * spacing_);
    if (!cfg_.exclude_neighbour_points || nbrs.empty()) return g;
    std::vector<Eigen::Isometry3d> inv;
    for (int j : nbrs) inv.push_back(trusted[j] ? motion[j].inverse() : Eigen::Isometry3d::Identity());
    const float claim = static_cast<float>(cfg_.neighbour_claim_m);
    std::vector<Eigen::Vector3f> kept;
    kept.reserve(g.pts.size());
    for (const auto& p : g.pts) {
      bool claimed = false;
      float d_own = -1;
      for (std::size_t n = 0; n < nbrs.size() && !claimed; ++n) {
        const int j = nbrs[n];
        const Eigen::Vector3f pj = (inv[n] * p.cast<double>()).cast<float>();
        if (!claim_[j].contains(pj)) continue;
        const float dj = std::sqrt(models_[j]->nearestWithin(pj, claim * claim).second);
        if (dj >= claim) continue;
        if (d_own < 0)
          d_own = std::sqrt(models_[i]->nearestWithin((own_inv * p.cast<double>()).cast<float>(), claim * claim).second);
        claimed = dj < d_own;
      }
      if (!claimed) kept.push_back(p);
    }
    g.excluded = g.pts.size() - kept.size();
    g.pts.swap(kept);
    return g;
  }

  // What run() gives the first ICP of object i in the first pass.
  IcpInput firstIcpInput(std::size_t i) const {
    const std::vector<Eigen::Isometry3d> motion(scene_.objects.size(), Eigen::Isometry3d::Identity());
    const std::vector<char> trusted(scene_.objects.size(), 0);
    const Gathered g = gather(i, crop_[i], neighbours_[i], motion, trusted, Eigen::Isometry3d::Identity());
    IcpInput in;
    in.object = i;
    in.model = models_[i]->samples();
    in.points = subsample(g.pts, static_cast<std::size_t>(cfg_.icp_max_points), cfg_.seed + 31ULL * i);
    return in;
  }

  // `motion[j]`: the current estimate of object j (true = motion * prior); `trusted[j]`: use it
  // for claims (else the prior pose). An articulated object: its base decides when judged.
  ObjectResult run(std::size_t i, const std::vector<Eigen::Isometry3d>& motion, const std::vector<char>& trusted,
                   bool second_pass) const {
    const auto& o = scene_.objects[i];
    const Part whole{models_[i].get(), crop_[i], o.bounds, o.pose.translation()};
    ObjectResult w = runPart(i, whole, motion, trusted, second_pass);
    if (!base_[i]) return w;
    // The whole template fits (the twin's configuration): its pose, from all of the surface.
    // Else the base alone decides; the whole template's pose only when the base is not judged.
    ObjectResult r;
    if (w.status == ObjectStatus::Ok && w.fitness >= cfg_.coarse_below_fitness) {
      r = std::move(w);
    } else {
      const BasePart& B = *base_[i];
      ObjectResult b = runPart(i, Part{B.model.get(), B.crop, B.bounds, B.ref}, motion, trusted, second_pass);
      if (b.status == ObjectStatus::Ok) {
        r = std::move(b);
        r.by_base = true;
        r.coarse_search |= w.coarse_search;
      } else if (w.status == ObjectStatus::Ok) {
        r = std::move(w);
      } else {  // neither: the base's verdict, which decides
        b.reason = "base: " + b.reason;
        r = std::move(b);
      }
    }
    r.articulated = true;
    if (r.status == ObjectStatus::Ok) compareConfiguration(i, r, motion, trusted);
    return r;
  }

  // The measured points above the base against the whole template at the estimated pose.
  void compareConfiguration(std::size_t i, ObjectResult& r, const std::vector<Eigen::Isometry3d>& motion,
                            const std::vector<char>& trusted) const {
    const auto& o = scene_.objects[i];
    const Eigen::Isometry3d to_model = r.motion.inverse();
    Box box = crop_[i];
    const Eigen::Vector3f t = (r.motion * base_[i]->axis - base_[i]->axis).cast<float>();
    box.lo.head<2>() += t.head<2>();
    box.hi.head<2>() += t.head<2>();
    const Gathered g = gather(i, box, neighbours_[i], motion, trusted, to_model);
    const Eigen::Isometry3d to_template = o.pose.inverse() * to_model;
    const double top = o.parts.base_max_z_m + 0.03;
    const float d2 = static_cast<float>(cfg_.config_deviation_m * cfg_.config_deviation_m);
    const Eigen::Vector2d axis = base_[i]->axis.head<2>();
    std::size_t upper = 0, dev = 0;
    for (const auto& p : g.pts) {
      const Eigen::Vector3d q = to_model * p.cast<double>();
      if ((to_template * p.cast<double>()).z() <= top) continue;
      if (o.parts.reach_m > 0 && (q.head<2>() - axis).norm() > o.parts.reach_m) continue;
      ++upper;
      if (models_[i]->nearestWithin(q.cast<float>(), d2).second >= d2) ++dev;
    }
    r.upper_points = upper;
    r.deviating_fraction = upper ? static_cast<double>(dev) / static_cast<double>(upper) : 0.0;
    r.configuration_differs =
        static_cast<int>(upper) >= cfg_.config_min_points && r.deviating_fraction >= cfg_.config_differs_fraction;
  }

  struct Part {
    const SurfaceModel* model;
    Box crop;
    world::Aabb bounds;
    Eigen::Vector3d ref;  // the point whose offsets are reported
  };

  ObjectResult runPart(std::size_t i, const Part& P, const std::vector<Eigen::Isometry3d>& motion,
                       const std::vector<char>& trusted, bool second_pass) const {
    const auto& o = scene_.objects[i];
    ObjectResult r;
    r.id = o.id;
    r.name = o.name;
    r.template_name = o.template_name;
    r.category = o.category;
    const Eigen::Isometry3d start = (second_pass && trusted[i]) ? motion[i].inverse() : Eigen::Isometry3d::Identity();
    Gathered g = gather(i, P.crop, neighbours_[i], motion, trusted, start);
    const SurfaceModel& model = *P.model;
    IcpResult best;
    bool have = false;
    if (static_cast<int>(g.pts.size()) >= cfg_.min_inliers) {
      const auto icp_pts = subsample(g.pts, static_cast<std::size_t>(cfg_.icp_max_points), cfg_.seed + 31ULL * i);
      best = model.icp(icp_pts, start, cfg_);
      have = true;
      if (best.fitness < cfg_.coarse_below_fitness) {
        r.coarse_search = true;
        const IcpResult c = coarse(model, P.bounds.center(), g.pts, i, start, cfg_.coarse_window_m, cfg_.coarse_step_m,
                                   cfg_.coarse_yaw_step_rad, std::max(2 * cfg_.inlier_distance_m, spacing_));
        if (better(c, best)) best = c;
      }
    }
    // Far moves (the 'medium' preset): a wider crop and a coarser grid around the prior.
    if (cfg_.wide_window_m > cfg_.coarse_window_m && (!have || best.fitness < cfg_.wide_below_fitness)) {
      const double m = cfg_.wide_window_m + cfg_.crop_margin_m;
      Box wide = expand(P.bounds, m, cfg_.crop_margin_m, cfg_.crop_margin_z_m);
      wide.hi.z() = P.crop.hi.z();
      std::vector<int> nbrs;
      for (std::size_t j = 0; j < scene_.objects.size(); ++j)
        if (j != i && wide.overlaps(claim_[j])) nbrs.push_back(static_cast<int>(j));
      Gathered gw = gather(i, wide, nbrs, motion, trusted, start);
      if (static_cast<int>(gw.pts.size()) >= cfg_.min_inliers) {
        r.coarse_search = true;
        const IcpResult c = coarse(model, P.bounds.center(), gw.pts, i, Eigen::Isometry3d::Identity(), cfg_.wide_window_m,
                                   cfg_.wide_step_m, 2 * cfg_.coarse_yaw_step_rad, 0.5 * cfg_.wide_step_m);
        // Judge both on the wide crop's points (the same footing).
        const IcpResult cw = model.evaluate(gw.pts, c.measured_to_model, cfg_);
        const IcpResult bw = have ? model.evaluate(gw.pts, best.measured_to_model, cfg_) : IcpResult{};
        if (!have || cw.inliers > bw.inliers + bw.inliers / 10 + 20) {
          best = c;
          have = true;
          g = std::move(gw);
        }
      }
    }
    // Re-centre: after a move of more than a quarter of the margin part of the object may lie
    // outside the prior crop (ICP then slides a face along); crop again around the estimate.
    for (int rep = 0; rep < 2 && have; ++rep) {
      const Eigen::Vector3d c0 = P.bounds.center();
      const Eigen::Vector3d t = best.measured_to_model.inverse() * c0 - c0;
      if (t.head<2>().norm() < 0.25 * cfg_.crop_margin_m) break;
      Box b = P.crop;
      b.lo.head<2>() += t.head<2>().cast<float>();
      b.hi.head<2>() += t.head<2>().cast<float>();
      std::vector<int> nbrs;
      for (std::size_t j = 0; j < scene_.objects.size(); ++j)
        if (j != i && b.overlaps(claim_[j])) nbrs.push_back(static_cast<int>(j));
      Gathered gr = gather(i, b, nbrs, motion, trusted, best.measured_to_model);
      if (static_cast<int>(gr.pts.size()) < cfg_.min_inliers) break;
      const auto icp_pts = subsample(gr.pts, static_cast<std::size_t>(cfg_.icp_max_points), cfg_.seed + 53ULL * i);
      IcpResult rc = model.icp(icp_pts, best.measured_to_model, cfg_);
      if (rc.fitness < cfg_.coarse_below_fitness) {  // a face slid along: search around the estimate
        const IcpResult cc = coarse(model, P.bounds.center(), gr.pts, i, best.measured_to_model, cfg_.coarse_window_m, cfg_.coarse_step_m,
                                    cfg_.coarse_yaw_step_rad, std::max(2 * cfg_.inlier_distance_m, spacing_));
        if (better(cc, rc)) rc = cc;
      }
      const IcpResult a = model.evaluate(gr.pts, rc.measured_to_model, cfg_);
      const IcpResult before = model.evaluate(gr.pts, best.measured_to_model, cfg_);
      const bool moved_on = (rc.measured_to_model.translation() - best.measured_to_model.translation()).norm() > 0.005;
      if (a.inliers < before.inliers) break;
      best = rc;
      g = std::move(gr);
      if (!moved_on) break;
    }
    r.crop_points = g.crop;
    r.excluded_points = g.excluded;
    if (!have) {
      r.status = ObjectStatus::NotEnoughData;
      r.reason = "too few measured points (" + std::to_string(g.pts.size()) + ")";
      return r;
    }
    // Final numbers on the points near the estimated surface (the crop may hold other objects).
    const IcpResult fin = model.evaluate(g.pts, best.measured_to_model, cfg_);
    r.fitness = fin.fitness;
    r.rmse_m = fin.rmse_m;
    r.inliers = fin.inliers;
    r.xy_constraint = fin.xy_constraint;
    r.iterations = best.iterations;
    // Seen fraction: model samples with a measured point near them.
    std::vector<char> seen(model.samples().points.size(), 0);
    const float sd2 = static_cast<float>(cfg_.seen_distance_m * cfg_.seen_distance_m);
    for (const auto& p : g.fine) {
      const auto [k, d2] = model.nearestWithin((best.measured_to_model * p.cast<double>()).cast<float>(), sd2);
      if (d2 < sd2) seen[k] = 1;
    }
    std::size_t ns = 0;
    for (char c : seen) ns += c;
    r.seen_fraction = seen.empty() ? 0.0 : static_cast<double>(ns) / static_cast<double>(seen.size());
    offsetsFromMotion(best.measured_to_model.inverse(), P.ref, r);
    char buf[96];
    if (static_cast<int>(r.inliers) < cfg_.min_inliers) {
      r.reason = "too few inliers (" + std::to_string(r.inliers) + ")";
    } else if (r.seen_fraction < cfg_.min_seen_fraction) {
      std::snprintf(buf, sizeof buf, "seen %.1f %% of the surface", 100.0 * r.seen_fraction);
      r.reason = buf;
    } else if (r.fitness < cfg_.min_fitness) {
      std::snprintf(buf, sizeof buf, "poor fit (fitness %.2f)", r.fitness);
      r.reason = buf;
    } else if (r.xy_constraint < cfg_.min_xy_constraint) {
      std::snprintf(buf, sizeof buf, "x-y not constrained (%.1f)", r.xy_constraint);
      r.reason = buf;
    }
    r.status = r.reason.empty() ? ObjectStatus::Ok : ObjectStatus::NotEnoughData;
    return r;
  }

 private:
  // Prefer a clearly better fit; among similar fits, the smaller motion.
  static bool better(const IcpResult& a, const IcpResult& b) {
    if (a.fitness > b.fitness + 0.02) return true;
    if (a.fitness < b.fitness - 0.02) return false;
    return a.measured_to_model.translation().head<2>().norm() + 1e-4 < b.measured_to_model.translation().head<2>().norm();
  }

  // Grid search over (x, y, yaw) about `centre` (measured -> model), scoring the points within
  // `tol_m` of the model; the best separated hypotheses are refined by ICP.
  IcpResult coarse(const SurfaceModel& model, const Eigen::Vector3d& c, const std::vector<Eigen::Vector3f>& pts,
                   std::size_t i, const Eigen::Isometry3d& centre, double window_m, double step_m, double yaw_step_rad,
                   double tol_m) const {
    const auto sp = subsample(pts, static_cast<std::size_t>(cfg_.coarse_max_points), cfg_.seed + 77ULL * i);
    const float tol2 = static_cast<float>(tol_m * tol_m);
    const int nxy = static_cast<int>(std::floor(window_m / step_m + 1e-9));
    const int nyaw = static_cast<int>(std::floor(cfg_.coarse_yaw_window_rad / yaw_step_rad + 1e-9));
    struct Hyp {
      int score;
      double tx, ty, yaw;
    };
    std::vector<Hyp> hyps;
    const std::size_t K = static_cast<std::size_t>(cfg_.coarse_candidates) * 8;
    std::vector<int> top;  // the K best scores so far (min-heap) for early termination
    std::vector<Eigen::Vector3f> moved(sp.size());
    for (std::size_t k = 0; k < sp.size(); ++k) moved[k] = (centre * sp[k].cast<double>()).cast<float>();
    for (int a = -nyaw; a <= nyaw; ++a)
      for (int ix = -nxy; ix <= nxy; ++ix)
        for (int iy = -nxy; iy <= nxy; ++iy) {
          const double tx = ix * step_m, ty = iy * step_m, yaw = a * yaw_step_rad;
          const Eigen::Isometry3f T = planar(c, tx, ty, yaw).cast<float>();
          const int bar = top.size() < K ? 0 : top.front();
          int score = 0;
          const int n = static_cast<int>(moved.size());
          for (int k = 0; k < n; ++k) {
            if (score + (n - k) <= bar) break;  // cannot enter the top K
            if (model.nearestWithin(T * moved[k], tol2).second < tol2) ++score;
          }
          if (score <= bar && top.size() >= K) continue;
          hyps.push_back({score, tx, ty, yaw});
          top.push_back(score);
          std::push_heap(top.begin(), top.end(), std::greater<int>());
          if (top.size() > K) {
            std::pop_heap(top.begin(), top.end(), std::greater<int>());
            top.pop_back();
          }
        }
    std::sort(hyps.begin(), hyps.end(), [](const Hyp& x, const Hyp& y) { return x.score > y.score; });
    // Non-maximum suppression: candidates at least two steps apart.
    std::vector<Hyp> cand;
    for (const auto& h : hyps) {
      bool close = false;
      for (const auto& k : cand)
        close |= std::abs(h.tx - k.tx) < 2.5 * step_m && std::abs(h.ty - k.ty) < 2.5 * step_m &&
                 std::abs(h.yaw - k.yaw) < 2.5 * yaw_step_rad;
      if (!close) cand.push_back(h);
      if (static_cast<int>(cand.size()) >= cfg_.coarse_candidates) break;
    }
    const auto icp_pts = subsample(pts, static_cast<std::size_t>(cfg_.icp_max_points), cfg_.seed + 31ULL * i);
    IcpResult best;
    bool have = false;
    for (const auto& h : cand) {
      const IcpResult r = model.icp(icp_pts, planar(c, h.tx, h.ty, h.yaw) * centre, cfg_);
      if (!have || better(r, best)) {
        best = r;
        have = true;
      }
    }
    return best;
  }

  const world::Scene& scene_;
  const MeasuredCloud& measured_;
  const CheckConfig& cfg_;
  std::vector<std::unique_ptr<SurfaceModel>> models_;
  std::vector<Box> crop_, claim_;
  std::vector<std::vector<int>> neighbours_;
  double spacing_ = 0.02;
  struct BasePart {
    std::unique_ptr<SurfaceModel> model;
    Box crop;
    world::Aabb bounds;
    Eigen::Vector3d ref{Eigen::Vector3d::Zero()};   // the reported point (the layout origin)
    Eigen::Vector3d axis{Eigen::Vector3d::Zero()};  // the base's centre (prior)
  };
  std::vector<std::unique_ptr<BasePart>> base_;  // null: rigid
};

}  // namespace

std::vector<IcpInput> firstIcpInputs(const world::Scene& prior, const MeasuredCloud& measured, const CheckConfig& cfg,
                                     const std::vector<std::size_t>& objects) {
  cfg.checkValid();
  for (std::size_t i : objects)
    if (i >= prior.objects.size())
      throw std::out_of_range("firstIcpInputs: object " + std::to_string(i) + " of " + std::to_string(prior.objects.size()));
  const Registrar reg(prior, measured, cfg);
  std::vector<IcpInput> out;
  out.reserve(objects.size());
  for (std::size_t i : objects) out.push_back(reg.firstIcpInput(i));
  return out;
}

std::vector<ObjectResult> registerObjects(const world::Scene& prior, const MeasuredCloud& measured,
                                          const CheckConfig& cfg, const ProgressFn& progress) {
  cfg.checkValid();
  const std::size_t n = prior.objects.size();
  const Registrar reg(prior, measured, cfg);
  std::vector<ObjectResult> out(n);
  std::vector<Eigen::Isometry3d> motion(n, Eigen::Isometry3d::Identity());
  std::vector<char> trusted(n, 0);
  std::mutex m;
  std::size_t done = 0;
  const std::size_t total = cfg.second_pass ? 2 * n : n;
  ess::parallelFor(n, cfg.num_threads, [&](std::size_t i) {
    out[i] = reg.run(i, motion, trusted, false);
    std::lock_guard<std::mutex> l(m);
    if (progress) progress(++done, total);
  });
  if (!cfg.second_pass) return out;
  for (std::size_t i = 0; i < n; ++i) {
    motion[i] = out[i].motion;
    trusted[i] = out[i].status == ObjectStatus::Ok;
  }
  // Pass 2 for objects whose neighbourhood changed: a neighbour that moved, or itself moved / unjudged.
  auto moved = [&](std::size_t j) {
    return trusted[j] && (std::hypot(out[j].dx_m, out[j].dy_m) > 0.01 || std::abs(out[j].dyaw_rad) > 0.01);
  };
  std::vector<char> redo(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    redo[i] = !trusted[i] || moved(i) || out[i].coarse_search;
    for (int j : reg.neighbours(i)) redo[i] |= moved(static_cast<std::size_t>(j));
  }
  std::vector<ObjectResult> second(n);
  ess::parallelFor(n, cfg.num_threads, [&](std::size_t i) {
    if (redo[i]) second[i] = reg.run(i, motion, trusted, true);
    std::lock_guard<std::mutex> l(m);
    if (progress) progress(++done, total);
  });
  for (std::size_t i = 0; i < n; ++i)
    if (redo[i]) {
      second[i].coarse_search |= out[i].coarse_search;
      out[i] = std::move(second[i]);
    }
  return out;
}

}  // namespace ess::check
