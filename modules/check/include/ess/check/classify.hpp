#pragma once
// Shifted-object classification (Sec. 3.6.2, 4.1.3, 4.3.3): an object is shifted when |dx| or
// |dy| exceeds the threshold; its true class uses a border value on the true offsets.

#include "ess/check/check.hpp"
#include "ess/check/evidence.hpp"

#include <map>
#include <string>
#include <vector>

namespace ess::check {

/// Ground truth of one object (ground_truth.csv of ess-world disturb).
struct TruthOffset {
  double dx_m = 0, dy_m = 0, dz_m = 0, dyaw_rad = 0;
  bool shifted = false;
  bool removed = false;  ///< taken out of the hall ('real' preset)
  bool reposed = false;  ///< a manipulator in another joint configuration ('real' preset)
};

/// An object of the true hall that the prior does not know (added.csv of 'ess-world disturb').
struct TruthAdded {
  std::string name;
  double x_m = 0, y_m = 0, yaw_rad = 0, size_x_m = 0, size_y_m = 0, height_m = 0;
};

/// Confusion matrix written as TN FP / FN TP; positive = shifted.
struct Confusion {
  int tn = 0, fp = 0, fn = 0, tp = 0;
  int total() const { return tn + fp + fn + tp; }
  double accuracy() const;     ///< (TN + TP) / total (1 when empty)
  double sensitivity() const;  ///< TP / (TP + FN) (1 when no positives)
  double specificity() const;  ///< TN / (TN + FP) (1 when no negatives)
};

/// Shifted at `threshold_m`: |dx| > t or |dy| > t.
inline bool isShifted(double dx_m, double dy_m, double threshold_m) {
  return std::abs(dx_m) > threshold_m || std::abs(dy_m) > threshold_m;
}

struct Classification {
  double threshold_m = 0, border_m = 0;
  Confusion matrix;
  int not_enough_data = 0;  ///< objects left out of the matrix (not judged)
  int missing = 0;          ///< objects judged missing, left out of the matrix
  int no_truth = 0;         ///< objects without a ground-truth row, left out
};

/// A yes/no finding against the truth (missing, configuration differs): positive = the finding.
struct EventCounts {
  int tp = 0, fp = 0, fn = 0, tn = 0;
};
/// Predicted Missing against the truth's removed.
EventCounts classifyMissing(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth);
/// Predicted configuration_differs (judged objects) against the truth's reposed; a re-posed object
/// that is not judged counts as a miss.
EventCounts classifyConfiguration(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth);

/// An added object of the truth and the unexpected cluster nearest to it (cluster 0: none within
/// max_distance_m of its centre).
struct AddedMatch {
  std::string name;
  int cluster = 0;
  double centre_error_m = 0;     ///< x-y distance of the centres
  double size_error_m = 0;       ///< largest difference of the footprint's sides (sorted)
  double height_error_m = 0;     ///< |z_max - height|
};
std::vector<AddedMatch> matchUnexpected(const std::vector<UnexpectedCluster>& clusters, const std::vector<TruthAdded>& added,
                                        double max_distance_m = 0.5);

/// The matrix for one threshold and border: objects with status Ok and a truth row count.
Classification classify(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth,
                        double threshold_m, double border_m);

/// x-y error of each judged object with truth: hypot(dx - dx_t, dy - dy_t), in result order (Ok only).
std::vector<double> xyErrors(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth);

/// The q-quantile (0..1) of `v` by linear interpolation; NaN for an empty vector.
double quantile(std::vector<double> v, double q);

}  // namespace ess::check
