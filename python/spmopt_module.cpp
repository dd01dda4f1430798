// The Python module's native part (`spmopt._spmopt`, python/spmopt/__init__.py wraps it): the
// same core, optim and studies code as the `spmopt` command, configs as JSON text. Long work
// runs without the GIL; time series come back as numpy views of the evaluation's own buffers.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "spm/model.hpp"
#include "spm/optim/design_space.hpp"
#include "spm/optim/parallel.hpp"
#include "spm/optim/problem.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"
#include "spm/studies/store_codec.hpp"
#include "spm/studies/study_json.hpp"

namespace py = pybind11;
using json = nlohmann::json;

namespace {

/// A config from its JSON text: ConfigError (every problem, each naming its key's JSON path)
/// becomes ValueError.
spm::studies::StudyConfig config_of(const std::string& text, const std::string& base_dir) {
  try {
    return spm::studies::parse_config_text(text, "<python>", base_dir);
  } catch (const spm::studies::ConfigError& e) {
    std::string msg = "invalid config (" + std::to_string(e.issues().size()) + " problem" +
                      (e.issues().size() == 1 ? "" : "s") + "):";
    for (const auto& i : e.issues()) msg += "\n  " + i.str();
    throw py::value_error(msg);
  }
}

/// The resolved config (every default filled in) of `text`, or ValueError.
std::string check_config(const std::string& text, const std::string& base_dir) {
  return config_of(text, base_dir).resolved.dump();
}

/// The time series of one evaluation, owned by the arrays that view it.
struct Series {
  spm::TimeSeries s;
};

py::array_t<double> view(const std::shared_ptr<Series>& owner, const double* data, std::size_t n,
                         std::size_t stride_doubles) {
  // The capsule keeps the series alive as long as any array views it.
  auto* keep = new std::shared_ptr<Series>(owner);
  py::capsule base(keep, [](void* p) { delete static_cast<std::shared_ptr<Series>*>(p); });
  return py::array_t<double>({static_cast<py::ssize_t>(n)},
                             {static_cast<py::ssize_t>(stride_doubles * sizeof(double))}, data,
                             base);
}

/// The columns of timeseries.csv (the feasible samples), each a view of the series.
py::dict series_columns(const std::shared_ptr<Series>& owner) {
  const spm::TimeSeries& s = owner->s;
  const std::size_t n = s.t.size();
  py::dict d;
  d["t_s"] = view(owner, s.t.data(), n, 1);
  auto three = [&](const std::vector<Eigen::Vector3d>& v, const char* const names[3]) {
    for (int i = 0; i < 3; ++i) d[names[i]] = view(owner, n ? v.data()->data() + i : nullptr, n, 3);
  };
  static const char* const x[3] = {"psi_rad", "phi_rad", "delta_rad"};
  static const char* const th[3] = {"theta1_rad", "theta2_rad", "theta3_rad"};
  static const char* const thd[3] = {"thetadot1_rad_per_s", "thetadot2_rad_per_s",
                                     "thetadot3_rad_per_s"};
  static const char* const tau[3] = {"tau1_Nm", "tau2_Nm", "tau3_Nm"};
  static const char* const acc[3] = {"tau_acc1_Nm", "tau_acc2_Nm", "tau_acc3_Nm"};
  static const char* const vel[3] = {"tau_vel1_Nm", "tau_vel2_Nm", "tau_vel3_Nm"};
  static const char* const grav[3] = {"tau_grav1_Nm", "tau_grav2_Nm", "tau_grav3_Nm"};
  three(s.x, x);
  three(s.theta, th);
  three(s.thetadot, thd);
  three(s.tau, tau);
  three(s.tau_acc, acc);
  three(s.tau_vel, vel);
  three(s.tau_grav, grav);
  d["cond_J"] = view(owner, s.cond.data(), n, 1);
  d["link_clearance_deg"] = view(owner, s.link_clearance_deg.data(), n, 1);
  return d;
}

/// The evaluation's outcome as JSON text: feasibility (reason, time, leg, message), metrics.
std::string outcome_json(const spm::optim::PointEval& p) {
  json j;
  j["feasible"] = p.design_feasible;
  j["infeasible"] =
      p.design_feasible ? json(nullptr) : spm::studies::infeasible_json(p.infeasibility);
  j["fault"] = p.fault;
  j["metrics"] = spm::studies::metrics_json(p.metrics, p.workspace);
  j["seconds"] = p.seconds;
  return j.dump();
}

/// evaluate(): the config's design on its trajectory (and workspace), without the GIL.
py::tuple evaluate(const std::string& text, const std::string& base_dir, bool timeseries) {
  const spm::studies::StudyConfig cfg = config_of(text, base_dir);
  auto series = std::make_shared<Series>();
  spm::optim::PointEval p;
  {
    py::gil_scoped_release nogil;
    const spm::optim::ProblemSpec spec = spm::studies::problem_base(cfg, {}, {}, 0);
    p = spm::optim::model_point(spec, {}, timeseries ? &series->s : nullptr);
  }
  return py::make_tuple(outcome_json(p),
                        timeseries ? py::object(series_columns(series)) : py::object(py::none()));
}

/// evaluate_many(): the config's design with `keys` set to each row of `values`, in parallel on
/// `threads` (0: all cores) without the GIL; the store's columns of each evaluation (the
/// model's part, as study.sqlite records it) and each one's fault text.
py::tuple evaluate_many(const std::string& text, const std::string& base_dir,
                        const std::vector<std::string>& keys,
                        py::array_t<double, py::array::c_style | py::array::forcecast> values,
                        int threads) {
  const spm::studies::StudyConfig cfg = config_of(text, base_dir);
  if (values.ndim() != 2 || static_cast<std::size_t>(values.shape(1)) != keys.size())
    throw py::value_error("evaluate_many: the designs must be an array of shape (n, " +
                          std::to_string(keys.size()) + ") for the keys given");
  const auto& known = spm::optim::numeric_design_keys();
  for (const auto& k : keys)
    if (std::find(known.begin(), known.end(), k) == known.end())
      throw py::value_error("evaluate_many: \"" + k + "\" is not a numeric design key (" +
                            spm::studies::did_you_mean(k, known) + ")");
  const std::size_t n = static_cast<std::size_t>(values.shape(0)), m = keys.size();
  const std::vector<std::string>& columns = spm::studies::codec::model_columns();
  const json doc = json::parse(text);
  py::array_t<double> out({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(columns.size())});
  std::vector<std::string> faults(n);
  {
    const double* in = values.data();
    double* o = out.mutable_data();
    py::gil_scoped_release nogil;
    spm::optim::ProblemSpec spec = spm::studies::problem_base(cfg, {}, {}, 0);
    for (const auto& k : keys) spec.variables.push_back({k, -1e300, 1e300});
    spm::par::in_arena(threads, [&] {
      spm::par::for_each(n, [&](std::size_t i) {
        const std::vector<double> x(in + i * m, in + (i + 1) * m);
        spm::DesignParams d = spec.base;
        for (std::size_t j = 0; j < m; ++j) spm::optim::set_design_key(d, keys[j], x[j]);
        spm::optim::PointEval p;
        if (!spm::validate(d).empty()) {
          // Not a design (a value out of its range): the config's own message, by its key.
          json row = doc;
          row["design"] = spm::studies::design_to_json(d);
          p.fault = "invalid_design";
          try {
            (void)spm::studies::parse_config(row, "<python>", base_dir);
          } catch (const spm::studies::ConfigError& e) {
            for (const auto& issue : e.issues()) p.fault += ": " + issue.str();
          }
        } else {
          p = spm::optim::model_point(spec, x);
        }
        const std::vector<double> row = spm::studies::codec::encode(p);
        std::copy(row.begin(), row.end(), o + i * columns.size());
        faults[i] = p.fault;
      });
    });
  }
  return py::make_tuple(columns, out, faults, spm::studies::codec::reason_names());
}

/// run(): the study of the config at `path` into `out_dir`, as `spmopt run` does; returns
/// (exit code, terminal text). mode: "fresh", "force" or "resume".
py::tuple run(const std::string& path, const std::string& out_dir, const std::string& mode,
              int threads, bool quiet) {
  spm::studies::StudyConfig cfg;
  try {
    cfg = spm::studies::load_config(path);
  } catch (const spm::studies::ConfigError& e) {
    std::string msg = "invalid config " + path + ":";
    for (const auto& i : e.issues()) msg += "\n  " + i.str();
    throw py::value_error(msg);
  }
  spm::studies::RunOptions opts;
  opts.out_dir = out_dir;
  opts.threads = threads;
  opts.quiet = quiet;
  opts.mode = mode == "resume"  ? spm::studies::OutputMode::Resume
              : mode == "force" ? spm::studies::OutputMode::Force
                                : spm::studies::OutputMode::Fresh;
  std::ostringstream log;
  int rc = 0;
  {
    py::gil_scoped_release nogil;
    spm::studies::check_study_inputs(cfg, opts.out_dir);
    spm::studies::prepare_output_dir(opts.out_dir);
    spm::studies::FolderLock lock(opts.out_dir);
    spm::studies::check_output_folder(opts.out_dir, opts.mode);
    rc = spm::studies::run_study(cfg, opts, log);
  }
  return py::make_tuple(rc, log.str());
}

}  // namespace

PYBIND11_MODULE(_spmopt, m) {
  m.doc() = "spmopt's native part: use the spmopt package (python/spmopt/__init__.py).";
  m.attr("version") = SPM_VERSION;
  m.def("check_config", &check_config, py::arg("text"), py::arg("base_dir"));
  m.def("evaluate", &evaluate, py::arg("text"), py::arg("base_dir"), py::arg("timeseries"));
  m.def("evaluate_many", &evaluate_many, py::arg("text"), py::arg("base_dir"), py::arg("keys"),
        py::arg("values"), py::arg("threads"));
  m.def("run", &run, py::arg("path"), py::arg("out_dir"), py::arg("mode"), py::arg("threads"),
        py::arg("quiet"));
  m.def("design_keys", [] { return spm::optim::numeric_design_keys(); });
}
