#include "spm/studies/store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "spm/simd.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/signals.hpp"

namespace spm::studies {

using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

/// 3: every row of meta, evaluations, tasks and replay carries a checksum of its cells (column
/// checksum, RowHash). 2: the model blob's columns recorded by name (meta "model_columns",
/// "reasons"). 1: them by position. Other versions are refused.
constexpr int kSchemaVersion = 3;
constexpr std::size_t kFlushRows = 256;
constexpr auto kFlushEvery = std::chrono::milliseconds(250);
constexpr auto kReplayAfter = std::chrono::seconds(1);
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// What to do with a damaged store, for its messages.
constexpr const char* kDamagedAdvice =
    "; its results cannot be trusted: restore the folder from a backup, or use --force to start "
    "the study again";

/// `s` for a message: a damaged file's bytes (control characters, non-ASCII) as '?'.
std::string printable(std::string s) {
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  return s;
}

/// SQLite's message for db's last error; when SQLite found the file damaged, it says so.
std::string sqlite_error(sqlite3* db) {
  std::string m = printable(sqlite3_errmsg(db));
  const int code = sqlite3_errcode(db) & 0xff;
  if (code == SQLITE_CORRUPT || code == SQLITE_NOTADB)
    m += std::string(" (the store is damaged") + kDamagedAdvice + ")";
  return m;
}

/// A prepared statement, finalized on every path.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql, const std::string& path) : db_(db), path_(path) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw optim::JournalError(path + ": " + sqlite_error(db) +
                                " (in: " + std::string(sql).substr(0, 60) + ")");
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  operator sqlite3_stmt*() const { return s_; }
  void text(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.c_str(), -1, SQLITE_TRANSIENT);
  }
  /// Steps a statement that returns no rows; throws naming `what` unless it is done.
  void done(const char* what) {
    if (sqlite3_step(s_) != SQLITE_DONE)
      throw optim::JournalError(path_ + ": cannot " + what + ": " + sqlite_error(db_));
  }
  /// Steps a query: true for a row, false at its end; throws on an error.
  bool row() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw optim::JournalError(path_ + ": cannot read: " + sqlite_error(db_));
  }
  std::string column_text(int i) const {
    const unsigned char* t = sqlite3_column_text(s_, i);
    return t ? reinterpret_cast<const char*>(t) : "";
  }

 private:
  sqlite3* db_;
  const std::string& path_;
  sqlite3_stmt* s_ = nullptr;
};

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::uint64_t fnv1a(const std::string& s, std::uint64_t h = 0xcbf29ce484222325ull) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

/// A stored row's checksum (its checksum column): FNV-1a 64 over the table's name and then
/// each cell as a type tag and its bytes: integers and reals as 8 bytes little-endian (-0.0 as
/// 0.0, which SQLite stores as the integer 0), text and blobs after their length. One changed
/// byte always changes it (each FNV-1a step is a bijection of the state).
class RowHash {
 public:
  explicit RowHash(const char* table) { add(table, std::strlen(table) + 1); }
  void null() { tag(0); }
  void integer(std::int64_t v) {
    tag(1);
    word(static_cast<std::uint64_t>(v));
  }
  void real(double v) {
    if (v == 0) v = 0.0;
    std::uint64_t u = 0;
    std::memcpy(&u, &v, sizeof u);
    tag(2);
    word(u);
  }
  void text(const void* p, int n) {
    tag(3);
    word(static_cast<std::uint64_t>(n));
    add(p, static_cast<std::size_t>(n));
  }
  void blob(const void* p, int n) {
    tag(4);
    word(static_cast<std::uint64_t>(n));
    add(p, static_cast<std::size_t>(n));
  }
  /// The checksum as SQLite stores it (a signed 64-bit integer).
  sqlite3_int64 value() const { return static_cast<sqlite3_int64>(h_); }

 private:
  void tag(unsigned char t) { add(&t, 1); }
  void word(std::uint64_t u) {
    unsigned char b[8];
    for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(u >> (8 * i));
    add(b, 8);
  }
  void add(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= c[i];
      h_ *= 0x100000001b3ull;
    }
  }
  std::uint64_t h_ = 0xcbf29ce484222325ull;
};

/// spm_row_hash(table, cell, ...): the checksum of a row as it is written (RowHash).
void sql_row_hash(sqlite3_context* ctx, int argc, sqlite3_value** argv) {
  const unsigned char* t = argc > 0 ? sqlite3_value_text(argv[0]) : nullptr;
  RowHash h(t ? reinterpret_cast<const char*>(t) : "");
  for (int i = 1; i < argc; ++i) {
    sqlite3_value* v = argv[i];
    switch (sqlite3_value_type(v)) {
      case SQLITE_INTEGER:
        h.integer(sqlite3_value_int64(v));
        break;
      case SQLITE_FLOAT:
        h.real(sqlite3_value_double(v));
        break;
      case SQLITE_TEXT: {
        const unsigned char* s = sqlite3_value_text(v);
        h.text(s, sqlite3_value_bytes(v));
        break;
      }
      case SQLITE_BLOB: {
        const void* b = sqlite3_value_blob(v);
        h.blob(b, sqlite3_value_bytes(v));
        break;
      }
      default:
        h.null();
    }
  }
  sqlite3_result_int64(ctx, h.value());
}

/// Adds the cells [first, first + n) of a query's row to h.
void add_cells(RowHash& h, sqlite3_stmt* st, int first, int n) {
  for (int i = first; i < first + n; ++i) {
    switch (sqlite3_column_type(st, i)) {
      case SQLITE_INTEGER:
        h.integer(sqlite3_column_int64(st, i));
        break;
      case SQLITE_FLOAT:
        h.real(sqlite3_column_double(st, i));
        break;
      case SQLITE_TEXT: {
        const unsigned char* s = sqlite3_column_text(st, i);
        h.text(s, sqlite3_column_bytes(st, i));
        break;
      }
      case SQLITE_BLOB: {
        const void* b = sqlite3_column_blob(st, i);
        h.blob(b, sqlite3_column_bytes(st, i));
        break;
      }
      default:
        h.null();
    }
  }
}

/// Whether the cells [first, first + n) of a query's row match the checksum in the cell after
/// them (RowHash, as spm_row_hash wrote it).
bool intact(sqlite3_stmt* st, const char* table, int first, int n) {
  RowHash h(table);
  add_cells(h, st, first, n);
  return sqlite3_column_type(st, first + n) == SQLITE_INTEGER &&
         sqlite3_column_int64(st, first + n) == h.value();
}

/// A stored text for a message: printable, shortened, quoted.
std::string shown_text(sqlite3_stmt* st, int i) {
  const unsigned char* t = sqlite3_column_text(st, i);
  std::string s = t ? reinterpret_cast<const char*>(t) : "";
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return "\"" + printable(s) + "\"";
}

/// The finished tasks' columns, in the table's order (the checksum covers them).
constexpr const char* kTaskColumns =
    "name, failed, success, solver_status, solver, error, seed, evaluations, "
    "gradient_evaluations, seconds, record, finished_at, run";
constexpr int kTaskCount = 13;
constexpr const char* kReplayColumns = "task, what, z, data";
constexpr int kReplayCount = 4;

std::string bytes_of(const std::vector<double>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
}
std::vector<double> doubles_of(const void* p, int n) {
  std::vector<double> v(static_cast<std::size_t>(n) / sizeof(double));
  if (!v.empty()) std::memcpy(v.data(), p, v.size() * sizeof(double));
  return v;
}

json num_json(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double json_num(const json& j) { return j.is_number() ? j.get<double>() : kNaN; }
json vec_json(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(num_json(x));
  return a;
}
std::vector<double> json_vec(const json& a) {
  std::vector<double> v;
  for (const auto& x : a) v.push_back(json_num(x));
  return v;
}

std::string quoted(const std::string& id) { return "\"" + id + "\""; }

/// The resolved config as the store compares it: without what changes no result.
json comparable(const json& resolved) {
  json j = resolved;
  if (j.contains("study") && j["study"].is_object()) j["study"].erase("threads");
  return j;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

/// "value" of a JSON pointer in `doc` for a message, shortened.
std::string shown(const json& doc, const std::string& ptr) {
  try {
    std::string s = doc.at(json::json_pointer(ptr)).dump();
    return s.size() > 60 ? s.substr(0, 57) + "..." : s;
  } catch (const std::exception&) {
    return "(absent)";
  }
}

/// The replay table's key of a solver step: task, what, the point's bytes.
std::string replay_key(const std::string& task, const std::string& what, const void* z,
                       std::size_t bytes) {
  std::string key = task + '\n' + what + '\n';
  key.append(static_cast<const char*>(z), bytes);
  return key;
}

/// An evaluation from a row whose first columns are x, fault, model, seconds; false when its
/// model blob is damaged.
bool point_of_row(sqlite3_stmt* st, const codec::Layout& layout, optim::PointEval& p) {
  p.x = doubles_of(sqlite3_column_blob(st, 0), sqlite3_column_bytes(st, 0));
  const unsigned char* f = sqlite3_column_text(st, 1);
  p.fault = f ? reinterpret_cast<const char*>(f) : "";
  p.seconds = sqlite3_column_double(st, 3);
  return layout.decode(doubles_of(sqlite3_column_blob(st, 2), sqlite3_column_bytes(st, 2)), p);
}

}  // namespace

std::size_t stored_evaluations(const std::string& dir, const std::string& task) {
  const std::string path = (fs::path(dir) / kStoreFile).string();
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(path, ec))) return 0;
  sqlite3* db = nullptr;
  std::size_t n = 0;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOFOLLOW, nullptr) ==
      SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM evaluations WHERE task = ?", -1, &st,
                           nullptr) == SQLITE_OK) {
      sqlite3_bind_text(st, 1, task.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(st) == SQLITE_ROW)
        n = static_cast<std::size_t>(std::max<sqlite3_int64>(0, sqlite3_column_int64(st, 0)));
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return n;
}

std::string problem_hash(const StudyConfig& cfg) {
  const json& r = cfg.resolved;
  json p = json::object();
  for (const char* k : {"design", "gravity_m_per_s2", "trajectory", "evaluation", "workspace"})
    if (r.contains(k)) p[k] = r[k];
  if (p.contains("trajectory") && p["trajectory"].is_object()) p["trajectory"].erase("file");
  if (r.contains("study") && r["study"].is_object())
    for (const char* k : {"variables", "objectives", "constraints", "constraint_tol"})
      if (r["study"].contains(k)) p["study"][k] = r["study"][k];
  std::uint64_t h = fnv1a(p.dump());
  if (cfg.trajectory.kind != TrajectoryConfig::Kind::Harmonic)
    h = fnv1a(file_bytes(cfg.trajectory.csv_file), h);
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string config_hash(const StudyConfig& cfg) {
  std::uint64_t h = fnv1a(comparable(cfg.resolved).dump());
  if (cfg.trajectory.kind != TrajectoryConfig::Kind::Harmonic)  // a CSV file's contents
    h = fnv1a(file_bytes(cfg.trajectory.csv_file), h);
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {

/// The folders this process holds a FolderLock on (device, inode): --force deletes only there.
std::mutex g_locked_m;
std::set<std::pair<dev_t, ino_t>> g_locked;

std::pair<dev_t, ino_t> id_of(const struct stat& st) { return {st.st_dev, st.st_ino}; }

[[noreturn]] void refuse_busy(const std::string& dir) {
  throw StoreRefused("another spmopt is running a study in " + dir +
                     "; wait for it to end (or stop it), or use another --out");
}

/// Opens and flocks DIR/.spmopt.lock: a regular file, never through a symbolic link, and still
/// the file the path names once locked (else it was replaced meanwhile: tried again).
int lock_file(const std::string& dir) {
  const std::string path = (fs::path(dir) / ".spmopt.lock").string();
  for (int attempt = 0; attempt < 8; ++attempt) {
    const int fd =
        ::open(path.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK, 0644);
    if (fd < 0) {
      const int e = errno;
      if (e == ELOOP)
        throw StoreRefused(path + " is a symbolic link, which spmopt does not follow; remove it " +
                           "(spmopt makes its lock file again)");
      throw StoreRefused("cannot create " + path + ": " + std::strerror(e));
    }
    struct stat held {};
    if (::fstat(fd, &held) != 0 || !S_ISREG(held.st_mode)) {
      ::close(fd);
      throw StoreRefused(path + " is not a regular file; remove it (spmopt makes its lock file " +
                         "again)");
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      ::close(fd);
      if (e == EWOULDBLOCK) refuse_busy(dir);
      throw StoreRefused("cannot lock " + path + ": " + std::strerror(e));
    }
    struct stat named {};
    if (::lstat(path.c_str(), &named) == 0 && id_of(named) == id_of(held)) return fd;
    ::close(fd);  // deleted or replaced between open and flock: lock what the path names now
  }
  throw StoreRefused(path + " keeps being replaced while spmopt locks it; is another program " +
                     "deleting it?");
}

}  // namespace

FolderLock::FolderLock(const std::string& dir) {
  // The folder itself: the same inode for every run, whatever happens to the files in it.
  dir_fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd_ < 0)
    throw StoreRefused("cannot open output folder " + dir + ": " + std::strerror(errno));
  try {
    if (::flock(dir_fd_, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      if (e == EWOULDBLOCK) refuse_busy(dir);
      throw StoreRefused("cannot lock output folder " + dir + ": " + std::strerror(e));
    }
    // The lock file too: on NFS a folder's lock is local to one machine, a file's is not.
    file_fd_ = lock_file(dir);
    struct stat st {};
    if (::fstat(dir_fd_, &st) != 0)
      throw StoreRefused("cannot stat output folder " + dir + ": " + std::strerror(errno));
    id_ = id_of(st);
    std::lock_guard<std::mutex> l(g_locked_m);
    g_locked.insert(id_);
  } catch (...) {
    if (file_fd_ >= 0) ::close(file_fd_);
    ::close(dir_fd_);
    throw;
  }
}

FolderLock::~FolderLock() {
  {
    std::lock_guard<std::mutex> l(g_locked_m);
    g_locked.erase(id_);
  }
  if (file_fd_ >= 0) ::close(file_fd_);
  ::close(dir_fd_);
}

bool FolderLock::held(const std::string& dir) {
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) return false;
  std::lock_guard<std::mutex> l(g_locked_m);
  return g_locked.count(id_of(st)) > 0;
}

void check_output_folder(const std::string& dir, OutputMode mode) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  const fs::path d(dir);
  const bool store = fs::exists(d / kStoreFile, ec);
  std::vector<std::string> present;
  for (const char* f : kStudyOutputs)
    if (fs::exists(d / f, ec)) present.push_back(f);
  if (mode == OutputMode::Force) {
    // Only under this process's lock: a live run's store is never deleted.
    if (!FolderLock::held(dir))
      throw std::logic_error("check_output_folder(" + dir + ", Force) without its FolderLock");
    for (const char* f :
         {kStoreFile, "study.sqlite-wal", "study.sqlite-shm", "study.sqlite-journal"})
      fs::remove(d / f, ec);
    for (const auto& f : present) fs::remove(d / f, ec);
    return;
  }
  if (mode == OutputMode::Resume) {
    if (!store && !present.empty())
      throw StoreRefused("output folder " + dir + " holds a study's files (" + present.front() +
                         ", ...) but no " + kStoreFile +
                         " to resume from; use --force to replace them, or another --out");
    return;
  }
  if (store || !present.empty())
    throw StoreRefused("output folder " + dir + " already holds a study (" +
                       (store ? std::string(kStoreFile) : present.front()) +
                       "); use --resume to continue it, --force to replace it, or another --out");
}

StudyStore::StudyStore(const std::string& dir, const StudyConfig& cfg,
                       std::vector<std::string> keys, bool resume, bool cache)
    : path_((fs::path(dir) / kStoreFile).string()),
      hash_(config_hash(cfg)),
      keys_(std::move(keys)),
      cache_(cache) {
  std::error_code ec;
  const bool exists = fs::exists(path_, ec);
  if (exists && !resume)
    throw StoreRefused(path_ + " exists; use --resume to continue that study or --force");
  // SQLITE_OPEN_NOFOLLOW: a symbolic link at study.sqlite is refused, never written through.
  if (sqlite3_open_v2(path_.c_str(), &db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOFOLLOW,
                      nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite_error(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreRefused("cannot open " + path_ + ": " + msg);
  }
  sqlite3_busy_timeout(db_, 5000);
  try {
    if (sqlite3_create_function_v2(db_, "spm_row_hash", -1,
                                   SQLITE_UTF8 | SQLITE_DETERMINISTIC | SQLITE_DIRECTONLY, nullptr,
                                   sql_row_hash, nullptr, nullptr, nullptr) != SQLITE_OK)
      throw optim::JournalError(path_ + ": " + sqlite_error(db_));
    // A store to resume is checked whole before anything reads or writes it: SQLite's own
    // structure here, each row's checksum as it is read.
    if (exists) check_integrity();
    // WAL: a commit is durable against a crash of the process at any instant; NORMAL
    // synchronization suffices for that (only a power loss can lose the last commits).
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");
    // A store killed while it was being created holds no schema yet: it is created again.
    bool has_schema = false;
    {
      Stmt st(db_, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'meta'", path_);
      has_schema = st.row() && sqlite3_column_int(st, 0) > 0;
    }
    if (exists && has_schema) {
      check_config(cfg);
      prepare_columns();
      load();
      resumed_ = true;
    } else {
      create_schema(cfg);
      prepare_columns();
    }
    exec("BEGIN IMMEDIATE");
    {
      Stmt st(db_,
              "INSERT INTO runs(started_at, tool_version, resumed, outcome) "
              "VALUES(?, ?, ?, 'running')",
              path_);
      st.text(1, now_utc());
      st.text(2, SPM_VERSION);
      sqlite3_bind_int(st, 3, resumed_ ? 1 : 0);
      st.done("record this run");
      run_ = static_cast<int>(sqlite3_last_insert_rowid(db_));
    }
    exec(
        "UPDATE meta SET value = 'running', checksum = spm_row_hash('meta', key, 'running') "
        "WHERE key = 'status'");
    // This run's kernel among those of the runs that opened the store: evaluations of two
    // kernels agree to 1e-12 relative (README, "Vectorized evaluation"), not to the bit.
    if (simd_isas_ == std::vector<std::string>{"unrecorded"} && stored_at_open_ == 0)
      simd_isas_.clear();
    const std::string isa = to_string(resolve_simd_isa(cfg.eval.simd));
    if (std::find(simd_isas_.begin(), simd_isas_.end(), isa) == simd_isas_.end()) {
      simd_isas_.push_back(isa);
      Stmt st(db_,
              "INSERT OR REPLACE INTO meta(key, value, checksum) "
              "VALUES('simd_isas', ?1, spm_row_hash('meta', 'simd_isas', ?1))",
              path_);
      st.text(1, codec::join(simd_isas_));
      st.done("record the vectorized kernel");
    }
    exec("COMMIT");
  } catch (const optim::JournalError& e) {
    rollback_quietly();
    if (insert_) sqlite3_finalize(insert_);
    if (keep_) sqlite3_finalize(keep_);
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreRefused(e.what());
  } catch (...) {
    if (insert_) sqlite3_finalize(insert_);
    if (keep_) sqlite3_finalize(keep_);
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
  last_flush_ = std::chrono::steady_clock::now();
}

void StudyStore::prepare_columns() {
  // This tool's columns of an evaluation, in the order bind_and_insert binds them.
  std::vector<std::string> ours = {"config_hash", "task", "seq", "x"};
  ours.insert(ours.end(), keys_.begin(), keys_.end());
  for (const char* c : {"follows_trajectory", "feasible", "failure", "infeasible_reason",
                        "infeasible_t_s", "infeasible_leg", "fault", "objective"})
    ours.emplace_back(c);
  for (const MetricDef* mi : optim::optimizable_metrics()) ours.emplace_back(mi->name);
  for (const char* c : {"samples", "split_samples", "model", "seconds", "recorded_at"})
    ours.emplace_back(c);
  // The checksum covers the store's columns in its table's order (one this tool does not write,
  // a metric removed since the store was made, is NULL).
  std::string cols, values;
  std::vector<bool> found(ours.size(), false);
  eval_count_ = 0;
  {
    Stmt st(db_, "SELECT name FROM pragma_table_info('evaluations') ORDER BY cid", path_);
    while (st.row()) {
      const std::string name = st.column_text(0);
      if (name == "id" || name == "checksum") continue;
      const auto at = std::find(ours.begin(), ours.end(), name);
      const std::string v = at == ours.end() ? "NULL" : "?" + std::to_string(at - ours.begin() + 1);
      if (at != ours.end()) found[static_cast<std::size_t>(at - ours.begin())] = true;
      cols += (cols.empty() ? "" : ", ") + quoted(name);
      values += (values.empty() ? "" : ", ") + v;
      ++eval_count_;
    }
  }
  for (std::size_t k = 0; k < ours.size(); ++k)
    if (!found[k]) damaged("its table evaluations lacks the column " + ours[k]);
  eval_columns_ = cols;
  const std::string sql = "INSERT OR REPLACE INTO evaluations(" + cols + ", checksum) VALUES(" +
                          values + ", spm_row_hash('evaluations', " + values + "))";
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &insert_, nullptr) != SQLITE_OK ||
      sqlite3_prepare_v2(db_,
                         "INSERT OR REPLACE INTO replay(task, what, z, data, checksum) "
                         "VALUES(?1, ?2, ?3, ?4, spm_row_hash('replay', ?1, ?2, ?3, ?4))",
                         -1, &keep_, nullptr) != SQLITE_OK)
    throw optim::JournalError(path_ + ": " + sqlite_error(db_));
}

std::string StudyStore::schema_checksum() {
  RowHash h("sqlite_master");
  // Its own tables and index (others, a person's index for queries, are no part of it).
  Stmt st(db_,
          "SELECT type, name, tbl_name, sql FROM sqlite_master WHERE name IN ('meta', "
          "'evaluations', 'evaluations_by_x', 'tasks', 'replay', 'runs') ORDER BY name",
          path_);
  while (st.row()) add_cells(h, st, 0, 4);
  return std::to_string(h.value());
}

void StudyStore::damaged(const std::string& what) const {
  throw optim::JournalError(path_ + " is damaged: " + what + kDamagedAdvice);
}

void StudyStore::check_integrity() {
  // The header's magic, file format versions and schema format, which SQLite would meet with
  // "unsupported file format" or by opening the store read-only (an empty file is a store
  // never written).
  char head[100] = {};
  std::ifstream in(path_, std::ios::binary);
  in.read(head, sizeof head);
  const auto got = in.gcount();
  auto version = [&](int i) { return head[i] == 1 || head[i] == 2; };
  // The schema format number, bytes 44 to 47 big-endian: 1 to 4 (0 before the first table).
  const bool format =
      head[44] == 0 && head[45] == 0 && head[46] == 0 && static_cast<unsigned char>(head[47]) <= 4;
  if (got != 0 &&
      (got != static_cast<std::streamsize>(sizeof head) ||
       std::memcmp(head, "SQLite format 3", 16) != 0 || !version(18) || !version(19) || !format))
    damaged("its first 100 bytes are not the header of an SQLite database");
  std::vector<std::string> problems;
  {
    Stmt st(db_, "PRAGMA integrity_check(4)", path_);
    while (st.row()) problems.push_back(printable(st.column_text(0)));
  }
  if (problems.size() == 1 && problems[0] == "ok") return;
  damaged("SQLite's integrity check finds: " + codec::join(problems));
}

StudyStore::~StudyStore() {
  try {
    std::lock_guard<std::mutex> l(m_);
    write_buffers_locked();
    flush_locked();
  } catch (...) {
  }
  if (insert_) sqlite3_finalize(insert_);
  if (keep_) sqlite3_finalize(keep_);
  if (db_) sqlite3_close(db_);
}

void StudyStore::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    sqlite3_free(err);
    throw optim::JournalError(path_ + ": " + sqlite_error(db_) +
                              " (in: " + std::string(sql).substr(0, 60) + ")");
  }
}

void StudyStore::rollback_quietly() {
  if (db_ && !sqlite3_get_autocommit(db_)) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

void StudyStore::create_schema(const StudyConfig& cfg) {
  std::string ev =
      "CREATE TABLE evaluations(\n"
      "  id INTEGER PRIMARY KEY,\n"
      "  config_hash TEXT NOT NULL,\n"
      "  task TEXT NOT NULL,\n"
      "  seq INTEGER NOT NULL,\n"
      "  x BLOB NOT NULL,\n";
  for (const auto& k : keys_) ev += "  " + quoted(k) + " REAL,\n";
  ev +=
      "  follows_trajectory INTEGER NOT NULL,\n"
      "  feasible INTEGER NOT NULL,\n"
      "  failure TEXT NOT NULL,\n"
      "  infeasible_reason TEXT,\n"
      "  infeasible_t_s REAL,\n"
      "  infeasible_leg INTEGER,\n"
      "  fault TEXT,\n"
      "  objective REAL,\n";
  for (const MetricDef* mi : optim::optimizable_metrics())
    ev += "  " + quoted(std::string(mi->name)) + " REAL,\n";
  ev +=
      "  samples INTEGER,\n"
      "  split_samples INTEGER,\n"
      "  model BLOB NOT NULL,\n"
      "  seconds REAL,\n"
      "  recorded_at TEXT,\n"
      "  checksum INTEGER NOT NULL,\n"
      "  UNIQUE(task, seq))";
  exec("BEGIN IMMEDIATE");
  exec("CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL, checksum INTEGER NOT NULL)");
  exec(ev.c_str());
  exec("CREATE INDEX evaluations_by_x ON evaluations(config_hash, x)");
  exec(
      "CREATE TABLE tasks(name TEXT PRIMARY KEY, failed INTEGER NOT NULL, success INTEGER NOT "
      "NULL, solver_status TEXT, solver TEXT, error TEXT, seed TEXT, evaluations INTEGER, "
      "gradient_evaluations INTEGER, seconds REAL, record TEXT NOT NULL, finished_at TEXT, run "
      "INTEGER, checksum INTEGER NOT NULL)");
  exec(
      "CREATE TABLE replay(task TEXT NOT NULL, what TEXT NOT NULL, z BLOB NOT NULL, data BLOB NOT "
      "NULL, checksum INTEGER NOT NULL, PRIMARY KEY(task, what, z))");
  exec(
      "CREATE TABLE runs(run INTEGER PRIMARY KEY, started_at TEXT, ended_at TEXT, outcome TEXT, "
      "tool_version TEXT, resumed INTEGER, reused_evaluations INTEGER, replayed_steps INTEGER)");
  Stmt st(db_,
          "INSERT INTO meta(key, value, checksum) VALUES(?1, ?2, spm_row_hash('meta', ?1, ?2))",
          path_);
  auto put = [&](const std::string& k, const std::string& v) {
    st.text(1, k);
    st.text(2, v);
    st.done("write the store's meta data");
    sqlite3_reset(st);
  };
  std::string keys;
  for (const auto& k : keys_) keys += (keys.empty() ? "" : ",") + k;
  put("schema_version", std::to_string(kSchemaVersion));
  put("tool", std::string("spmopt ") + SPM_VERSION);
  put("config_hash", hash_);
  put("config", comparable(cfg.resolved).dump());
  put("config_file", fs::absolute(cfg.config_path).lexically_normal().string());
  put("study_name", cfg.name);
  put("variables", keys);
  put("model_columns", codec::join(codec::model_columns()));
  put("reasons", codec::join(codec::reason_names()));
  put("created_at", now_utc());
  put("status", "running");
  put("schema_checksum", schema_checksum());  // the tables' definitions, as created above
  exec("COMMIT");
}

void StudyStore::check_config(const StudyConfig& cfg) {
  std::map<std::string, std::string> meta;
  bool checked = false;  // the meta table has checksums (schema 3 on)
  {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, "SELECT name FROM pragma_table_info('meta')", -1, &st, nullptr) !=
        SQLITE_OK)
      throw StoreRefused(path_ + " is not a study store of spmopt, or it is damaged (" +
                         sqlite_error(db_) + "); use --force to replace it");
    while (sqlite3_step(st) == SQLITE_ROW) {
      const unsigned char* name = sqlite3_column_text(st, 0);
      checked =
          checked || (name && std::strcmp(reinterpret_cast<const char*>(name), "checksum") == 0);
    }
    sqlite3_finalize(st);
  }
  {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(
            db_, checked ? "SELECT key, value, checksum FROM meta" : "SELECT key, value FROM meta",
            -1, &st, nullptr) != SQLITE_OK)
      throw StoreRefused(path_ + " is not a study store of spmopt, or it is damaged (" +
                         sqlite_error(db_) + "); use --force to replace it");
    int rc = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      if (checked && !intact(st, "meta", 0, 2)) {
        const std::string key = shown_text(st, 0);
        sqlite3_finalize(st);
        damaged("table meta, row " + key + ": its contents do not match its checksum");
      }
      const unsigned char* k = sqlite3_column_text(st, 0);
      const unsigned char* v = sqlite3_column_text(st, 1);
      meta[k ? reinterpret_cast<const char*>(k) : ""] = v ? reinterpret_cast<const char*>(v) : "";
    }
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) throw optim::JournalError(path_ + ": cannot read: " + sqlite_error(db_));
  }
  const std::string version = std::to_string(kSchemaVersion);
  if (meta["schema_version"] == version && !checked)
    damaged("its table meta lacks its checksum column");
  if (meta["schema_version"] != version)
    throw StoreRefused(path_ + " has store schema version " + meta["schema_version"] +
                       ", this spmopt writes version " + version +
                       "; use --force to start the study again");
  for (const char* k :
       {"config_hash", "config", "model_columns", "reasons", "status", "schema_checksum"})
    if (!meta.count(k)) damaged(std::string("table meta lacks its row ") + k);
  if (meta["schema_checksum"] != schema_checksum())
    damaged("its tables' definitions (sqlite_master) do not match their checksum");
  // The vectorized kernels of the runs that opened it (a store of an older tool: not recorded).
  simd_isas_ = meta.count("simd_isas") ? codec::split(meta["simd_isas"])
                                       : std::vector<std::string>{"unrecorded"};
  // Blobs are read by their recorded column names; a store lacking a column this tool needs
  // (a metric added since) is refused rather than read with the value missing.
  layout_ = codec::Layout(codec::split(meta["model_columns"]), codec::split(meta["reasons"]));
  std::vector<std::string> lacking = layout_.missing();
  {
    std::set<std::string> have;
    Stmt cols(db_, "SELECT name FROM pragma_table_info('evaluations')", path_);
    while (cols.row()) have.insert(cols.column_text(0));
    for (const MetricDef* mi : optim::optimizable_metrics())
      if (!have.count(std::string(mi->name)))
        lacking.push_back(std::string(mi->name) + " (column)");
  }
  if (!lacking.empty())
    throw StoreRefused(path_ + " was written by a tool whose evaluations lack " +
                       codec::join(lacking) + " (store " + meta["tool"] + ", this is spmopt " +
                       SPM_VERSION + "); use --force to start the study again");
  if (meta["config_hash"] == hash_) return;
  json old;
  try {
    old = json::parse(meta["config"]);
  } catch (const std::exception&) {
    throw StoreRefused(path_ + ": its stored config cannot be read; use --force");
  }
  const json now = comparable(cfg.resolved);
  std::string what;
  int n = 0;
  for (const auto& op : json::diff(old, now)) {
    const std::string ptr = op["path"].get<std::string>();
    if (++n > 8) {
      what += "\n  ...";
      break;
    }
    what += "\n  " + ptr + ": " + shown(old, ptr) + " -> " + shown(now, ptr);
  }
  if (what.empty()) what = "\n  the trajectory file " + cfg.trajectory.csv_file + " changed";
  throw StoreRefused("cannot resume: the config differs from the one the study in " + path_ +
                     " was started with (store " + meta["config_hash"] + ", now " + hash_ +
                     "):" + what + "\nrun with the original config, or use --force to start again");
}

void StudyStore::load() {
  std::map<std::string, std::size_t> stored_by_task;
  {
    // Every row, of whatever config, is checked; only this config's are used.
    Stmt st(db_, eval_query("").c_str(), path_);
    while (st.row()) {
      check_eval_row(st);
      if (st.column_text(4) != hash_) continue;
      ++stored_by_task[st.column_text(5)];
      optim::PointEval p;
      if (!point_of_row(st, layout_, p)) damaged_evaluation(st, 5, 6);
      ++stored_at_open_;
      if (!cache_) continue;
      std::string key = bytes_of(p.x);  // before p is moved from
      by_x_.emplace(std::move(key), Known{std::move(p), true});
    }
  }
  {
    Stmt st(db_, (std::string("SELECT ") + kReplayColumns + ", checksum FROM replay").c_str(),
            path_);
    while (st.row()) {
      if (!intact(st, "replay", 0, kReplayCount))
        damaged("table replay, row of task " + shown_text(st, 0) + " (" + shown_text(st, 1) +
                "): its contents do not match its checksum");
      kept_.emplace(replay_key(st.column_text(0), st.column_text(1), sqlite3_column_blob(st, 2),
                               static_cast<std::size_t>(sqlite3_column_bytes(st, 2))),
                    doubles_of(sqlite3_column_blob(st, 3), sqlite3_column_bytes(st, 3)));
    }
  }
  {
    Stmt st(db_, "SELECT COALESCE(MAX(id), 0) FROM evaluations", path_);
    if (st.row()) max_id_at_open_ = sqlite3_column_int64(st, 0);
  }
  Stmt st(db_, (std::string("SELECT ") + kTaskColumns + ", checksum FROM tasks").c_str(), path_);
  while (st.row()) {
    check_task_row(st);
    // A finished task has exactly the evaluations its record counts.
    const auto recorded = static_cast<std::size_t>(sqlite3_column_int64(st, 7));
    if (stored_by_task[st.column_text(0)] != recorded)
      damaged("finished task " + shown_text(st, 0) + " recorded " + std::to_string(recorded) +
              " evaluations, " + std::to_string(stored_by_task[st.column_text(0)]) + " are stored");
    ++tasks_at_open_;
  }
}

std::string StudyStore::eval_query(const std::string& rest) const {
  return "SELECT x, fault, model, seconds, config_hash, task, seq, " + eval_columns_ +
         ", checksum, id FROM evaluations" + rest;
}

void StudyStore::check_eval_row(sqlite3_stmt* st) const {
  if (!intact(st, "evaluations", 7, eval_count_)) damaged_evaluation(st, 5, 6);
}

bool StudyStore::recorded_earlier(sqlite3_stmt* st) const {
  return sqlite3_column_int64(st, 8 + eval_count_) <= max_id_at_open_;
}

void StudyStore::damaged_evaluation(sqlite3_stmt* st, int task_col, int seq_col) const {
  damaged("table evaluations, row of task " + shown_text(st, task_col) + ", seq " +
          std::to_string(sqlite3_column_int64(st, seq_col)) +
          ": its contents do not match its checksum");
}

void StudyStore::check_task_row(sqlite3_stmt* st) const {
  if (!intact(st, "tasks", 0, kTaskCount))
    damaged("table tasks, row " + shown_text(st, 0) + ": its contents do not match its checksum");
}

std::optional<std::pair<std::size_t, std::string>> StudyStore::task_row(const std::string& task) {
  Stmt st(db_,
          (std::string("SELECT ") + kTaskColumns + ", checksum FROM tasks WHERE name = ?").c_str(),
          path_);
  st.text(1, task);
  if (!st.row()) return std::nullopt;
  check_task_row(st);
  if (st.column_text(0) != task)
    damaged("table tasks: the lookup of task \"" + task + "\" finds the row of " +
            shown_text(st, 0));
  return std::pair{static_cast<std::size_t>(sqlite3_column_int64(st, 7)), st.column_text(10)};
}

bool StudyStore::find(const std::vector<double>& x, optim::PointEval& out) {
  std::lock_guard<std::mutex> l(m_);
  if (cache_) {
    const auto it = by_x_.find(bytes_of(x));
    if (it == by_x_.end()) return false;
    out = it->second.p;
    reused_ += it->second.earlier ? 1 : 0;
    return true;
  }
  // The first of equals, as the cache keeps it: the database's lowest id, then what is pending,
  // compared by their bytes (the exact design vector).
  const std::string xb = bytes_of(x);
  Stmt st(db_, eval_query(" WHERE config_hash = ? AND x = ? ORDER BY id LIMIT 1").c_str(), path_);
  st.text(1, hash_);
  sqlite3_bind_blob(st, 2, xb.data(), static_cast<int>(xb.size()), SQLITE_TRANSIENT);
  if (st.row()) {
    check_eval_row(st);
    if (!point_of_row(st, layout_, out)) damaged_evaluation(st, 5, 6);
    reused_ += recorded_earlier(st) ? 1 : 0;
    return true;
  }
  for (const Pending& e : pending_)
    if (bytes_of(e.p.x) == xb) {
      out = e.p;
      return true;
    }
  return false;
}

std::vector<std::pair<std::size_t, optim::PointEval>> StudyStore::stored_range(
    const std::string& task, std::size_t first, std::size_t last) {
  std::lock_guard<std::mutex> l(m_);
  flush_locked();
  Stmt st(db_, eval_query(" WHERE task = ? AND seq >= ? AND seq < ? ORDER BY seq").c_str(), path_);
  st.text(1, task);
  sqlite3_bind_int64(st, 2, static_cast<sqlite3_int64>(first));
  sqlite3_bind_int64(st, 3, static_cast<sqlite3_int64>(last));
  std::vector<std::pair<std::size_t, optim::PointEval>> out;
  while (st.row()) {
    check_eval_row(st);
    if (st.column_text(4) != hash_) continue;
    const auto seq = sqlite3_column_int64(st, 6);
    optim::PointEval p;
    if (st.column_text(5) != task || seq < static_cast<sqlite3_int64>(first) ||
        seq >= static_cast<sqlite3_int64>(last) || !point_of_row(st, layout_, p))
      damaged_evaluation(st, 5, 6);
    reused_ += recorded_earlier(st) ? 1 : 0;
    out.emplace_back(static_cast<std::size_t>(seq), std::move(p));
  }
  return out;
}

void StudyStore::record(const std::string& task, std::size_t seq, const optim::PointEval& p) {
  std::lock_guard<std::mutex> l(m_);
  pending_.push_back({task, seq, p});
  if (cache_) by_x_.try_emplace(bytes_of(p.x), Known{p, false});
  if (pending_.size() + pending_kept_.size() >= kFlushRows ||
      std::chrono::steady_clock::now() - last_flush_ > kFlushEvery)
    flush_locked();
}

bool StudyStore::replay(const std::string& task, const char* what, const double* z, int n,
                        std::vector<double>& out) {
  std::lock_guard<std::mutex> l(m_);
  if (kept_.empty()) return false;
  const auto it =
      kept_.find(replay_key(task, what, z, static_cast<std::size_t>(n) * sizeof(double)));
  if (it == kept_.end()) return false;
  out = it->second;
  ++replayed_;
  return true;
}

void StudyStore::keep(const std::string& task, const char* what, const double* z, int n,
                      const std::vector<double>& values) {
  std::lock_guard<std::mutex> l(m_);
  Kept k{
      task, what,
      std::string(reinterpret_cast<const char*>(z), static_cast<std::size_t>(n) * sizeof(double)),
      values};
  const auto now = std::chrono::steady_clock::now();
  auto [it, fresh] = buffered_.try_emplace(task);
  Buffered& b = it->second;
  if (fresh) b.first = now;
  if (!b.written && now - b.first < kReplayAfter) {
    b.rows.push_back(std::move(k));
    return;
  }
  if (!b.written) {
    b.written = true;
    for (auto& r : b.rows) pending_kept_.push_back(std::move(r));
    b.rows.clear();
  }
  pending_kept_.push_back(std::move(k));
  if (pending_.size() + pending_kept_.size() >= kFlushRows ||
      std::chrono::steady_clock::now() - last_flush_ > kFlushEvery)
    flush_locked();
}

void StudyStore::flush() {
  std::lock_guard<std::mutex> l(m_);
  flush_locked();
}

void StudyStore::flush_locked() {
  last_flush_ = std::chrono::steady_clock::now();
  if ((pending_.empty() && pending_kept_.empty()) || !db_) return;
  try {
    exec("BEGIN IMMEDIATE");
    for (const Kept& k : pending_kept_) {
      sqlite3_bind_text(keep_, 1, k.task.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(keep_, 2, k.what.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_blob(keep_, 3, k.z.data(), static_cast<int>(k.z.size()), SQLITE_TRANSIENT);
      const std::string data = bytes_of(k.values);
      sqlite3_bind_blob(keep_, 4, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
      const int rc = sqlite3_step(keep_);
      sqlite3_reset(keep_);
      sqlite3_clear_bindings(keep_);
      if (rc != SQLITE_DONE)
        throw optim::JournalError(path_ +
                                  ": cannot record a solver's step: " + sqlite3_errmsg(db_));
    }
    const std::string t = now_utc();
    for (const Pending& e : pending_) bind_and_insert(e, t);
    exec("COMMIT");
  } catch (...) {
    rollback_quietly();  // nothing half-written; the pending rows stay pending
    throw;
  }
  pending_kept_.clear();
  pending_.clear();
}

void StudyStore::bind_and_insert(const Pending& e, const std::string& t) {
  {
    const optim::PointEval& p = e.p;
    sqlite3_stmt* s = insert_;
    int c = 1;
    auto real = [&](double v) {
      if (std::isfinite(v))
        sqlite3_bind_double(s, c++, v);
      else
        sqlite3_bind_null(s, c++);
    };
    auto text = [&](const std::string& v) {
      sqlite3_bind_text(s, c++, v.c_str(), -1, SQLITE_TRANSIENT);
    };
    text(hash_);
    text(e.task);
    sqlite3_bind_int64(s, c++, static_cast<sqlite3_int64>(e.seq));
    const std::string xb = bytes_of(p.x);
    sqlite3_bind_blob(s, c++, xb.data(), static_cast<int>(xb.size()), SQLITE_TRANSIENT);
    for (std::size_t j = 0; j < keys_.size(); ++j) real(j < p.x.size() ? p.x[j] : kNaN);
    sqlite3_bind_int(s, c++, p.design_feasible ? 1 : 0);
    sqlite3_bind_int(s, c++, p.feasible ? 1 : 0);
    text(optim::failure_reason(p));
    if (p.design_feasible || !p.fault.empty()) {
      sqlite3_bind_null(s, c++);
      sqlite3_bind_null(s, c++);
      sqlite3_bind_null(s, c++);
    } else {
      text(to_string(p.infeasibility.reason));
      real(p.infeasibility.t);
      if (p.infeasibility.leg >= 0)
        sqlite3_bind_int(s, c++, p.infeasibility.leg + 1);
      else
        sqlite3_bind_null(s, c++);
    }
    if (p.fault.empty())
      sqlite3_bind_null(s, c++);
    else
      text(p.fault);
    real(p.design_feasible ? p.objective : kNaN);
    for (const MetricDef* mi : optim::optimizable_metrics())
      real(p.design_feasible ? metric_value(mi->name, p.metrics, p.workspace) : kNaN);
    sqlite3_bind_int64(s, c++, static_cast<sqlite3_int64>(p.metrics.samples));
    sqlite3_bind_int64(s, c++, static_cast<sqlite3_int64>(p.metrics.split_samples));
    const std::string mb = bytes_of(codec::encode(p));
    sqlite3_bind_blob(s, c++, mb.data(), static_cast<int>(mb.size()), SQLITE_TRANSIENT);
    real(p.seconds);
    text(t);
    const int rc = sqlite3_step(s);
    sqlite3_reset(s);
    sqlite3_clear_bindings(s);
    if (rc != SQLITE_DONE)
      throw optim::JournalError(path_ + ": cannot record an evaluation: " + sqlite3_errmsg(db_));
  }
}

std::optional<optim::TaskRecord> StudyStore::finished(const std::string& task) {
  std::lock_guard<std::mutex> l(m_);
  const auto row = task_row(task);
  if (!row) return std::nullopt;
  try {
    const json j = json::parse(row->second);
    optim::TaskRecord r;
    r.seed = j.at("seed").get<std::uint64_t>();
    r.x_start = json_vec(j.at("x_start"));
    r.x_end = json_vec(j.at("x_end"));
    r.z_end = json_vec(j.at("z_end"));
    r.f = json_num(j.at("f"));
    r.status = j.at("status").get<std::string>();
    r.used = j.at("used").get<std::string>();
    r.error = j.at("error").get<std::string>();
    r.success = j.at("success").get<bool>();
    r.failed = j.at("failed").get<bool>();
    r.evals = j.at("evals").get<int>();
    r.gradient_evals = j.at("gradient_evals").get<int>();
    r.seconds = json_num(j.at("seconds"));
    r.evaluations = j.at("evaluations").get<std::size_t>();
    if (r.evaluations != row->first)
      damaged("table tasks, row \"" + task + "\": its record and its evaluations column differ");
    return r;
  } catch (const json::exception& e) {
    throw optim::JournalError(path_ + ": the record of task " + task + " cannot be read (" +
                              e.what() + ")");
  }
}

std::vector<optim::PointEval> StudyStore::evaluations(const std::string& task) {
  std::vector<optim::PointEval> out;
  each_evaluation(task, [&](const optim::PointEval& p) {
    out.push_back(p);
    return true;
  });
  return out;
}

std::size_t StudyStore::each_evaluation(const std::string& task,
                                        const std::function<bool(const optim::PointEval&)>& fn) {
  std::lock_guard<std::mutex> l(m_);
  flush_locked();
  const std::string sql = "SELECT x, fault, model, seconds, seq, task, " + eval_columns_ +
                          ", checksum FROM evaluations WHERE task = ? ORDER BY seq";
  Stmt st(db_, sql.c_str(), path_);
  st.text(1, task);
  std::size_t n = 0;
  while (st.row()) {
    if (!intact(st, "evaluations", 6, eval_count_)) damaged_evaluation(st, 5, 4);
    optim::PointEval p;
    if (st.column_text(5) != task || !point_of_row(st, layout_, p) ||
        sqlite3_column_int64(st, 4) != static_cast<sqlite3_int64>(n))
      damaged("evaluation " + std::to_string(n) + " of task " + task + " is missing or damaged");
    ++n;
    if (!fn(p)) return n;
  }
  // A finished task has exactly the evaluations its record counts.
  if (const auto row = task_row(task); row && row->first != n)
    damaged("task " + task + " recorded " + std::to_string(row->first) + " evaluations, " +
            std::to_string(n) + " are stored");
  return n;
}

void StudyStore::finish(const std::string& task, const optim::TaskRecord& r) {
  const json j = {{"seed", r.seed},
                  {"x_start", vec_json(r.x_start)},
                  {"x_end", vec_json(r.x_end)},
                  {"z_end", vec_json(r.z_end)},
                  {"f", num_json(r.f)},
                  {"status", r.status},
                  {"used", r.used},
                  {"error", r.error},
                  {"success", r.success},
                  {"failed", r.failed},
                  {"evals", r.evals},
                  {"gradient_evals", r.gradient_evals},
                  {"seconds", num_json(r.seconds)},
                  {"evaluations", r.evaluations}};
  std::lock_guard<std::mutex> l(m_);
  buffered_.erase(task);  // its replay rows are needed no more
  flush_locked();         // the task's evaluations are durable before it is marked finished
  try {
    exec("BEGIN IMMEDIATE");
    {
      Stmt del(db_, "DELETE FROM replay WHERE task = ?", path_);
      del.text(1, task);
      del.done("delete a finished task's replay rows");
    }
    {
      // Rows an earlier, interrupted run of the task recorded beyond this run's last.
      Stmt del(db_, "DELETE FROM evaluations WHERE task = ? AND seq >= ?", path_);
      del.text(1, task);
      sqlite3_bind_int64(del, 2, static_cast<sqlite3_int64>(r.evaluations));
      del.done("delete an earlier run's surplus rows");
    }
    Stmt st(db_,
            (std::string("INSERT OR REPLACE INTO tasks(") + kTaskColumns +
             ", checksum) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, "
             "spm_row_hash('tasks', ?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13))")
                .c_str(),
            path_);
    st.text(1, task);
    sqlite3_bind_int(st, 2, r.failed ? 1 : 0);
    sqlite3_bind_int(st, 3, r.success ? 1 : 0);
    st.text(4, r.status);
    st.text(5, r.used);
    st.text(6, r.error);
    st.text(7, std::to_string(r.seed));
    sqlite3_bind_int64(st, 8, static_cast<sqlite3_int64>(r.evaluations));
    sqlite3_bind_int(st, 9, r.gradient_evals);
    sqlite3_bind_double(st, 10, std::isfinite(r.seconds) ? r.seconds : 0.0);
    st.text(11, j.dump());
    st.text(12, now_utc());
    sqlite3_bind_int(st, 13, run_);
    st.done(("record task " + task).c_str());
    exec("COMMIT");
  } catch (...) {
    rollback_quietly();
    throw;
  }
  if (!kept_.empty()) {
    const std::string prefix = task + '\n';
    for (auto it = kept_.begin(); it != kept_.end();)
      it = it->first.compare(0, prefix.size(), prefix) == 0 ? kept_.erase(it) : std::next(it);
  }
}

bool StudyStore::stop_requested() const { return stop_signal() != 0; }

std::size_t StudyStore::reused() const {
  std::lock_guard<std::mutex> l(m_);
  return reused_;
}

std::size_t StudyStore::replayed() const {
  std::lock_guard<std::mutex> l(m_);
  return replayed_;
}

void StudyStore::write_buffers_locked() {
  for (auto& [task, b] : buffered_) {
    for (auto& r : b.rows) pending_kept_.push_back(std::move(r));
    b.rows.clear();
    b.written = true;
  }
}

void StudyStore::close_run(const std::string& outcome) {
  std::lock_guard<std::mutex> l(m_);
  write_buffers_locked();  // a stopped study keeps its unfinished tasks' every step
  flush_locked();
  try {
    exec("BEGIN IMMEDIATE");
    {
      Stmt st(db_,
              "UPDATE runs SET ended_at = ?, outcome = ?, reused_evaluations = ?, "
              "replayed_steps = ? WHERE run = ?",
              path_);
      st.text(1, now_utc());
      st.text(2, outcome);
      sqlite3_bind_int64(st, 3, static_cast<sqlite3_int64>(reused_));
      sqlite3_bind_int64(st, 4, static_cast<sqlite3_int64>(replayed_));
      sqlite3_bind_int(st, 5, run_);
      st.done("record how this run ended");
    }
    Stmt st(db_,
            "UPDATE meta SET value = ?1, checksum = spm_row_hash('meta', key, ?1) "
            "WHERE key = 'status'",
            path_);
    st.text(1, outcome);
    st.done("record the study's status");
    exec("COMMIT");
  } catch (...) {
    rollback_quietly();
    throw;
  }
}

FaultSummary StudyStore::faults() {
  std::lock_guard<std::mutex> l(m_);
  flush_locked();
  FaultSummary f;
  std::map<std::string, std::size_t> by_reason;
  {
    const std::string sql =
        "SELECT failure, task, seq, " + eval_columns_ + ", checksum FROM evaluations";
    Stmt st(db_, sql.c_str(), path_);
    while (st.row()) {
      if (!intact(st, "evaluations", 3, eval_count_)) damaged_evaluation(st, 1, 2);
      ++f.evaluations;
      const std::string reason = st.column_text(0);
      if (!reason.empty()) ++by_reason[reason];
    }
  }
  f.by_reason.assign(by_reason.begin(), by_reason.end());
  Stmt st(db_,
          (std::string("SELECT ") + kTaskColumns + ", checksum FROM tasks ORDER BY name").c_str(),
          path_);
  while (st.row()) {
    check_task_row(st);
    if (sqlite3_column_int(st, 1) == 1)
      f.failed_tasks.push_back({st.column_text(0), st.column_text(3), st.column_text(5)});
  }
  return f;
}

}  // namespace spm::studies
