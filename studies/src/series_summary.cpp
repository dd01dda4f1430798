#include "spm/studies/series_summary.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "spm/studies/csv_writers.hpp"

namespace spm::studies {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The columns of a TimeSeries row of one sample, in SeriesSummary's order.
template <class Array>
void pack(Array& v, const Eigen::Vector3d& x, const Eigen::Vector3d& theta,
          const Eigen::Vector3d& thetadot, const Eigen::Vector3d& thetaddot,
          const Eigen::Vector3d& tau, const Eigen::Vector3d& acc, const Eigen::Vector3d& vel,
          const Eigen::Vector3d& grav, const Eigen::Vector3d& serial, double cond, double parallel,
          double clearance) {
  std::size_t c = 0;
  for (const Eigen::Vector3d* p :
       {&x, &theta, &thetadot, &thetaddot, &tau, &acc, &vel, &grav, &serial})
    for (int i = 0; i < 3; ++i) v[c++] = (*p)[i];
  v[c++] = cond;
  v[c++] = parallel;
  v[c] = clearance;
}
}  // namespace

SeriesSummary::SeriesSummary(std::size_t total) : full_(series_) {
  if (total > kFullSamples) bucket_ = (total + kBuckets - 1) / kBuckets;
  series_.reserve(bucket_ > 1 ? 2 * kBuckets : total);
}

void SeriesSummary::add(const PoseSample& s, const Data& data, bool split_defined,
                        double clearance_deg) {
  if (bucket_ == 1) {
    full_.add(s, data, split_defined, clearance_deg);
    return;
  }
  std::array<double, kCols> v;
  const Eigen::Vector3d nan3 = Eigen::Vector3d::Constant(kNaN);
  pack(v, s.x, data.theta, data.thetadot, data.thetaddot, data.tau,
       split_defined ? data.tau_acc : nan3, split_defined ? data.tau_vel : nan3,
       split_defined ? data.tau_grav : nan3, data.serial_measure, data.cond, data.parallel_measure,
       clearance_deg);
  if (in_bucket_ == 0) {
    t_first_ = s.t;
    any_split_ = false;
    lo_.fill(std::numeric_limits<double>::infinity());
    hi_.fill(-std::numeric_limits<double>::infinity());
  }
  t_last_ = s.t;
  any_split_ = any_split_ || split_defined;
  for (std::size_t c = 0; c < kCols; ++c) {
    if (!(v[c] == v[c])) continue;  // NaN: an undefined split term
    if (v[c] < lo_[c]) {
      lo_[c] = v[c];
      klo_[c] = k_;
    }
    if (v[c] > hi_[c]) {
      hi_[c] = v[c];
      khi_[c] = k_;
    }
  }
  ++k_;
  if (++in_bucket_ == bucket_) close_bucket();
}

void SeriesSummary::push_row(double t, const std::array<double, kCols>& v, bool split) {
  series_.t.push_back(t);
  auto vec = [&](std::size_t c) { return Eigen::Vector3d(v[c], v[c + 1], v[c + 2]); };
  series_.x.push_back(vec(0));
  series_.theta.push_back(vec(3));
  series_.thetadot.push_back(vec(6));
  series_.thetaddot.push_back(vec(9));
  series_.tau.push_back(vec(12));
  series_.tau_acc.push_back(vec(15));
  series_.tau_vel.push_back(vec(18));
  series_.tau_grav.push_back(vec(21));
  series_.serial.push_back(vec(24));
  series_.cond.push_back(v[27]);
  series_.parallel.push_back(v[28]);
  series_.link_clearance_deg.push_back(v[29]);
  series_.split_defined.push_back(split ? 1 : 0);
}

void SeriesSummary::close_bucket() {
  if (in_bucket_ == 0) return;
  std::array<double, kCols> a, b;
  for (std::size_t c = 0; c < kCols; ++c) {
    const bool undefined = c >= kSplitFirst && c < kSplitEnd && !any_split_;
    if (undefined) {
      a[c] = b[c] = kNaN;
    } else if (klo_[c] <= khi_[c]) {
      a[c] = lo_[c];
      b[c] = hi_[c];
    } else {
      a[c] = hi_[c];
      b[c] = lo_[c];
    }
  }
  if (in_bucket_ == 1) {
    push_row(t_first_, a, any_split_);
  } else {
    push_row(t_first_, a, any_split_);
    push_row(t_last_, b, any_split_);
  }
  in_bucket_ = 0;
}

const TimeSeries& SeriesSummary::series() {
  close_bucket();
  return series_;
}

void RateStats::add(const PoseSample& /*s*/, const Data& data, bool /*split_defined*/,
                    double /*clearance_deg*/) {
  peak_rate = std::max(peak_rate, data.thetadot.cwiseAbs().maxCoeff());
  peak_accel = std::max(peak_accel, data.thetaddot.cwiseAbs().maxCoeff());
  if (!first_)
    max_rate_step = std::max(max_rate_step, (data.thetadot - prev_).cwiseAbs().maxCoeff());
  prev_ = data.thetadot;
  first_ = false;
}

TimeseriesCsvSink::TimeseriesCsvSink(AtomicFile& file) : file_(file) {
  file_.write(std::string(kTimeseriesHeader) + "\n");
  row_.reserve(1024);
}

void TimeseriesCsvSink::add(const PoseSample& s, const Data& data, bool split_defined,
                            double clearance_deg) {
  row_.clear();
  append_timeseries_row(row_, s.t, s.x, data.theta, data.thetadot, data.tau, data.tau_acc,
                        data.tau_vel, data.tau_grav, split_defined, data.cond, clearance_deg);
  file_.write(row_);
}

}  // namespace spm::studies
