// Multi-objective building blocks (all objectives minimized): dominance, the non-dominated set
// with duplicates removed, hypervolume (pagmo's exact algorithms), spacing, the knee point.
#pragma once

#include <cstddef>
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

/// The nadir of `front` padded by `pad` of its range in each objective (of |nadir|, or 1, where
/// the range is 0).
ObjectiveVector padded_nadir(const std::vector<ObjectiveVector>& front, double pad = 0.1);

/// Schott's spacing: the standard deviation of the nearest-neighbour (L1) distances, in
/// coordinates normalized by the front's range. 0 for fewer than 3 points.
double spacing(const std::vector<ObjectiveVector>& front);

/// The knee: after normalizing by the range, the point farthest from the line (two objectives)
/// or plane (three) through the extreme points, on the side of the ideal point.
std::size_t knee(const std::vector<ObjectiveVector>& front);

}  // namespace spm::optim
