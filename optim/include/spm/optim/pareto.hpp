// Multi-objective building blocks (all objectives minimized): dominance, the non-dominated set
// with duplicates removed, hypervolume (pagmo's exact algorithms), spacing, the knee point, how
// well a front is filled (its largest gap, the stretches of another front it misses).
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

namespace spm::optim {

using ObjectiveVector = std::vector<double>;

/// a dominates b: no worse in every objective and better in one.
bool dominates(const ObjectiveVector& a, const ObjectiveVector& b);

/// Indices of the non-dominated points, in input order; of several identical objective
/// vectors only the first is kept. Non-finite vectors are skipped.
std::vector<std::size_t> non_dominated(const std::vector<ObjectiveVector>& f);

/// Hypervolume dominated by the points and bounded by `ref` (points that do not strictly
/// dominate ref contribute nothing). Exact, by pagmo::hypervolume.
double hypervolume(const std::vector<ObjectiveVector>& f, const ObjectiveVector& ref);

/// The ideal and nadir of a non-empty set of points (minimized coordinates).
void ideal_nadir(const std::vector<ObjectiveVector>& f, ObjectiveVector& lo, ObjectiveVector& hi);

/// The nadir of `front` padded by `pad` of its range in each objective (of |nadir|, or 1, where
/// the range is 0).
ObjectiveVector padded_nadir(const std::vector<ObjectiveVector>& front, double pad = 0.1);

/// Schott's spacing: the standard deviation of the nearest-neighbour (L1) distances, in
/// coordinates normalized by the front's range. 0 for fewer than 3 points.
double spacing(const std::vector<ObjectiveVector>& front);

/// The knee: after normalizing by the range, the point farthest from the line (two objectives)
/// or plane (three) through the extreme points, on the side of the ideal point.
std::size_t knee(const std::vector<ObjectiveVector>& front);

/// The largest gap of a front, in normalized objectives, and the two points it lies between.
struct FrontGap {
  double distance = 0;       ///< Euclidean, in objectives normalized by (f - lo) / (hi - lo)
  std::size_t a = 0, b = 0;  ///< indices into the front of the two points
};

/// The largest gap between neighbouring points of `front`, in objectives normalized by
/// (f - lo) / (hi - lo) per objective (lo, hi: the normalization's ideal and nadir; an objective
/// with hi <= lo is divided by 1). Two objectives: the points sorted by the first objective (then
/// the second), the largest Euclidean distance between consecutive ones (a before b in that
/// order). Three or more: the largest nearest-neighbour distance, i.e. of each point's distance to
/// its nearest other point the largest (a that point, b its nearest neighbour); this measures
/// isolated points, not the diameter of an empty region. Points with a non-finite objective are
/// skipped; ties go to the first in order. None for fewer than two points.
std::optional<FrontGap> largest_gap(const std::vector<ObjectiveVector>& front,
                                    const ObjectiveVector& lo, const ObjectiveVector& hi);

/// The points of a merged front that a method's front misses (front_holes).
struct FrontHoles {
  std::size_t count = 0;            ///< merged-front points farther than the threshold
  double largest_distance = 0;      ///< the largest such distance (normalized; infinite when the
                                    ///< method's front is empty)
  ObjectiveVector lo, hi;           ///< per objective the min and max over those points (the
                                    ///< fronts' own units; empty when count is 0)
  std::vector<std::size_t> points;  ///< their indices into the merged front, ascending
};

/// The points of `merged_front` whose Euclidean distance to the nearest point of `method_front`
/// exceeds `threshold`, both normalized as in largest_gap: the stretches of the front the method
/// misses while other methods fill them. With an empty method front every finite merged point
/// counts, at an infinite distance. Points with a non-finite objective are skipped.
FrontHoles front_holes(const std::vector<ObjectiveVector>& method_front,
                       const std::vector<ObjectiveVector>& merged_front, const ObjectiveVector& lo,
                       const ObjectiveVector& hi, double threshold);

}  // namespace spm::optim
