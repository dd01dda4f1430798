#include "spm/studies/export_design.hpp"

#include <cmath>
#include <stdexcept>

#include "spm/kinematics.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

json vec(const Eigen::Vector3d& v) { return json::array({v[0], v[1], v[2]}); }

struct Link {
  int leg;
  const char* name;  ///< "proximal" or "distal"
  const char* from_axis;
  const char* to_axis;
  Eigen::Vector3d from, to;  ///< unit axes at its ends
};

std::vector<Link> links(const Model& model, Data& d) {
  if (inverse_kinematics(model, d, Eigen::Matrix3d::Identity()) != KinStatus::Ok)
    throw std::runtime_error(
        "the home pose (R_p = I) has no inverse-kinematics root in the design's working modes: "
        "no geometry to export");
  std::vector<Link> out;
  for (int i = 0; i < 3; ++i) {
    out.push_back({i + 1, "proximal", "u", "w", model.u[i], d.w[i]});
    out.push_back({i + 1, "distal", "w", "v", d.w[i], d.v[i]});
  }
  return out;
}

Eigen::Vector3d normal(const Link& l) { return l.from.cross(l.to).normalized(); }
double arc_deg(const Link& l) {
  return std::acos(std::clamp(l.from.dot(l.to), -1.0, 1.0)) * kRadToDeg;
}

}  // namespace

json design_geometry_json(const Model& model) {
  Data d(model);
  const std::vector<Link> ls = links(model, d);
  const double R = model.params().radius;
  json legs = json::array();
  for (int i = 0; i < 3; ++i) {
    json leg = {{"leg", i + 1},
                {"theta_deg", d.theta[i] * kRadToDeg},
                {"u", vec(model.u[i])},
                {"w", vec(d.w[i])},
                {"v", vec(d.v[i])}};
    for (const Link& l : ls) {
      if (l.leg != i + 1) continue;
      leg[l.name] = {{"from_m", vec(R * l.from)},
                     {"to_m", vec(R * l.to)},
                     {"plane_normal", vec(normal(l))},
                     {"arc_deg", arc_deg(l)}};
    }
    legs.push_back(leg);
  }
  return {{"tool", tool_json()},
          {"units", {{"length", "m"}, {"angle", "deg"}, {"axes", "unit vectors"}}},
          {"pose", "home: R_p = I (the platform frame on the base frame)"},
          {"radius_m", R},
          {"note",
           "Each link is an arc of the sphere of radius radius_m about the centre (the origin), "
           "from joint to joint: the proximal link from the base axis u_i to the intermediate "
           "axis w_i, the distal link from w_i to the platform axis v_i. from_m and to_m are the "
           "arc's end points (R times the axes); plane_normal is the unit normal of its plane "
           "(through the centre); arc_deg its angle (alpha1, alpha2)."},
          {"design", design_to_json(model.params())},
          {"legs", legs}};
}

std::string design_geometry_csv(const Model& model) {
  Data d(model);
  const std::vector<Link> ls = links(model, d);
  const double R = model.params().radius;
  std::string s =
      "leg,link,axis_from,axis_to,from_x_m,from_y_m,from_z_m,to_x_m,to_y_m,to_z_m,"
      "plane_normal_x,plane_normal_y,plane_normal_z,arc_deg,radius_m\n";
  for (const Link& l : ls) {
    s += std::to_string(l.leg) + "," + l.name + "," + l.from_axis + "_" + std::to_string(l.leg) +
         "," + l.to_axis + "_" + std::to_string(l.leg);
    const Eigen::Vector3d a = R * l.from, b = R * l.to, n = normal(l);
    for (const Eigen::Vector3d* v : {&a, &b, &n})
      for (int c = 0; c < 3; ++c) s += "," + fmt17((*v)[c]);
    s += "," + fmt17(arc_deg(l)) + "," + fmt17(R) + "\n";
  }
  return s;
}

}  // namespace spm::studies
