#pragma once
// Shifted-object classification (Sec. 3.6.2, 4.1.3, 4.3.3): an object is shifted when |dx| or
// |dy| exceeds the threshold; its true class uses a border value on the true offsets.

#include "ess/check/check.hpp"

#include <map>
#include <string>
#include <vector>

namespace ess::check {

/// Ground truth of one object (ground_truth.csv of ess-world disturb).
struct TruthOffset {
  double dx_m = 0, dy_m = 0, dz_m = 0, dyaw_rad = 0;
  bool shifted = false;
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
  int no_truth = 0;         ///< objects without a ground-truth row, left out
};

/// The matrix for one threshold and border: objects with status Ok and a truth row count.
Classification classify(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth,
                        double threshold_m, double border_m);

/// x-y error of each judged object with truth: hypot(dx - dx_t, dy - dy_t), in result order (Ok only).
std::vector<double> xyErrors(const std::vector<ObjectResult>& results, const std::map<std::string, TruthOffset>& truth);

/// The q-quantile (0..1) of `v` by linear interpolation; NaN for an empty vector.
double quantile(std::vector<double> v, double q);

}  // namespace ess::check
