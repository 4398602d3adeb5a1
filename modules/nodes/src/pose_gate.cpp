#include "ess/nodes/pose_gate.hpp"

namespace ess::nodes {

Eigen::AlignedBox3d hallWorkspace(const world::HallConfig& h) {
  return Eigen::AlignedBox3d(Eigen::Vector3d(h.x_min_m, h.y_min_m, -0.5), Eigen::Vector3d(h.x_max_m, h.y_max_m, h.height_m));
}

bool PoseGate::accept(const std::string& process, const std::string& channel, const Eigen::Isometry3d& pose) {
  const Eigen::Vector3d p = pose.translation();
  const bool finite = pose.matrix().allFinite();
  bool inside = finite;
  if (finite && box_ && !box_->isEmpty()) {
    const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.01);
    inside = Eigen::AlignedBox3d(box_->min() - margin, box_->max() + margin).contains(p);
  }
  if (inside) {
    rejected_.end(process, "poses outside the hall on " + channel);
    return true;
  }
  rejected_.hit(process, ess::log::cat("a pose on ", channel, " at (", p.x(), ", ", p.y(), ", ", p.z(),
                                       finite ? ") is outside the hall: ignored" : ") is not finite: ignored"));
  return false;
}

}  // namespace ess::nodes
