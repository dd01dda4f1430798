// A design's geometry for CAD (`spmopt export`): the joint axes u_i, w_i, v_i at the home pose
// (R_p = I, SPEC.md section 2) and each link's arc, from joint to joint on the sphere of
// radius R, with its plane, in JSON and CSV (metres; unit vectors for the axes).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "spm/model.hpp"

namespace spm::studies {

/// design_geometry.json: units, radius, the design block, and per leg its actuator angle at the
/// home pose, its axes and its two links (end points, plane normal, arc angle). Throws
/// std::runtime_error when the home pose has no inverse-kinematics root in the working modes.
nlohmann::json design_geometry_json(const Model& model);
/// design_geometry.csv: one row per link (leg, link, the axes at its ends, its end points in
/// m, its plane's unit normal, its arc in deg, R).
std::string design_geometry_csv(const Model& model);

}  // namespace spm::studies
