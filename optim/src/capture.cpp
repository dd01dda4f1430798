#include "spm/optim/capture.hpp"

#include <iterator>
#include <set>
#include <utility>

namespace spm::optim {

namespace {
std::string bytes_of(const std::vector<double>& x) {
  return std::string(reinterpret_cast<const char*>(x.data()), x.size() * sizeof(double));
}
}  // namespace

void JournalWrites::write_to(Journal& j) const {
  for (const Evaluation& e : evaluations) j.record(e.task, e.seq, e.p);
  for (const Kept& k : kept)
    j.keep(k.task, k.what.c_str(), k.z.data(), static_cast<int>(k.z.size()), k.values);
  for (const Finished& f : finished) j.finish(f.task, f.record);
}

void JournalWrites::append(JournalWrites&& o) {
  evaluations.insert(evaluations.end(), std::make_move_iterator(o.evaluations.begin()),
                     std::make_move_iterator(o.evaluations.end()));
  kept.insert(kept.end(), std::make_move_iterator(o.kept.begin()),
              std::make_move_iterator(o.kept.end()));
  finished.insert(finished.end(), std::make_move_iterator(o.finished.begin()),
                  std::make_move_iterator(o.finished.end()));
}

bool CapturingJournal::find(const std::vector<double>& x, PointEval& out) {
  std::lock_guard<std::mutex> l(m_);
  const auto it = by_x_.find(bytes_of(x));
  if (it == by_x_.end()) return false;
  out = it->second;
  return true;
}

void CapturingJournal::record(const std::string& task, std::size_t seq, const PointEval& p) {
  std::lock_guard<std::mutex> l(m_);
  w_.evaluations.push_back({task, seq, p});
  by_x_.try_emplace(bytes_of(p.x), p);
  by_task_[task][seq] = p;
}

std::vector<PointEval> CapturingJournal::evaluations(const std::string& task) {
  std::lock_guard<std::mutex> l(m_);
  std::vector<PointEval> out;
  const auto it = by_task_.find(task);
  if (it != by_task_.end())
    for (const auto& [seq, p] : it->second) out.push_back(p);
  return out;
}

std::optional<TaskRecord> CapturingJournal::finished(const std::string&) { return std::nullopt; }

void CapturingJournal::finish(const std::string& task, const TaskRecord& r) {
  std::lock_guard<std::mutex> l(m_);
  // Rows beyond the task's last evaluation (a solver's surplus) are not the task's.
  auto& rows = by_task_[task];
  rows.erase(rows.lower_bound(r.evaluations), rows.end());
  w_.finished.push_back({task, r});
}

void CapturingJournal::keep(const std::string& task, const char* what, const double* z, int n,
                            const std::vector<double>& values) {
  std::lock_guard<std::mutex> l(m_);
  w_.kept.push_back({task, what, std::vector<double>(z, z + n), values});
}

JournalWrites CapturingJournal::take() {
  std::lock_guard<std::mutex> l(m_);
  by_task_.clear();
  JournalWrites w = std::exchange(w_, {});
  // A finished task's kept steps are not needed again (the journal drops them as it finishes).
  std::set<std::string> done;
  for (const auto& f : w.finished) done.insert(f.task);
  std::vector<JournalWrites::Kept> kept;
  for (auto& k : w.kept)
    if (!done.count(k.task)) kept.push_back(std::move(k));
  w.kept = std::move(kept);
  return w;
}

}  // namespace spm::optim
