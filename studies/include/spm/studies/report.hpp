// The self-contained HTML report of each study kind (report_<kind>.cpp), and what every report
// says of the study store (report.cpp). The CSV files are csv_writers.hpp's.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "spm/optim/multistart.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/csv_writers.hpp"
#include "spm/studies/evaluate_study.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"
#include "spm/studies/sweep_study.hpp"

namespace spm::studies {

/// The payload as the mechanism drawing shows it: the twelve edges, in the base frame at platform
/// orientation Rp, of the uniform box with the payload's mass and its inertia about its centre
/// (SPEC.md section 8). Along each principal axis e_k of the inertia (platform frame) a side of
/// length sqrt(6 (I_i + I_j - I_k) / m), so that m (s_i^2 + s_j^2) / 12 = I_k. None without a
/// payload mass or for a point mass (zero inertia).
std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> payload_box_edges(
    const DesignParams& p, const Eigen::Matrix3d& Rp);

/// What a report says of the study store: whether the outputs are partial (and why), the faults
/// and infeasible evaluations by reason, and the run (a resume, what it reused).
struct StoreView {
  std::string partial;  ///< non-empty: the study was stopped; the outputs cover what finished
  FaultSummary faults;
  std::string path;
  int run = 1;
  bool resumed = false;
  std::size_t reused = 0, replayed = 0, stored_at_open = 0, tasks_at_open = 0;
  std::vector<std::string> simd_isas;  ///< StudyStore::simd_isas
};
/// When the store's evaluations come from more than one vectorized kernel: what that means (in
/// the report, summary.json's store.simd_warning and the log); else "".
std::string simd_mix_warning(const StoreView& sv);
StoreView store_view(StudyStore& store, const std::string& partial);
/// report.html of an evaluate study (plots by gnuplot; without gnuplot, a note instead).
std::string evaluate_report(const StudyConfig& cfg, const Model& model, const EvaluateResult& r);
/// report.html of a sweep study.
std::string sweep_report(const StudyConfig& cfg, const SweepResult& r, const SweepSummary& sum,
                         const StoreView& sv);
/// The partial-outputs banner (empty when complete).
std::string partial_banner(const StoreView& sv);
/// The "Faults and infeasible evaluations" and "Study store" sections.
std::string store_section(const StoreView& sv);
/// The same as JSON (for result.json, front.json, summary.json).
nlohmann::json store_json(const StoreView& sv);

/// report.html of a stopped sweep: the partial banner and the store sections only.
std::string sweep_partial_report(const StudyConfig& cfg, const StoreView& sv);

/// report.html of an optimize study: convergence of every start, the best design beside the
/// design block's (parameters, metrics, torques), the constraints and which are active.
std::string optimize_report(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                            const optim::OptimizeResult& r, const EvaluateResult& reference,
                            const EvaluateResult& best, const StoreView& sv);

/// `hv` as a share of `whole` (the merged front's or the reference front's hypervolume): every
/// share a Pareto study prints, writes or reports. None where `whole` is not positive (no
/// reference front, or nothing on the merged front).
inline std::optional<double> hv_share(double hv, double whole) {
  if (!(whole > 0)) return std::nullopt;
  return hv / whole;
}

/// What the Pareto report shows of one method (objectives in natural units).
struct ParetoMethodView {
  std::string name, error;
  std::size_t evaluations = 0, faults = 0, solver_runs = 0, failed_runs = 0;
  double hypervolume = 0, ratio = 0, spacing = 0, seconds = 0;
  double reference_share = -1;  ///< of study.reference_front's hypervolume (negative: none)
  std::string warning;          ///< why its front is not to be trusted; its share is then not shown
  std::vector<std::vector<double>> front;
  double largest_gap = NAN;   ///< of its front, normalized objectives (NaN: fewer than 2 points)
  std::size_t holes = 0;      ///< merged-front points its front misses
  double holes_distance = 0;  ///< the farthest of them from its front (normalized)
  std::vector<std::pair<double, double>> holes_range;  ///< their (min, max) per objective
};
/// study.compare_without: the same methods run again with the listed constraints dropped, and
/// what the constraints cost, all in natural units against one reference point.
struct ParetoComparisonView {
  std::vector<std::string> dropped;         ///< each dropped bound, e.g. "link_clearance_deg >= 10"
  std::vector<std::vector<double>> points;  ///< the front without them, sorted
  std::vector<bool> meets;                  ///< each of its points meets the dropped bounds
  std::vector<double> reference;            ///< shared by both fronts
  std::string reference_source;
  double hv_with = 0, hv_without = 0;
  std::size_t evaluations = 0;
  double seconds = 0;
  /// Two objectives: at each level of the second objective (five, evenly over the constrained
  /// front's range) the best first objective either front reaches there (NaN: none).
  struct Level {
    double level = 0, with = 0, without = 0;
  };
  std::vector<Level> levels;
  std::vector<double> best_with, best_without;  ///< each objective's best on either front
  std::vector<std::string> warnings;            ///< the second run's methods' warnings
};

/// The merged front (natural units), sorted; the design block's point, the designs that
/// dominate it, the knee (index or -1), the reference point.
struct ParetoFrontView {
  std::vector<std::vector<double>> points, x;
  std::vector<std::string> method;
  std::vector<double> clearance_deg;  ///< each front point's link_clearance_deg
  std::vector<double> baseline, reference;
  std::vector<std::size_t> dominating;
  long knee = -1;
  double hv_merged = 0;
  double hv_reference = 0;  ///< study.reference_front's (0: none)
  std::string reference_source, reference_front_file;
  std::size_t reference_front_points = 0;
  std::string reference_warning;  ///< why the reference front is not used, or empty
  double largest_gap = NAN;       ///< the merged front's, normalized (NaN: none)
  std::string gap_normalization;  ///< "reference_front" or "merged_front" (empty: none)
  double hole_threshold = 0;      ///< the normalized distance beyond which a point is a hole
  std::optional<ParetoComparisonView> comparison;
};
std::string pareto_report(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                          std::size_t methods,
                          const std::function<ParetoMethodView(std::size_t)>& method,
                          const ParetoFrontView& front, const StoreView& sv);

/// The "paper findings" verdicts, shared by the report and the terminal.
struct PaperFindings {
  bool smooth_and_regular = false;  ///< feasible, serial and parallel margins >= 0.1
  double max_rate_step = 0;         ///< largest |thetadot_k - thetadot_{k-1}|, rad/s
  double peak_rate = 0, peak_accel = 0;
  bool gravity_small = false;  ///< rms(grav) below rms(acc) and below rms(vel)
  double grav_over_acc = 0, grav_over_vel = 0;
  /// Time scaling t -> k t multiplies tau_acc and tau_vel by k^2 and leaves tau_grav: the
  /// gravity RMS falls below the acceleration (velocity) RMS for k above these.
  double speedup_acc = 0, speedup_vel = 0;
};
PaperFindings paper_findings(const EvaluateResult& r);

}  // namespace spm::studies
