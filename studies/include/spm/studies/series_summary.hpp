// What an evaluate study keeps of a trajectory's samples, in memory bounded whatever the
// trajectory's length: a downsampled time series for the plots (extremes kept), the rate
// statistics of the paper's findings and the pose the mechanism is drawn at; and timeseries.csv
// streamed to its file as the samples come.
#pragma once

#include <array>
#include <cstddef>
#include <string>

#include "spm/evaluate.hpp"
#include "spm/studies/output.hpp"

namespace spm::studies {

/// A bounded time series for plots: every sample while the trajectory has at most kFullSamples;
/// beyond, its samples in at most kBuckets buckets of bucket_samples() consecutive samples, each
/// bucket two rows (the times of its first and of its last sample) that hold each column's least
/// and greatest value in the bucket, in the order they occur. A line through the rows passes
/// through every column's extremes: peaks are exact, their times within one bucket. A split
/// column takes its extremes over the bucket's samples where the split is defined (NaN and
/// split_defined 0 when there are none).
class SeriesSummary final : public SampleSink {
 public:
  static constexpr std::size_t kFullSamples = 20000;
  static constexpr std::size_t kBuckets = 4000;
  /// `total`: the samples the evaluation may give (the grid's size).
  explicit SeriesSummary(std::size_t total);
  void add(const PoseSample& s, const Data& data, bool split_defined,
           double clearance_deg) override;
  /// The summary, once every sample is added.
  const TimeSeries& series();
  bool downsampled() const { return bucket_ > 1; }
  std::size_t bucket_samples() const { return bucket_; }  ///< 1: every sample kept

 private:
  static constexpr int kCols = 30;
  static constexpr int kSplitFirst = 15, kSplitEnd = 24;  // tau_acc, tau_vel, tau_grav
  void close_bucket();
  void push_row(double t, const std::array<double, kCols>& v, bool split);
  TimeSeries series_;
  TimeSeriesSink full_;
  std::size_t bucket_ = 1, k_ = 0, in_bucket_ = 0;
  std::array<double, kCols> lo_{}, hi_{};
  std::array<std::size_t, kCols> klo_{}, khi_{};
  double t_first_ = 0, t_last_ = 0;
  bool any_split_ = false;
};

/// The peak joint rate and acceleration and the largest change of a rate between consecutive
/// samples (the paper's first finding), over every sample.
struct RateStats final : public SampleSink {
  double peak_rate = 0, peak_accel = 0, max_rate_step = 0;
  void add(const PoseSample& s, const Data& data, bool split_defined,
           double clearance_deg) override;

 private:
  Eigen::Vector3d prev_ = Eigen::Vector3d::Zero();
  bool first_ = true;
};

/// timeseries.csv streamed: its header, then each sample's row (timeseries_csv's bytes) as it
/// comes, into an AtomicFile that the study commits at its end.
class TimeseriesCsvSink final : public SampleSink {
 public:
  explicit TimeseriesCsvSink(AtomicFile& file);
  void add(const PoseSample& s, const Data& data, bool split_defined,
           double clearance_deg) override;

 private:
  AtomicFile& file_;
  std::string row_;
};

/// Several sinks fed the same samples, in order.
class SinkFan final : public SampleSink {
 public:
  void push(SampleSink* s) {
    if (s && n_ < static_cast<int>(sinks_.size())) sinks_[static_cast<std::size_t>(n_++)] = s;
  }
  void add(const PoseSample& s, const Data& data, bool split_defined,
           double clearance_deg) override {
    for (int i = 0; i < n_; ++i)
      sinks_[static_cast<std::size_t>(i)]->add(s, data, split_defined, clearance_deg);
  }

 private:
  std::array<SampleSink*, 8> sinks_{};
  int n_ = 0;
};

}  // namespace spm::studies
