// The pieces of every report.html: the page's head and footer, figures, table rows, the design
// and metric tables, escaping.
#pragma once

#include <optional>
#include <string>

#include "spm/evaluate.hpp"
#include "spm/model.hpp"
#include "spm/studies/config.hpp"
#include "spm/workspace.hpp"

namespace spm::studies::html {

/// `s` with & < > " as entities.
std::string escape(const std::string& s);
/// The page up to <body> (the style sheet included), titled `title`.
std::string head(const std::string& title);
/// An SVG (or a plot's note) with its caption; nothing for an empty svg.
std::string figure(const std::string& svg, const std::string& caption);
/// A table row: a label, a value, a unit or note.
std::string tr(const std::string& a, const std::string& b, const std::string& c = "");
/// The design's parameters, masses and inertias.
std::string design_table(const Model& model);
/// Every defined row of the metric table.
std::string metrics_table(const Metrics& m, const std::optional<WorkspaceResult>& ws);
/// The config's warnings, the resolved config, and the end of the page.
std::string footer(const StudyConfig& cfg);

}  // namespace spm::studies::html
