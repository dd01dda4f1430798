#include "spm/workspace.hpp"

#include "clearance_screen.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

#include "spm/clearance.hpp"
#include "spm/halton.hpp"
#include "spm/simd.hpp"
#include "spm/validation.hpp"

namespace spm {

std::vector<FieldIssue> WorkspaceRegion::validate() const {
  std::vector<FieldIssue> e;
  if (!kTiltRange.contains(tilt_max))
    e.push_back(
        {"tilt_max", out_of_range_message(format_number(tilt_max), kTiltRange, "rad"), kTiltRange});
  if (!std::isfinite(torsion_lo))
    e.push_back({"torsion_lo", format_number(torsion_lo) + " rad must be finite"});
  if (!std::isfinite(torsion_hi))
    e.push_back({"torsion_hi", format_number(torsion_hi) + " rad must be finite"});
  else if (std::isfinite(torsion_lo) && !(torsion_hi >= torsion_lo))
    e.push_back({"torsion_hi",
                 "[" + format_number(torsion_lo) + ", " + format_number(torsion_hi) +
                     "] rad must have torsion_lo <= torsion_hi",
                 ValueRange{torsion_lo, std::numeric_limits<double>::infinity(), false, false}});
  if (samples < kMinSamples || samples > kMaxSamples)
    e.push_back({"samples", std::to_string(samples) + " is out of range: expected an integer in [" +
                                std::to_string(kMinSamples) + ", " + std::to_string(kMaxSamples) +
                                "]"});
  return e;
}

namespace {
Eigen::Matrix3d rz(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return R;
}
Eigen::Matrix3d ry(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return R;
}
}  // namespace

std::vector<Eigen::Matrix3d> workspace_orientations(const WorkspaceRegion& region) {
  return workspace_orientations(region, 0, region.samples);
}

std::vector<Eigen::Matrix3d> workspace_orientations(const WorkspaceRegion& region,
                                                    std::size_t first, std::size_t last) {
  throw_if_invalid(region.validate(), "WorkspaceRegion");
  last = std::min(last, region.samples);
  std::vector<Eigen::Matrix3d> out;
  if (first >= last) return out;
  out.reserve(last - first);
  const double c_min = std::cos(region.tilt_max);
  for (std::size_t k = first + 1; k <= last; ++k) {
    const double tilt = std::acos(1.0 - halton(k, 2) * (1.0 - c_min));
    const double az = 2.0 * std::numbers::pi * halton(k, 3);
    const double tor = region.torsion_lo + (region.torsion_hi - region.torsion_lo) * halton(k, 5);
    out.push_back(rz(az) * ry(tilt) * rz(-az) * rz(tor));
  }
  return out;
}

namespace {

/// The chunk size of workspace_visit_order and of workspace_gci's fast path.
constexpr std::size_t kChunk = kWorkspaceOrderChunk;

/// The axes of lane j of a block the kernel evaluated.
struct LaneAxes {
  const simd::Block& b;
  int j;
  Eigen::Vector3d col(int c) const { return {b.out[c][j], b.out[c + 1][j], b.out[c + 2][j]}; }
  Eigen::Vector3d n_prox(int i) const { return col(simd::kNProx + 3 * i); }
  Eigen::Vector3d w(int i) const { return col(simd::kW + 3 * i); }
  Eigen::Vector3d n_dist(int i) const { return col(simd::kNDist + 3 * i); }
};

/// Throws std::invalid_argument unless `order` is empty or permutes the indices of
/// `n` orientations within each chunk of kChunk.
void check_order(std::span<const std::uint32_t> order, std::size_t n) {
  if (order.empty()) return;
  if (order.size() != n)
    throw std::invalid_argument("workspace_gci: the visiting order has " +
                                std::to_string(order.size()) + " entries for " + std::to_string(n) +
                                " orientations");
  std::vector<char> seen(std::min(n, kChunk));
  for (std::size_t c0 = 0; c0 < n; c0 += kChunk) {
    const std::size_t c1 = std::min(n, c0 + kChunk);
    std::fill(seen.begin(), seen.end(), 0);
    for (std::size_t k = c0; k < c1; ++k) {
      const std::size_t i = order[k];
      if (i < c0 || i >= c1 || seen[i - c0])
        throw std::invalid_argument(
            "workspace_gci: the visiting order is not a permutation within chunks of " +
            std::to_string(kChunk) + " (entry " + std::to_string(k) + " is " + std::to_string(i) +
            ")");
      seen[i - c0] = 1;
    }
  }
}

/// Where a range's 1/kappa go, a chunk at a time in the orientations' order (0 for an
/// unreachable or singular orientation), with the range's reachable count and least clearance.
struct RangeTally {
  std::size_t reachable = 0;
  double clearance_deg = std::numeric_limits<double>::infinity();
};
using ChunkSink = void (*)(void* ctx, const double* inv_kappa, std::size_t len);

/// The reference path over orientations [first, last): every orientation with the scalar
/// functions, every clearance computed.
RangeTally workspace_range_scalar(const Model& model, Data& data,
                                  const std::vector<Eigen::Matrix3d>& orientations,
                                  const EvalOptions& opts, std::size_t first, std::size_t last,
                                  ChunkSink sink, void* ctx) {
  RangeTally t;
  std::vector<double> inv_kappa(std::min(last - first, kChunk));
  for (std::size_t c0 = first; c0 < last; c0 += kChunk) {
    const std::size_t len = std::min(last, c0 + kChunk) - c0;
    for (std::size_t i = 0; i < len; ++i) {
      inv_kappa[i] = 0;
      if (inverse_kinematics_axes(model, data, orientations[c0 + i]) != KinStatus::Ok) continue;
      t.clearance_deg = std::min(t.clearance_deg, link_clearance(model, data).degrees());
      jacobian(model, data);
      ++t.reachable;
      if (data.serial_measure.minCoeff() < opts.serial_tol || data.serial_measure.minCoeff() == 0 ||
          data.parallel_measure < opts.parallel_tol || data.parallel_measure == 0)
        continue;  // singular: 1/kappa = 0
      const double kappa = condition_number(model, data);
      if (std::isfinite(kappa)) inv_kappa[i] = 1.0 / kappa;
    }
    sink(ctx, inv_kappa.data(), len);
  }
  return t;
}

/// The fast path over orientations [first, last): the kernel's lanes (the scalar path for a
/// lane it does not settle), the clearance screened, 1/kappa in the orientations' order as the
/// reference gives them.
RangeTally workspace_range_fast(const Model& model, Data& data,
                                const std::vector<Eigen::Matrix3d>& orientations,
                                const EvalOptions& opts, std::span<const std::uint32_t> order,
                                SimdIsa isa, std::size_t first, std::size_t last, ChunkSink sink,
                                void* ctx) {
  RangeTally t;
  if (first >= last) return t;
  const simd::ModelConsts consts = simd_model_consts(model, opts);
  auto blk = std::make_unique<simd::Block>();
  for (auto& row : blk->in) std::fill(std::begin(row), std::end(row), 0.0);  // rates: 0
  std::vector<double> inv_kappa(std::min(last - first, kChunk));  // per orientation of the chunk
  std::array<std::uint32_t, simd::kBlock> lane_k{};
  ClearanceScreen screen;
  std::size_t& reachable = t.reachable;
  double& clearance_deg = t.clearance_deg;
  // The reference path's steps for orientation k (scalar IK, clearance, Jacobian, kappa).
  auto scalar = [&](std::size_t k, std::size_t c0) {
    if (inverse_kinematics_axes(model, data, orientations[k]) != KinStatus::Ok) return;
    ++reachable;
    if (!screen.excludes(DataAxes{data}, clearance_deg)) {
      const double c = link_clearance(model, data).degrees();
      clearance_deg = std::min(clearance_deg, c);
      screen.reference(frames_of(data), c);
    }
    jacobian(model, data);
    if (data.serial_measure.minCoeff() < opts.serial_tol || data.serial_measure.minCoeff() == 0 ||
        data.parallel_measure < opts.parallel_tol || data.parallel_measure == 0)
      return;  // singular: 1/kappa = 0
    const double kappa = condition_number(model, data);
    if (std::isfinite(kappa)) inv_kappa[k - c0] = 1.0 / kappa;
  };
  for (std::size_t c0 = first; c0 < last; c0 += kChunk) {
    const std::size_t len = std::min(last, c0 + kChunk) - c0;
    std::fill(inv_kappa.begin(), inv_kappa.begin() + static_cast<std::ptrdiff_t>(len), 0.0);
    for (std::size_t b = 0; b < len; b += simd::kBlock) {
      const int m = static_cast<int>(std::min<std::size_t>(simd::kBlock, len - b));
      for (int j = 0; j < simd::kBlock; ++j) {  // the columns past m repeat the last one
        const std::size_t v = c0 + b + static_cast<std::size_t>(std::min(j, m - 1));
        const std::uint32_t k = order.empty() ? static_cast<std::uint32_t>(v) : order[v];
        lane_k[static_cast<std::size_t>(j)] = k;
        simd_pack_orientation(*blk, j, orientations[k]);
      }
      simd::evaluate_block(isa, consts, *blk, m, false);
      for (int j = 0; j < m; ++j) {
        const std::size_t k = lane_k[static_cast<std::size_t>(j)];
        if (blk->ok[j] != 1.0 || !orientations[k].allFinite()) {
          scalar(k, c0);  // a lane the kernel did not settle is the scalar path's
          continue;
        }
        // Settled: a regular pose (a root on every leg, measures above their tolerances).
        if (!screen.excludes(LaneAxes{*blk, j}, clearance_deg)) {
          // The exact clearance, of the scalar path's axes.
          if (inverse_kinematics_axes(model, data, orientations[k]) != KinStatus::Ok) {
            scalar(k, c0);
            continue;
          }
          const double c = link_clearance(model, data).degrees();
          clearance_deg = std::min(clearance_deg, c);
          screen.reference(frames_of(data), c);
        }
        ++reachable;
        inv_kappa[k - c0] = 1.0 / blk->out[simd::kCond][j];
      }
    }
    sink(ctx, inv_kappa.data(), len);
  }
  return t;
}

/// Throws std::invalid_argument unless [first, last) is a range of whole chunks of the n
/// orientations (the last one may be short).
void check_range(std::size_t first, std::size_t last, std::size_t n) {
  if (first > last || last > n || first % kChunk != 0 || (last % kChunk != 0 && last != n))
    throw std::invalid_argument("workspace_gci_part: [" + std::to_string(first) + ", " +
                                std::to_string(last) + ") is not a range of whole chunks of " +
                                std::to_string(kChunk) + " of the " + std::to_string(n) +
                                " orientations");
}

RangeTally workspace_range(const Model& model, Data& data,
                           const std::vector<Eigen::Matrix3d>& orientations,
                           const EvalOptions& opts, std::span<const std::uint32_t> order,
                           std::size_t first, std::size_t last, ChunkSink sink, void* ctx) {
  check_order(order, orientations.size());
  const SimdIsa isa = resolve_simd_isa(opts.simd);
  if (isa == SimdIsa::Scalar)
    return workspace_range_scalar(model, data, orientations, opts, first, last, sink, ctx);
  return workspace_range_fast(model, data, orientations, opts, order, isa, first, last, sink, ctx);
}

/// Interleaves the low 10 bits of a, b and c (a Morton code).
std::uint64_t morton3(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  std::uint64_t m = 0;
  for (int bit = 9; bit >= 0; --bit)
    m = (m << 3) | (((a >> bit) & 1u) << 2) | (((b >> bit) & 1u) << 1) | ((c >> bit) & 1u);
  return m;
}

}  // namespace

std::vector<std::uint32_t> workspace_visit_order(const std::vector<Eigen::Matrix3d>& orientations) {
  const std::size_t n = orientations.size();
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument("workspace_visit_order: too many orientations");
  std::vector<std::uint32_t> order(n);
  std::vector<std::array<double, 3>> key(std::min(n, kChunk));
  std::vector<std::pair<std::uint64_t, std::uint32_t>> code(std::min(n, kChunk));
  for (std::size_t c0 = 0; c0 < n; c0 += kChunk) {
    const std::size_t len = std::min(n, c0 + kChunk) - c0;
    // The platform axis's x and y and the twist about z, scaled to the chunk's bounding box.
    std::array<double, 3> lo, hi;
    lo.fill(std::numeric_limits<double>::infinity());
    hi.fill(-std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < len; ++i) {
      const Eigen::Matrix3d& R = orientations[c0 + i];
      key[i] = {R(0, 2), R(1, 2), 2 * std::atan2(R(1, 0) - R(0, 1), 1 + R.trace())};
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], key[i][a]);
        hi[a] = std::max(hi[a], key[i][a]);
      }
    }
    for (std::size_t i = 0; i < len; ++i) {
      std::array<std::uint32_t, 3> q{};
      for (int a = 0; a < 3; ++a) {
        const double t = hi[a] > lo[a] ? (key[i][a] - lo[a]) / (hi[a] - lo[a]) : 0.0;
        q[a] = std::isfinite(t) ? static_cast<std::uint32_t>(std::clamp(t, 0.0, 1.0) * 1023) : 0;
      }
      code[i] = {morton3(q[0], q[1], q[2]), static_cast<std::uint32_t>(c0 + i)};
    }
    std::sort(code.begin(), code.begin() + static_cast<std::ptrdiff_t>(len));
    for (std::size_t i = 0; i < len; ++i) order[c0 + i] = code[i].second;
  }
  return order;
}

WorkspaceResult workspace_gci(const Model& model, Data& data,
                              const std::vector<Eigen::Matrix3d>& orientations,
                              const EvalOptions& opts, std::span<const std::uint32_t> order) {
  double sum = 0;
  const RangeTally t = workspace_range(
      model, data, orientations, opts, order, 0, orientations.size(),
      [](void* ctx, const double* v, std::size_t len) {
        double& s = *static_cast<double*>(ctx);
        for (std::size_t i = 0; i < len; ++i) s += v[i];  // in the orientations' order
      },
      &sum);
  WorkspaceResult r;
  const std::size_t n = orientations.size();
  r.samples = n;
  if (n == 0) return r;
  r.gci = sum / static_cast<double>(n);
  r.reachable_share = static_cast<double>(t.reachable) / static_cast<double>(n);
  r.link_clearance_deg = t.reachable > 0 ? t.clearance_deg : 0.0;
  return r;
}

WorkspacePart workspace_gci_part(const Model& model, Data& data,
                                 const std::vector<Eigen::Matrix3d>& orientations,
                                 const EvalOptions& opts, std::size_t first, std::size_t last,
                                 std::span<const std::uint32_t> order) {
  check_range(first, last, orientations.size());
  WorkspacePart p;
  p.first = first;
  p.inv_kappa.reserve(last - first);
  const RangeTally t = workspace_range(
      model, data, orientations, opts, order, first, last,
      [](void* ctx, const double* v, std::size_t len) {
        auto& out = *static_cast<std::vector<double>*>(ctx);
        out.insert(out.end(), v, v + len);
      },
      &p.inv_kappa);
  p.reachable = t.reachable;
  p.link_clearance_deg = t.clearance_deg;
  return p;
}

void WorkspaceSum::add(const WorkspacePart& p) {
  if (p.first != next_ || p.first + p.inv_kappa.size() > n_)
    throw std::invalid_argument("WorkspaceSum::add: the part at " + std::to_string(p.first) +
                                " is not the next one (" + std::to_string(next_) + ")");
  for (double v : p.inv_kappa) sum_ += v;  // in the orientations' order, as workspace_gci
  next_ += p.inv_kappa.size();
  reachable_ += p.reachable;
  clearance_deg_ = std::min(clearance_deg_, p.link_clearance_deg);
}

WorkspaceResult WorkspaceSum::result() const {
  if (next_ != n_)
    throw std::logic_error("WorkspaceSum::result: " + std::to_string(next_) + " of " +
                           std::to_string(n_) + " orientations added");
  WorkspaceResult r;
  r.samples = n_;
  if (n_ == 0) return r;
  r.gci = sum_ / static_cast<double>(n_);
  r.reachable_share = static_cast<double>(reachable_) / static_cast<double>(n_);
  r.link_clearance_deg = reachable_ > 0 ? clearance_deg_ : 0.0;
  return r;
}

}  // namespace spm
