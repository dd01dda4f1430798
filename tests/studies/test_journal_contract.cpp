// The journal's contract (optim/journal.hpp), run against both implementations: the in-memory
// journal the optimizer tests use and the study's SQLite store. What one does the other must
// do, or the optimizer tests would test a journal no user has.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "../optim/memory_journal.hpp"
#include "cli_util.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/store.hpp"

namespace spm::test {
namespace {

optim::PointEval point(double x0, double rms) {
  optim::PointEval p;
  p.x = {x0, 80.0};
  p.design_feasible = true;
  p.metrics.samples = 7;
  p.metrics.rms_torque_Nm = rms;
  p.metrics.peak_thetadot_rad_per_s = 2 * rms;
  p.seconds = 0.5;
  return p;
}

/// Makes a journal and, for the store, reopens it as a resume would.
struct MemoryFactory {
  std::shared_ptr<optim::test::MemoryJournal> j = std::make_shared<optim::test::MemoryJournal>();
  optim::Journal& open() { return *j; }
  optim::Journal& reopen() { return *j; }
};

/// The study store, with its evaluations cached in memory or (a sweep's store) not.
template <bool Cache>
struct StoreFactoryT {
  fs::path dir = temp_dir();
  studies::StudyConfig cfg =
      studies::load_config(std::string(SPM_CONFIGS_DIR) + "/optimize_rms_torque.json");
  std::vector<std::string> keys = {"alpha1_deg", "alpha2_deg"};
  std::unique_ptr<studies::StudyStore> s;
  optim::Journal& open() {
    s = std::make_unique<studies::StudyStore>(dir.string(), cfg, keys, false, Cache);
    return *s;
  }
  optim::Journal& reopen() {
    s->close_run("interrupted by SIGTERM");
    s.reset();
    s = std::make_unique<studies::StudyStore>(dir.string(), cfg, keys, true, Cache);
    return *s;
  }
  ~StoreFactoryT() {
    s.reset();
    fs::remove_all(dir);
  }
};

using StoreFactory = StoreFactoryT<true>;
using UncachedStoreFactory = StoreFactoryT<false>;

template <class F>
class JournalContract : public ::testing::Test {
 protected:
  F f;
};
using Factories = ::testing::Types<MemoryFactory, StoreFactory, UncachedStoreFactory>;
TYPED_TEST_SUITE(JournalContract, Factories);

TYPED_TEST(JournalContract, RecordedEvaluationsAreFoundByExactDesignAndListedInOrder) {
  optim::Journal& j = this->f.open();
  EXPECT_FALSE(j.stop_requested());
  optim::PointEval out;
  EXPECT_FALSE(j.find({90.0, 80.0}, out));
  for (std::size_t k = 0; k < 4; ++k) {
    const double d = static_cast<double>(k);
    j.record("start 0", k, point(90.0 + d, 0.1 * d));
  }
  ASSERT_TRUE(j.find({92.0, 80.0}, out));
  EXPECT_EQ(out.metrics.rms_torque_Nm, 0.1 * 2);
  EXPECT_EQ(out.metrics.peak_thetadot_rad_per_s, 0.2 * 2);
  EXPECT_EQ(out.metrics.samples, 7u);
  EXPECT_FALSE(j.find({92.0 + 1e-13, 80.0}, out));  // exact, bitwise
  const auto rows = j.evaluations("start 0");
  ASSERT_EQ(rows.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(rows[k].x[0], 90.0 + static_cast<double>(k));
  EXPECT_TRUE(j.evaluations("start 1").empty());
  // And after a reopen (a resume): the same.
  optim::Journal& again = this->f.reopen();
  ASSERT_TRUE(again.find({93.0, 80.0}, out));
  EXPECT_EQ(out.metrics.rms_torque_Nm, 0.1 * 3);
  EXPECT_EQ(again.evaluations("start 0").size(), 4u);
}

TYPED_TEST(JournalContract, AFinishedTaskKeepsItsRecordAndOnlyItsOwnEvaluations) {
  optim::Journal& j = this->f.open();
  EXPECT_FALSE(j.finished("start 0").has_value());
  // An earlier, interrupted run of the task recorded 5; the run that finishes it asked 3.
  for (std::size_t k = 0; k < 5; ++k) {
    const double d = static_cast<double>(k);
    j.record("start 0", k, point(90.0 + d, 1.0 + d));
  }
  optim::TaskRecord r;
  r.evaluations = 3;
  r.status = "XTOL_REACHED";
  r.success = true;
  r.f = 0.25;
  r.x_end = {91.0, 80.0};
  j.finish("start 0", r);
  // In this run, then after a reopen (a resume; the store's first object is gone by then).
  auto check = [&](optim::Journal& k) {
    const auto rec = k.finished("start 0");
    ASSERT_TRUE(rec.has_value());
    EXPECT_EQ(rec->status, "XTOL_REACHED");
    EXPECT_TRUE(rec->success);
    EXPECT_EQ(rec->f, 0.25);
    EXPECT_EQ(rec->x_end, r.x_end);
    ASSERT_EQ(k.evaluations("start 0").size(), 3u);
    EXPECT_FALSE(k.finished("start 1").has_value());
  };
  check(j);
  check(this->f.reopen());
}

TYPED_TEST(JournalContract, ARecordReplacesTheSameTaskAndSequenceNumber) {
  optim::Journal& j = this->f.open();
  j.record("start 0", 0, point(90.0, 1.0));
  j.record("start 0", 0, point(95.0, 2.0));  // a rerun asked another point first
  const auto rows = this->f.reopen().evaluations("start 0");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].x[0], 95.0);
}

TYPED_TEST(JournalContract, KeptSolverStepsAreReplayedToTheNextRun) {
  optim::Journal& j = this->f.open();
  const double z[2] = {0.25, 0.5};
  std::vector<double> out;
  EXPECT_FALSE(j.replay("start 0", "values", z, 2, out));
  j.keep("start 0", "values", z, 2, {1.0, 2.0, 3.0});
  optim::Journal& again = this->f.reopen();
  ASSERT_TRUE(again.replay("start 0", "values", z, 2, out));
  EXPECT_EQ(out, (std::vector<double>{1.0, 2.0, 3.0}));
  EXPECT_FALSE(again.replay("start 0", "gradient", z, 2, out));
  const double other[2] = {0.25, 0.5000000000000001};
  EXPECT_FALSE(again.replay("start 0", "values", other, 2, out));
}

}  // namespace
}  // namespace spm::test
