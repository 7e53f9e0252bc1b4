// OPW forward / inverse kinematics (Brandstötter, Angerer, Hofbaur 2014) and ABB conventions. See
// robot/kinematics.hpp for the model and the joint conventions.
#include "cleanpath/robot/kinematics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <numbers>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

double wrap(double a) {  // to (-pi, pi]
  if (a > kPi || a <= -kPi) {
    a = std::remainder(a, 2 * kPi);
    if (a <= -kPi) a += 2 * kPi;
  }
  return a;
}

Joints deg(double j1, double j2, double j3, double j4, double j5, double j6) {
  return {j1 * kDeg, j2 * kDeg, j3 * kDeg, j4 * kDeg, j5 * kDeg, j6 * kDeg};
}

RobotModel irb6700(const std::string& name, double c2, double c3) {
  RobotModel m;
  m.name = name;
  // Data-sheet geometry of the IRB 6700 family in OPW form: a1 = 320 (axis 2 ahead of axis 1),
  // a2 = -200 (the forearm runs 200 mm above axis 3 at ABB zero), c1 = 780 (axis 2 height),
  // c4 = 200 (wrist centre to flange).
  m.geometry = {320.0, -200.0, 0.0, 780.0, c2, c3, 200.0};
  m.offsets = deg(0, 0, -90, 0, 0, 0);
  m.lower = deg(-170, -65, -180, -300, -130, -360);
  m.upper = deg(170, 85, 70, 300, 130, 360);
  // Axis speeds of the IRB 6700-200/2.60 data sheet (deg/s), taken for the family: the slower
  // -235 and -150 variants make a joint-move time an underestimate by up to 20 %.
  m.max_speed = deg(110, 110, 110, 190, 150, 210);
  return m;
}

std::string normalised(const std::string& s) {
  std::string r;
  for (char c : s)
    if (!std::isspace(static_cast<unsigned char>(c))) r += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return r;
}

// Model angles theta from controller joints J: theta = sign * J - offset.
Joints to_model(const RobotModel& r, const Joints& j) {
  Joints t;
  for (int i = 0; i < 6; ++i) t[i] = r.signs[i] * j[i] - r.offsets[i];
  return t;
}
// Controller joints from model angles, wrapped to (-pi, pi].
Joints to_controller(const RobotModel& r, const Joints& t) {
  Joints j;
  for (int i = 0; i < 6; ++i) j[i] = wrap((t[i] + r.offsets[i]) * r.signs[i]);
  return j;
}

Eigen::Matrix3d rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

// acos of a cosine computed from lengths: rounding may push a reachable boundary value just past
// +-1; beyond a small slack the pose is out of reach (no real solution).
bool safe_acos(double x, double& out) {
  constexpr double kSlack = 1e-10;
  if (!std::isfinite(x) || x > 1 + kSlack || x < -1 - kSlack) return false;
  out = std::acos(std::clamp(x, -1.0, 1.0));
  return true;
}

}  // namespace

const std::vector<RobotModel>& robot_models() {
  // One row per robot: name, lower-arm c2 and forearm c3 (mm); the rest is common to the family.
  static const std::vector<RobotModel> table = {
      irb6700("IRB6700-200/2.60", 1125.0, 1142.5),
      irb6700("IRB6700-235/2.65", 1135.0, 1182.5),
      irb6700("IRB6700-150/3.20", 1280.0, 1592.5),
  };
  return table;
}

const RobotModel& robot_model(const std::string& name) {
  const std::string want = normalised(name);
  std::string names;
  for (const auto& m : robot_models()) {
    if (normalised(m.name) == want) return m;
    names += fmt::format("{}{}", names.empty() ? "" : ", ", m.name);
  }
  throw Error(fmt::format("unknown robot '{}'; known robots: {}", name, names));
}

double joint_move_time_s(const RobotModel& robot, const Joints& from, const Joints& to) {
  double t = 0;
  for (int j = 0; j < 6; ++j)
    if (robot.max_speed[j] > 0) t = std::max(t, std::abs(to[j] - from[j]) / robot.max_speed[j]);
  return t > 0 ? t + 0.5 : 0.0;
}

Eigen::Isometry3d forward(const RobotModel& robot, const Joints& joints) {
  // The chain of the header comment, composed link by link (not the paper's closed form, so the
  // inverse below is checked against an independent forward model).
  const OpwGeometry& g = robot.geometry;
  const Joints t = to_model(robot, joints);
  const auto trans = [](double x, double y, double z) {
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    m.translation() = Eigen::Vector3d(x, y, z);
    return m;
  };
  const auto rot = [](const Eigen::Matrix3d& r) {
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    m.linear() = r;
    return m;
  };
  return rot(rz(t[0])) * trans(g.a1, g.b, g.c1) * rot(ry(t[1])) * trans(0, 0, g.c2) * rot(ry(t[2])) *
         trans(g.a2, 0, g.c3) * rot(rz(t[3])) * rot(ry(t[4])) * trans(0, 0, g.c4) * rot(rz(t[5]));
}

Eigen::Vector3d wrist_centre(const RobotModel& robot, const Joints& joints) {
  const Eigen::Isometry3d f = forward(robot, joints);
  return f.translation() - robot.geometry.c4 * f.linear().col(2);
}

std::array<std::optional<Joints>, 8> inverse_branches(const RobotModel& robot, const Eigen::Isometry3d& flange) {
  std::array<std::optional<Joints>, 8> out;
  const OpwGeometry& g = robot.geometry;
  const Eigen::Matrix3d r = flange.linear();
  // Wrist centre C = u0 - c4 * R e_z (OPW paper, section 3).
  const Eigen::Vector3d c = flange.translation() - g.c4 * r.col(2);
  const double rho2 = c.x() * c.x() + c.y() * c.y() - g.b * g.b;
  if (!(rho2 >= 0)) return out;
  const double nx1 = std::sqrt(rho2) - g.a1;
  const double cz = c.z() - g.c1;
  const double s1 = std::sqrt(nx1 * nx1 + cz * cz);                         // axis 2 -> C, front
  const double s2 = std::sqrt((nx1 + 2 * g.a1) * (nx1 + 2 * g.a1) + cz * cz);  // behind axis 1
  const double k = std::sqrt(g.a2 * g.a2 + g.c3 * g.c3);
  const double psi3 = std::atan2(g.a2, g.c3);
  const double phi = std::atan2(c.y(), c.x());
  const double beta = std::atan2(g.b, nx1 + g.a1);
  const double theta1[2] = {phi - beta, phi + beta - kPi};
  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    const double s = shoulder == 0 ? s1 : s2;
    const double lean = shoulder == 0 ? std::atan2(nx1, cz) : -std::atan2(nx1 + 2 * g.a1, cz);
    double alpha, gamma;  // triangle axis 2 - axis 3 - C: angle at axis 2, and at axis 3's side
    if (!safe_acos((s * s + g.c2 * g.c2 - k * k) / (2 * s * g.c2), alpha)) continue;
    if (!safe_acos((s * s - g.c2 * g.c2 - k * k) / (2 * g.c2 * k), gamma)) continue;
    for (int elbow = 0; elbow < 2; ++elbow) {
      // Elbow bit 0: theta3 + psi3 = +gamma (wrist centre in front of the lower arm), with the
      // lower arm leaning back by alpha from the direction to C; bit 1 the mirror image.
      const double t2 = elbow == 0 ? lean - alpha : lean + alpha;
      const double t3 = (elbow == 0 ? gamma : -gamma) - psi3;
      // Spherical wrist: R = Rc * Rz(t4) Ry(t5) Rz(t6) with Rc = Rz(t1) Ry(t2 + t3).
      const Eigen::Matrix3d m = (rz(theta1[shoulder]) * ry(t2 + t3)).transpose() * r;
      const double sin5 = std::hypot(m(0, 2), m(1, 2));
      double t4, t5, t6;
      if (sin5 > 1e-12) {
        t4 = std::atan2(m(1, 2), m(0, 2));
        t5 = std::atan2(sin5, m(2, 2));
        t6 = std::atan2(m(2, 1), -m(2, 0));
      } else if (m(2, 2) > 0) {  // wrist singular, Rz(t4 + t6): put it all on axis 6
        t4 = 0;
        t5 = 0;
        t6 = std::atan2(m(1, 0), m(0, 0));
      } else {  // t5 = pi: Rz(t4) Ry(pi) Rz(t6), t4 = 0
        t4 = 0;
        t5 = kPi;
        t6 = std::atan2(m(1, 0), -m(0, 0));
      }
      const Joints p = to_controller(robot, {theta1[shoulder], t2, t3, t4, t5, t6});
      const Joints q = to_controller(robot, {theta1[shoulder], t2, t3, t4 + kPi, -t5, t6 + kPi});
      const bool finite = std::all_of(p.begin(), p.end(), [](double v) { return std::isfinite(v); }) &&
                          std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); });
      if (!finite) continue;
      const int base = 4 * shoulder + 2 * elbow;
      const bool p_negative = p[4] < 0;  // with sign_5 = -1 the model's t5 >= 0 is J5 <= 0
      out[static_cast<std::size_t>(base + (p_negative ? 1 : 0))] = p;
      out[static_cast<std::size_t>(base + (p_negative ? 0 : 1))] = q;
    }
  }
  return out;
}

std::vector<Joints> inverse(const RobotModel& robot, const Eigen::Isometry3d& flange) {
  std::vector<Joints> out;
  for (const auto& b : inverse_branches(robot, flange))
    if (b) out.push_back(*b);
  return out;
}

bool within_limits(const RobotModel& robot, const Joints& j) {
  constexpr double kSlack = 1e-9;
  for (int i = 0; i < 6; ++i)
    if (!(j[i] >= robot.lower[i] - kSlack && j[i] <= robot.upper[i] + kSlack)) return false;
  return true;
}

double limit_margin(const RobotModel& robot, const Joints& j) {
  double m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 6; ++i) m = std::min({m, j[i] - robot.lower[i], robot.upper[i] - j[i]});
  return m;
}

int arm_configuration(const RobotModel& robot, const Joints& joints) {
  const Joints t = to_model(robot, joints);
  const Eigen::Vector3d wc = wrist_centre(robot, joints);
  // Forward coordinate of the wrist centre in the arm plane (base x turned by theta1).
  const double forward_x = wc.x() * std::cos(t[0]) + wc.y() * std::sin(t[0]);
  const bool behind_axis1 = forward_x < 0;
  const bool behind_lower_arm = std::sin(t[2] + std::atan2(robot.geometry.a2, robot.geometry.c3)) < 0;
  const bool j5_negative = joints[4] < 0;
  return (behind_axis1 ? 4 : 0) + (behind_lower_arm ? 2 : 0) + (j5_negative ? 1 : 0);
}

std::array<int, 4> abb_confdata(const RobotModel& robot, const Joints& j) {
  // Quarter revolution index; the 1e-9 keeps a value typed as exactly 90 deg in quadrant 1 despite
  // the rounding of the degree-to-radian conversion.
  const auto quadrant = [](double a) { return static_cast<int>(std::floor(a / (kPi / 2) + 1e-9)); };
  return {quadrant(j[0]), quadrant(j[3]), quadrant(j[5]), arm_configuration(robot, j)};
}

Joints joints_from_deg(const std::array<double, 6>& d) {
  Joints r;
  for (int i = 0; i < 6; ++i) r[i] = d[i] * kDeg;
  return r;
}

std::array<double, 6> joints_to_deg(const Joints& rad) {
  std::array<double, 6> r;
  for (int i = 0; i < 6; ++i) r[i] = rad[i] / kDeg;
  return r;
}

}  // namespace cleanpath
