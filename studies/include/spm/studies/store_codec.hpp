// The study store's row codec: an evaluation's model part (feasibility, infeasibility, every
// metric of the metric table) as a blob of doubles whose columns are named. A store records
// the names it wrote (meta "model_columns", "reasons"), and a reader maps them by name, so a
// metric added, removed or reordered never misreads an existing store.
#pragma once

#include <string>
#include <vector>

#include "spm/optim/problem.hpp"

namespace spm::studies::codec {

/// The columns this tool writes, in order: the header fields, each metric component
/// (component_name), the infeasible pose.
const std::vector<std::string>& model_columns();
/// The names of the infeasibility reasons by code, as this tool writes them.
const std::vector<std::string>& reason_names();

std::string join(const std::vector<std::string>& names);   ///< "a,b,c"
std::vector<std::string> split(const std::string& names);  ///< its inverse

/// How to read blobs written with a store's recorded columns and reason names.
class Layout {
 public:
  Layout() : Layout(model_columns(), reason_names()) {}
  Layout(const std::vector<std::string>& columns, const std::vector<std::string>& reasons);
  /// The columns this tool needs that the layout lacks, and its reasons this tool does not know
  /// ("reason <name>"); empty when every blob of the layout can be read.
  const std::vector<std::string>& missing() const { return missing_; }
  /// Reads `b` into p's model part; false when b does not have the layout's size or its
  /// reason code is unknown.
  bool decode(const std::vector<double>& b, optim::PointEval& p) const;

 private:
  std::size_t size_ = 0;
  std::vector<std::size_t> at_;  ///< per model_columns(): its index in the layout
  std::vector<int> reason_;      ///< per stored code: this tool's code, -1 unknown
  std::vector<std::string> missing_;
};

/// p's model part in model_columns() order, exactly (NaN and infinities included).
std::vector<double> encode(const optim::PointEval& p);

}  // namespace spm::studies::codec
