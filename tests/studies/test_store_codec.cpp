// The store's row codec: an evaluation's model part survives the round trip exactly, blobs are
// read by their recorded column names (any order), and a store whose columns or schema this
// tool cannot read is refused with what it lacks, never misread.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "cli_util.hpp"
#include "spm/metric_table.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/store.hpp"
#include "spm/studies/store_codec.hpp"

namespace spm::test {
namespace {

const std::string kConfigs = SPM_CONFIGS_DIR;

/// Every value distinct, NaN and infinities among them, a workspace and an infeasible pose.
optim::PointEval sample_point() {
  optim::PointEval p;
  p.design_feasible = false;
  p.infeasibility = {Reason::BranchJump, 1.25, 2, Eigen::Vector3d(0.1, -0.2, 0.3)};
  p.metrics.samples = 17;
  p.metrics.split_samples = 11;
  double v = 1;
  WorkspaceResult scratch;  // the workspace rows' values are the workspace's below
  for (const MetricDef& d : metric_table())
    for (int i = 0; i < components(d); ++i, v += 1) metric_slot(d, p.metrics, scratch, i) = v;
  p.metrics.rms_tau_vel_Nm = std::numeric_limits<double>::quiet_NaN();
  p.metrics.max_cond = std::numeric_limits<double>::infinity();
  p.workspace = WorkspaceResult{0.375, 0.8125, 123};
  p.metrics.link_clearance_at = {2.5, 4, 1};
  return p;
}

void expect_same_model(const optim::PointEval& a, const optim::PointEval& b) {
  EXPECT_EQ(a.design_feasible, b.design_feasible);
  EXPECT_EQ(a.infeasibility.reason, b.infeasibility.reason);
  EXPECT_EQ(a.infeasibility.t, b.infeasibility.t);
  EXPECT_EQ(a.infeasibility.leg, b.infeasibility.leg);
  EXPECT_EQ(a.infeasibility.x, b.infeasibility.x);
  EXPECT_EQ(a.metrics.samples, b.metrics.samples);
  EXPECT_EQ(a.metrics.split_samples, b.metrics.split_samples);
  EXPECT_EQ(a.metrics.link_clearance_at.t_s, b.metrics.link_clearance_at.t_s);
  EXPECT_EQ(a.metrics.link_clearance_at.link_a, b.metrics.link_clearance_at.link_a);
  EXPECT_EQ(a.metrics.link_clearance_at.link_b, b.metrics.link_clearance_at.link_b);
  ASSERT_EQ(a.workspace.has_value(), b.workspace.has_value());
  if (a.workspace) {
    EXPECT_EQ(a.workspace->gci, b.workspace->gci);
    EXPECT_EQ(a.workspace->reachable_share, b.workspace->reachable_share);
    EXPECT_EQ(a.workspace->samples, b.workspace->samples);
  }
  const WorkspaceResult none{};  // not read: the workspace rows are skipped without one
  const WorkspaceResult& wa = a.workspace ? *a.workspace : none;
  const WorkspaceResult& wb = b.workspace ? *b.workspace : none;
  for (const MetricDef& d : metric_table())
    for (int i = 0; i < components(d); ++i) {
      if (d.needs_workspace && !a.workspace) continue;
      const double x = metric_slot(d, a.metrics, wa, i);
      const double y = metric_slot(d, b.metrics, wb, i);
      EXPECT_TRUE(x == y || (std::isnan(x) && std::isnan(y))) << d.name << " " << i;
    }
}

TEST(StoreCodec, TheModelPartRoundTripsExactly) {
  const optim::PointEval p = sample_point();
  const std::vector<double> b = studies::codec::encode(p);
  ASSERT_EQ(b.size(), studies::codec::model_columns().size());
  optim::PointEval q;
  ASSERT_TRUE(studies::codec::Layout().decode(b, q));
  expect_same_model(p, q);
  optim::PointEval without = p;
  without.workspace.reset();
  optim::PointEval r;
  ASSERT_TRUE(studies::codec::Layout().decode(studies::codec::encode(without), r));
  EXPECT_FALSE(r.workspace.has_value());
  // A blob of another size is damaged, not read.
  std::vector<double> cut = b;
  cut.pop_back();
  EXPECT_FALSE(studies::codec::Layout().decode(cut, q));
}

TEST(StoreCodec, BlobsAreReadByColumnNameAndReasonName) {
  // A store that wrote its columns and its reasons in another order (another version).
  const optim::PointEval p = sample_point();
  std::vector<double> b = studies::codec::encode(p);
  std::vector<std::string> cols = studies::codec::model_columns();
  std::reverse(b.begin(), b.end());
  std::reverse(cols.begin(), cols.end());
  std::vector<std::string> reasons = studies::codec::reason_names();
  std::reverse(reasons.begin(), reasons.end());
  const double code = static_cast<double>(static_cast<int>(p.infeasibility.reason));
  const double stored_code = static_cast<double>(reasons.size()) - 1 - code;
  for (double& v : b)
    if (&v == &b[b.size() - 2]) v = stored_code;  // column 1 (the reason), now second to last
  const studies::codec::Layout other(cols, reasons);
  EXPECT_TRUE(other.missing().empty());
  optim::PointEval q;
  ASSERT_TRUE(other.decode(b, q));
  expect_same_model(p, q);
  // A layout without a column this tool needs, or with a reason it does not know, reads nothing.
  cols.erase(std::find(cols.begin(), cols.end(), "peak_thetadot_rad_per_s"));
  reasons.push_back("some_future_reason");
  const studies::codec::Layout lacking(cols, reasons);
  EXPECT_EQ(studies::codec::join(lacking.missing()),
            "peak_thetadot_rad_per_s,reason some_future_reason");
  b.pop_back();
  EXPECT_FALSE(lacking.decode(b, q));
  EXPECT_EQ(studies::codec::split("a,b,,c"), (std::vector<std::string>{"a", "b", "", "c"}));
  EXPECT_TRUE(studies::codec::split("").empty());
}

/// The checksum docs/STORE.md gives a row of text cells: FNV-1a 64 over the table's name and a
/// NUL byte, then per cell the tag 3, its length (8 bytes, little-endian) and its bytes.
sqlite3_int64 text_row_checksum(const std::string& table, const std::vector<std::string>& cells) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  auto add = [&](unsigned char c) {
    h ^= c;
    h *= 0x100000001b3ull;
  };
  for (char c : table) add(static_cast<unsigned char>(c));
  add(0);
  for (const std::string& cell : cells) {
    add(3);
    for (int i = 0; i < 8; ++i) add(static_cast<unsigned char>(cell.size() >> (8 * i)));
    for (char c : cell) add(static_cast<unsigned char>(c));
  }
  return static_cast<sqlite3_int64>(h);
}

/// Runs `sql` on the store in `dir`.
void exec_sql(const fs::path& dir, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "study.sqlite").c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sql;
  sqlite3_close(db);
}

/// Sets meta `key` of the store in `dir` to `value` (as another tool version would have left
/// it), with the row's checksum: the store is intact, only of another kind.
void set_meta(const fs::path& dir, const std::string& key, const std::string& value) {
  exec_sql(dir, "UPDATE meta SET value = '" + value +
                    "', checksum = " + std::to_string(text_row_checksum("meta", {key, value})) +
                    " WHERE key = '" + key + "'");
}

std::string refusal(const fs::path& d, const studies::StudyConfig& cfg,
                    const std::vector<std::string>& keys) {
  try {
    studies::StudyStore s(d.string(), cfg, keys, true);
  } catch (const studies::StoreRefused& e) {
    return e.what();
  }
  return "";
}

TEST(StoreCodec, AStoreThisToolCannotReadIsRefusedWithWhatItLacks) {
  const fs::path d = temp_dir();
  const studies::StudyConfig cfg = studies::load_config(kConfigs + "/optimize_rms_torque.json");
  const std::vector<std::string> keys = {"alpha1_deg"};
  {
    studies::StudyStore store(d.string(), cfg, keys, false);
    optim::PointEval p = sample_point();
    p.x = {90};
    store.record("start 0", 0, p);
    store.close_run("complete");
  }
  {
    // Read back by name: the same evaluation.
    studies::StudyStore again(d.string(), cfg, keys, true);
    optim::PointEval q;
    ASSERT_TRUE(again.find({90}, q));
    expect_same_model(sample_point(), q);
    again.close_run("complete");
  }
  std::vector<std::string> cols = studies::codec::model_columns();
  cols.erase(std::find(cols.begin(), cols.end(), "rms_tau_grav_Nm"));
  set_meta(d, "model_columns", studies::codec::join(cols));
  const std::string lack = refusal(d, cfg, keys);
  EXPECT_NE(lack.find("lack rms_tau_grav_Nm"), std::string::npos) << lack;
  EXPECT_NE(lack.find("--force"), std::string::npos) << lack;
  // A store of schema version 1 (metrics by position) is refused, not misread.
  set_meta(d, "model_columns", studies::codec::join(studies::codec::model_columns()));
  set_meta(d, "schema_version", "1");
  const std::string old = refusal(d, cfg, keys);
  EXPECT_NE(old.find("schema version 1"), std::string::npos) << old;
  // A store of schema version 2 (rows without checksums) is refused as such, not as damaged.
  exec_sql(d, "ALTER TABLE meta DROP COLUMN checksum");
  exec_sql(d, "UPDATE meta SET value = '2' WHERE key = 'schema_version'");
  const std::string v2 = refusal(d, cfg, keys);
  EXPECT_NE(v2.find("has store schema version 2, this spmopt writes version 3; use --force"),
            std::string::npos)
      << v2;
  fs::remove_all(d);
}

}  // namespace
}  // namespace spm::test
