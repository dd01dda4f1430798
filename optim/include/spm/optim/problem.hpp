// The design optimization problem: free design keys within bounds, one metric to minimize or
// maximize, bounds on others (docs/CONVENTIONS.md section 7 metrics), turned into an NlpProblem.
//
// Formulations. Derivative-free algorithms get the metrics themselves ("direct"). Gradient-based
// ones get an epigraph form for the max-type metrics, which are not smooth: minimizing
// peak_torque_Nm becomes  min t  s.t. (tau_ik / s)^2 <= t^2  for every sample k and joint i;
// max_cond <= B becomes  kappa_k / B <= 1  for every sample; serial_margin >= B becomes
// measure_ik / B >= 1  for every sample and leg; and so on. Smooth metrics stay as they are.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/metric_table.hpp"
#include "spm/model.hpp"
#include "spm/optim/journal.hpp"
#include "spm/optim/nlp.hpp"
#include "spm/optim/run_context.hpp"
#include "spm/trajectory.hpp"
#include "spm/workspace.hpp"

namespace spm {
struct TrajectoryGradient;
}

namespace spm::optim {

/// The metrics an objective or a bound can name: the scalar rows of the metric table
/// (spm/metric_table.hpp) that have a gradient, in the table's order.
const std::vector<const MetricDef*>& optimizable_metrics();
/// The optimizable metric named `name`, or null.
const MetricDef* find_optimizable(const std::string& name);

/// The scale of a bound B for relative violations: |B|, or 1 for B = 0.
inline double bound_scale(double b) { return b != 0 ? std::abs(b) : 1.0; }

struct Variable {
  std::string key;  ///< a numeric design key, config units
  double lo = 0, hi = 0;
};
struct Bound {
  std::string metric;
  std::optional<double> min, max;
};

/// sum_k coef[k] * metric(lin_metrics[k]) + constant (for multi-objective scalarizations).
struct LinearForm {
  std::vector<double> coef;
  double constant = 0;
  double operator()(const std::vector<double>& values) const {
    double v = constant;
    for (std::size_t k = 0; k < coef.size(); ++k) v += coef[k] * values[k];
    return v;
  }
};

struct ProblemSpec {
  DesignParams base;  ///< fixed values, and the start point of the free variables
  std::vector<Variable> variables;
  std::string objective = "rms_torque_Nm";
  bool maximize = false;
  std::vector<Bound> constraints;
  EvalOptions eval;
  std::shared_ptr<const std::vector<PoseSample>> samples;
  std::shared_ptr<const std::vector<Eigen::Matrix3d>> orientations;  ///< null: no workspace
  double constraint_tol = 1e-6;  ///< relative violation still counted as satisfied
  /// Scalarized multi-objective subproblems: the metrics the linear forms refer to; when
  /// `lin_objective` is set it is minimized instead of `objective`, and every `lin_constraints`
  /// form must be <= 0 (to constraint_tol, absolute: the forms are normalized).
  std::vector<std::string> lin_metrics;
  std::optional<LinearForm> lin_objective;
  std::vector<LinearForm> lin_constraints;
  /// Every problem, each with its field ("variables/alpha1_deg", "objective/metric",
  /// "constraints/2", "samples"): unknown keys or metrics, empty or inverted bounds, a start
  /// outside its bounds, too many free keys. optimize() refuses an invalid spec.
  std::vector<FieldIssue> validate() const;
  std::vector<double> start() const;  ///< the base design's values of the free variables
};

/// One evaluation of the model at x (config units).
struct PointEval {
  std::vector<double> x;
  bool design_feasible = false;  ///< follows the trajectory
  Infeasibility infeasibility;
  Metrics metrics;
  std::optional<WorkspaceResult> workspace;
  double objective = 0;             ///< the metric's value (NaN when not design_feasible)
  std::vector<double> constraints;  ///< each bound's metric value
  std::vector<double> lin_values;   ///< each lin_metrics metric's value
  std::vector<double> linear;       ///< each lin_constraints form's value
  double violation = 0;             ///< largest violation of a bound or linear form (0: all met)
  double bound_violation = 0;       ///< of the bounds alone (relative)
  bool feasible = false;            ///< design_feasible and violation <= constraint_tol
  /// Why the evaluation failed rather than was infeasible: "exception: ..." (the model threw),
  /// "non_finite_metric: ..." (a metric the problem needs is NaN or infinite); empty otherwise.
  std::string fault;
  double seconds = 0;  ///< wall time of the model evaluation
};

/// The reason an evaluation counts under in a report: its fault's kind ("exception",
/// "non_finite_metric"), its infeasibility reason ("no_ik_root", ...), or "" (a design
/// that follows the trajectory, whether or not it meets the bounds).
std::string failure_reason(const PointEval& p);

/// Evaluates the model at x. `series` receives the per-sample values when given; `ctx`'s test
/// hook, if any, is called first. Never throws for a design: a model that throws becomes a
/// fault.
PointEval evaluate_point(const ProblemSpec& spec, const std::vector<double>& x,
                         TimeSeries* series = nullptr, const RunContext* ctx = nullptr);
/// The model's part of evaluate_point (x, design_feasible, infeasibility, metrics, workspace,
/// fault, seconds). `ctx`: its test hook, if any, is called first.
PointEval model_point(const ProblemSpec& spec, const std::vector<double>& x,
                      TimeSeries* series = nullptr, const RunContext* ctx = nullptr);
/// The problem's part: objective, constraints, scalarization values, violation, feasible.
void finish_point(const ProblemSpec& spec, PointEval& p);
/// evaluate_point in a run: throws Interrupted once a stop is requested; takes the journal's
/// stored evaluation of x when there is one (then `series`, not stored, is left as it was and
/// *series_filled is false); records the result as evaluation `seq` of `task`.
PointEval evaluate_recorded(const ProblemSpec& spec, const RunContext& ctx,
                            const std::vector<double>& x, TimeSeries* series,
                            const std::string& task, std::size_t seq,
                            bool* series_filled = nullptr);

enum class Formulation { Direct, Epigraph };
const char* to_string(Formulation f);
/// The formulation `algorithm` gets for this problem, or an error message naming what it cannot
/// take.
std::optional<std::string> choose_formulation(const ProblemSpec& spec,
                                              const AlgorithmInfo& algorithm, Formulation& out);

/// The NLP over z in [0, 1]^n (z = (x - lo)/(hi - lo)), plus the epigraph variable t when the
/// objective is max-type. Objective scaled by its magnitude at the start point. Records every
/// evaluation in `history`. One instance per solve (not thread-safe).
class DesignProblem : public NlpProblem {
 public:
  /// `f_scale`: the objective's magnitude at a reference point (the same for every start);
  /// `lin_scales`: each lin metric's magnitude there (epigraph variables of scalarizations).
  DesignProblem(const ProblemSpec& spec, Formulation form, double f_scale,
                const std::vector<double>& lin_scales = {});
  /// Not copied: a copy would share the kept gradient workspace (tg_) with the original.
  DesignProblem(const DesignProblem&) = delete;
  DesignProblem& operator=(const DesignProblem&) = delete;
  int n() const override { return n_; }
  int m() const override { return static_cast<int>(rows_.size()); }
  void bounds(double* z_lo, double* z_hi) const override;
  void constraint_bounds(double* g_lo, double* g_hi) const override;
  bool eval(const double* z, double& f, double* g) override;
  bool gradient(const double* z, double* grad_f, double* jac_g) override;
  /// A row depends on the design variables (a scalarization row: if it weighs a smooth metric)
  /// and on its own epigraph variable(s), no other.
  bool depends(int r, int j) const override;
  /// Epigraph rows: one family per metric and joint or leg, in sample order.
  int row_family(int r, std::size_t& index) const override;

  /// z of x; the epigraph t (if any) from `at_x`, the evaluation at x.
  std::vector<double> z_of(const std::vector<double>& x, const PointEval& at_x) const;
  std::vector<double> x_of(const double* z) const;
  /// Evaluates x (recorded in history) and primes the cache, so that the solver's first call at
  /// z_of(x) costs no second evaluation. Returns the evaluation; `z` receives z_of(x).
  PointEval evaluate_start(const std::vector<double>& x, std::vector<double>& z);
  /// The objective as the solver sees it (minimized, scaled) for a point.
  double scaled_objective(const PointEval& p) const;

  bool capped() const override { return capped_; }

  std::vector<PointEval> history;
  std::function<void(const PointEval&)> on_eval;  ///< called after each model evaluation
  std::string task;  ///< the journal's name for this solve's evaluations
  RunContext run;    ///< where its evaluations and solver steps are recorded, its stop signal
  /// Hard cap on the model evaluations in `history` (the start point and any redrawn starts
  /// included): once reached, eval() at a new design returns false and capped() is true.
  std::size_t max_evaluations = static_cast<std::size_t>(-1);

 private:
  struct Row {
    /// Metric: a bound on a smooth metric; Linear: a scalarization's form; Sample: an
    /// epigraph row of a Max or Min metric at one sample (and joint or leg).
    enum Kind { Metric, Linear, Sample } kind;
    int bound = -1;  ///< Metric rows: which bound; min (-1) or max (+1) side in `side`
    int side = 0;
    std::size_t sample = 0;
    int leg = 0;
    double scale = 1;                         ///< bound value B (or s for epigraph rows)
    int tvar = -1;                            ///< an epigraph row: the index in z of its variable t
    SampleQuantity q = SampleQuantity::None;  ///< Sample rows: the quantity
    int family = -1;                          ///< Sample rows: metric and joint or leg
  };
  void build_rows();
  const ProblemSpec& spec_;
  Formulation form_;
  const MetricDef* obj_;
  bool epigraph_t_ = false;
  double f_scale_ = 1;
  bool lin_ = false;               ///< lin_objective mode
  std::vector<int> lin_tvar_;      ///< per lin metric: its epigraph variable in z, or -1
  std::vector<double> lin_scale_;  ///< per lin metric: t's scale (metric = scale * t)
  int n_ = 0;
  std::vector<Row> rows_;
  // Cache of the last evaluation.
  bool has_last_ = false;
  PointEval last_;
  TimeSeries series_;
  bool series_fresh_ = false;  ///< series_ is last_'s (not a stored evaluation's stale one)
  /// derivatives()'s per-sample duals, kept between calls (about 140 KB on the paper path: a new
  /// one per call cost a page fault per page). A shared_ptr for the incomplete type; never
  /// shared (no copies).
  std::shared_ptr<TrajectoryGradient> tg_;
  /// eval; `keep`: keep the result for a resume's replay (a journal, the epigraph form).
  bool values(const double* z, double& f, double* g, bool keep);
  bool rows(const double* z, double& f, double* g);
  bool derivatives(const double* z, double* grad_f, double* jac);
  /// Marks the last evaluation a fault (`why`, "non_finite_...: ..."), records it again in
  /// the journal and history, and throws NonFiniteError: the solve ends as failed.
  [[noreturn]] void fault_last(const std::string& why);
  /// What row r of g measures, for messages ("objective", "peak_torque_Nm at t = 0.5 s, joint 1").
  std::string row_name(std::size_t r) const;
  bool capped_ = false;
};

}  // namespace spm::optim
