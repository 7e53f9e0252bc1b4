// Scan-to-robot calibration (paper 2.3.1 eq. 12, section 3). See robot/calibration.hpp.
#include "cleanpath/robot/calibration.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>
#include <system_error>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/file.hpp"
#include "cleanpath/core/yaml_keys.hpp"

namespace cleanpath {
namespace fs = std::filesystem;

namespace {

bool is_sep(char c) { return c == ',' || c == ';' || c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::vector<std::string_view> fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_sep(line[i])) ++i;
    const std::size_t b = i;
    while (i < line.size() && !is_sep(line[i])) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

bool parse_double(std::string_view tok, double& v) {
  const char* first = tok.data();
  const char* last = tok.data() + tok.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  const auto [ptr, ec] = std::from_chars(first, last, v);
  return ec == std::errc() && ptr == last;
}

std::string shorten(std::string_view tok) {
  return tok.size() <= 40 ? std::string(tok) : fmt::format("{}...", tok.substr(0, 40));
}

[[noreturn]] void bad(const std::string& origin, const std::string& what, std::uint64_t line) {
  if (origin.empty()) throw Error(fmt::format("point pairs: {}", what));
  if (line > 0) throw Error(origin, what, Location::line(line));
  throw Error(origin, what);
}

// Throws when the points lie on one line (or coincide): RMS distance from the best-fit line below
// kCollinearRatio times the RMS spread along it.
void check_not_collinear(const std::vector<PointPair>& pairs, bool cloud, const std::string& origin) {
  const auto p = [&](std::size_t i) -> const Eigen::Vector3d& { return cloud ? pairs[i].cloud : pairs[i].robot; };
  const std::size_t n = pairs.size();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) mean += p(i);
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) cov += (p(i) - mean) * (p(i) - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);  // ascending
  const double along = std::sqrt(ev(2) / static_cast<double>(n));
  const double off = std::sqrt((ev(0) + ev(1)) / static_cast<double>(n));
  if (off <= kCollinearRatio * along) {
    bad(origin,
        fmt::format("the {} {} points (lines {} to {}) lie on one line (RMS {:.3g} mm off it): the "
                    "rotation about it is undetermined; add a pair off that line",
                    n, cloud ? "cloud" : "robot", pairs.front().line, pairs.back().line, off),
        pairs.back().line);
  }
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}


// A fit r ~ s R c + t of the pairs not in `skip`.
struct Fit {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  double scale = 1;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d apply(const Eigen::Vector3d& c) const { return scale * (r * c) + t; }
};

// U D V^T of the SVD of `m` with D = diag(1, 1, 1) but for the column of the smallest singular value,
// which gets the sign making det = det_sign (+1: the nearest rotation, -1: the nearest improper
// orthogonal matrix). Returns the singular values multiplied by D in `sd` (for Umeyama's scale).
// Eigen's JacobiSVD sorts the singular values in decreasing order, so that column is the last; it
// is looked up anyway, and ties go to the last (any choice is exact then).
Eigen::Matrix3d orthogonal_part(const Eigen::Matrix3d& m, double det_sign, Eigen::Vector3d* sd = nullptr) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  int smallest = 2;
  for (int k = 1; k >= 0; --k)
    if (sv(k) < sv(smallest)) smallest = k;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  const double det_uv = (svd.matrixU() * svd.matrixV().transpose()).determinant();
  d(smallest, smallest) = (det_uv < 0) == (det_sign > 0) ? -1.0 : 1.0;
  if (sd) *sd = d.diagonal().cwiseProduct(sv);
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Kabsch / Umeyama (1991) over the pairs not skipped: centre both sets, H = sum (r - r̄)(c - c̄)^T,
// R = U D V^T with det R = det_sign, s = tr(S D) / sum |c - c̄|^2 when with_scale (else 1),
// t = r̄ - s R c̄.
Fit fit_pairs(const std::vector<PointPair>& pairs, const std::vector<char>& skip, double det_sign, bool with_scale) {
  Eigen::Vector3d cm = Eigen::Vector3d::Zero(), rm = Eigen::Vector3d::Zero();
  double used = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!skip.empty() && skip[i]) continue;
    cm += pairs[i].cloud;
    rm += pairs[i].robot;
    used += 1;
  }
  cm /= used;
  rm /= used;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  double var_c = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!skip.empty() && skip[i]) continue;
    h += (pairs[i].robot - rm) * (pairs[i].cloud - cm).transpose();
    var_c += (pairs[i].cloud - cm).squaredNorm();
  }
  Fit f;
  Eigen::Vector3d sd;
  f.r = orthogonal_part(h, det_sign, &sd);
  if (with_scale && var_c > 0) f.scale = sd.sum() / var_c;
  f.t = rm - f.scale * (f.r * cm);
  return f;
}

// RMS of |fit(c) - r| over the pairs not skipped.
double rms_of(const Fit& f, const std::vector<PointPair>& pairs, const std::vector<char>& skip) {
  double ss = 0, used = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!skip.empty() && skip[i]) continue;
    ss += (f.apply(pairs[i].cloud) - pairs[i].robot).squaredNorm();
    used += 1;
  }
  return used > 0 ? std::sqrt(ss / used) : 0.0;
}

// A length for a message: 3 significant digits, whole mm from 100 mm, "< 0.001" for rounding noise.
std::string mm(double x) {
  if (x < 5e-4) return "< 0.001";
  if (x >= 100) return fmt::format("{:.0f}", x);
  return fmt::format("{:.3g}", x);
}

// "pair 4 (line 5)", or "pair 4" when the pair came from no file.
std::string pair_name(const std::vector<PointPair>& pairs, std::size_t i) {
  return pairs[i].line > 0 ? fmt::format("pair {} (line {})", i + 1, pairs[i].line) : fmt::format("pair {}", i + 1);
}

}  // namespace

std::vector<PointPair> read_point_pairs(const fs::path& csv) {
  const MappedFile file(csv);
  const std::string_view text = file.view();
  std::vector<PointPair> pairs;
  std::size_t pos = 0;
  std::uint64_t line_no = 0;
  bool header_allowed = true;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") pos = 3;  // spreadsheet UTF-8 byte-order mark
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    const auto f = fields(line);
    if (f.empty() || f[0].front() == '#') continue;
    double v[6];
    const bool any_number = std::any_of(f.begin(), f.end(), [](std::string_view t) {
      double d;
      return parse_double(t, d);
    });
    if (!any_number && header_allowed) {
      header_allowed = false;
      continue;
    }
    header_allowed = false;
    if (f.size() != 6)
      throw Error(csv, fmt::format("expected 6 numbers (cloud_x,cloud_y,cloud_z,robot_x,robot_y,robot_z), got {} fields", f.size()),
                  Location::line(line_no));
    for (int k = 0; k < 6; ++k) {
      if (!parse_double(f[static_cast<std::size_t>(k)], v[k]))
        throw Error(csv, fmt::format("field {} is not a number: '{}'", k + 1, shorten(f[static_cast<std::size_t>(k)])),
                    Location::line(line_no));
      if (!std::isfinite(v[k]))
        throw Error(csv, fmt::format("field {} is not finite: '{}'", k + 1, shorten(f[static_cast<std::size_t>(k)])),
                    Location::line(line_no));
      if (std::fabs(v[k]) > kMaxCoordinateMm)
        throw Error(csv,
                    fmt::format("field {} is {} mm, beyond {} km: not a coordinate in a robot cell (mistyped?)", k + 1,
                                shorten(f[static_cast<std::size_t>(k)]), kMaxCoordinateMm / 1e6),
                    Location::line(line_no));
    }
    pairs.push_back({Eigen::Vector3d(v[0], v[1], v[2]), Eigen::Vector3d(v[3], v[4], v[5]), line_no});
  }
  return pairs;
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) { return orthogonal_part(m, +1.0); }

Calibration calibrate(const std::vector<PointPair>& pairs, const std::string& origin) {
  const std::size_t n = pairs.size();
  if (n < 3) bad(origin, fmt::format("needs at least 3 point pairs (not collinear), got {}", n), 0);
  for (const PointPair& p : pairs)
    if (!(std::max(p.cloud.cwiseAbs().maxCoeff(), p.robot.cwiseAbs().maxCoeff()) <= kMaxCoordinateMm))
      bad(origin, fmt::format("a coordinate is beyond {} km: not a point in a robot cell (mistyped, or not mm?)", kMaxCoordinateMm / 1e6),
          p.line);
  // Duplicates: the same cloud or robot point twice (a pair entered twice, or two different robot
  // points for one cloud point) adds nothing or contradicts itself.
  for (std::size_t j = 1; j < n; ++j) {
    for (std::size_t i = 0; i < j; ++i) {
      const bool same_cloud = (pairs[i].cloud - pairs[j].cloud).norm() < kDuplicateMm;
      const bool same_robot = (pairs[i].robot - pairs[j].robot).norm() < kDuplicateMm;
      if (same_cloud || same_robot) {
        const std::string first = pairs[i].line > 0 ? fmt::format("line {}", pairs[i].line) : fmt::format("pair {}", i + 1);
        bad(origin,
            fmt::format("duplicate pair: the same {} point as {} (within {} mm)",
                        same_cloud && same_robot ? "cloud and robot" : same_cloud ? "cloud" : "robot", first, kDuplicateMm),
            pairs[j].line);
      }
    }
  }
  check_not_collinear(pairs, true, origin);
  check_not_collinear(pairs, false, origin);

  // Kabsch / Umeyama (no scale): R = U diag(1, 1, det(U V^T)) V^T of H = sum (r - r̄)(c - c̄)^T,
  // the -1 on the smallest singular value's column.
  const Fit f = fit_pairs(pairs, {}, +1.0, false);

  Calibration c;
  c.scan_to_robot.linear() = f.r;
  c.scan_to_robot.translation() = f.t;
  double ss = 0;
  for (const auto& p : pairs) {
    const double e = (c.scan_to_robot * p.cloud - p.robot).norm();
    c.residuals_mm.push_back(e);
    c.lines.push_back(p.line);
    ss += e * e;
  }
  c.rms_mm = std::sqrt(ss / static_cast<double>(n));
  c.median_mm = median_of(c.residuals_mm);
  c.max_mm = *std::max_element(c.residuals_mm.begin(), c.residuals_mm.end());
  for (std::size_t i = 0; i < n; ++i)
    if (c.residuals_mm[i] > 3.0 * c.median_mm && c.residuals_mm[i] > kFlagFloorMm) c.flagged.push_back(static_cast<int>(i));
  return c;
}

CalibrationCheck check_calibration(const std::vector<PointPair>& pairs, const Calibration& c, double max_rms_mm) {
  CalibrationCheck k;
  const std::size_t n = pairs.size();
  if (n < 3 || c.residuals_mm.size() != n) throw Error("check_calibration: the calibration is not of these pairs");
  const Fit sim = fit_pairs(pairs, {}, +1.0, true);
  k.similarity_scale = sim.scale;
  k.similarity_rms_mm = rms_of(sim, pairs, {});
  const Fit mirror = fit_pairs(pairs, {}, -1.0, false);
  k.reflection_rms_mm = rms_of(mirror, pairs, {});
  const bool over = !(c.rms_mm <= max_rms_mm);
  // A flagged pair refuses only when it is also farther off than the limit: with 10 pairs and
  // 0.03 mm Gaussian noise one pair at 0.1 mm is often 3x the median (measured: RMS 0.047 mm, one
  // pair 0.095 mm), harmless against a +-2 mm depth of focus.
  std::vector<int> bad_flags;
  for (const int i : c.flagged)
    if (c.residuals_mm[static_cast<std::size_t>(i)] > max_rms_mm) bad_flags.push_back(i);
  if (!over && bad_flags.empty()) return k;
  k.ok = false;

  if (!over) {
    // Within the limit, but some pairs stand out from the rest and are off by more than it: name them.
    std::string names;
    for (const int i : bad_flags)
      names += fmt::format("{}{} is {} mm off", names.empty() ? "" : ", ", pair_name(pairs, static_cast<std::size_t>(i)),
                           mm(c.residuals_mm[static_cast<std::size_t>(i)]));
    k.problem = fmt::format("calibration RMS {} mm is within the limit {} mm, but {} pair(s) are off by more than the limit "
                            "and by more than 3x the median residual {} mm: {}: mistyped or mis-picked?",
                            mm(c.rms_mm), mm(max_rms_mm), bad_flags.size(), mm(c.median_mm), names);
    return k;
  }
  const std::string head = fmt::format("calibration RMS {} mm is above the limit {} mm", mm(c.rms_mm), mm(max_rms_mm));

  // (a) Units: the pairs fit far better with a scale, and the scale is a unit ratio.
  struct UnitRatio {
    double scale;
    const char* what;
  };
  static constexpr UnitRatio kRatios[] = {{1000.0, "the scan side looks like metres"},
                                          {0.001, "the robot side looks like metres"},
                                          {25.4, "the scan side looks like inches"},
                                          {1.0 / 25.4, "the robot side looks like inches"}};
  if (k.similarity_rms_mm < c.rms_mm / 5) {
    for (const UnitRatio& u : kRatios) {
      if (std::abs(k.similarity_scale / u.scale - 1) >= 0.02) continue;
      const bool scan_side = u.scale > 1;
      std::string fix = scan_side ? "give the scan columns in mm, or say their unit with --units"
                                  : "give the robot columns in mm";
      if (c.scan_units != "mm") fix += fmt::format(" (the scan columns were scaled from {} by --units: is that their unit?)", c.scan_units);
      k.problem = fmt::format("{}: {} (best-fit scale {:.4g}, which fits with RMS {} mm): {}", head, u.what,
                              k.similarity_scale, mm(k.similarity_rms_mm), fix);
      return k;
    }
  }

  // (b) A mirrored frame: an improper fit (a reflection) explains the pairs, a rotation cannot.
  Eigen::Vector3d cm = Eigen::Vector3d::Zero();
  for (const auto& p : pairs) cm += p.cloud;
  cm /= static_cast<double>(n);
  double spread = 0;
  for (const auto& p : pairs) spread += (p.cloud - cm).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(n));
  if (k.reflection_rms_mm < c.rms_mm / 5 && k.reflection_rms_mm < 0.01 * spread) {
    k.problem = fmt::format("{}: the scan frame looks mirrored (a reflection fits with RMS {} mm): one scan axis is "
                            "flipped (a left-handed export?); a robot cannot undo a mirror",
                            head, mm(k.reflection_rms_mm));
    return k;
  }

  // (c) A few bad pairs: take the worst out (at most 3, keeping 4) until the rest fit the limit.
  std::vector<char> skip(n, 0);
  std::vector<std::size_t> removed;
  std::vector<double> residual = c.residuals_mm;
  Fit rest;
  double rest_rms = c.rms_mm;
  while (removed.size() < 3 && n - removed.size() > 4 && rest_rms > max_rms_mm) {
    std::size_t worst = n;
    for (std::size_t i = 0; i < n; ++i)
      if (!skip[i] && (worst == n || residual[i] > residual[worst])) worst = i;
    skip[worst] = 1;
    removed.push_back(worst);
    rest = fit_pairs(pairs, skip, +1.0, false);
    rest_rms = rms_of(rest, pairs, skip);
    for (std::size_t i = 0; i < n; ++i) residual[i] = (rest.apply(pairs[i].cloud) - pairs[i].robot).norm();
  }
  if (!removed.empty() && rest_rms <= max_rms_mm) {
    std::string names;
    for (std::size_t j = 0; j < removed.size(); ++j)
      names += fmt::format("{}{} is {} mm off", j == 0 ? "" : j + 1 == removed.size() ? " and " : ", ",
                           pair_name(pairs, removed[j]), mm(residual[removed[j]]));
    k.problem = fmt::format("{}: {} (the other {} pairs fit with RMS {} mm): mistyped or mis-picked?", head, names,
                            n - removed.size(), mm(rest_rms));
    return k;
  }
  // No few pairs explain it: the worst residuals of the full fit.
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return c.residuals_mm[a] > c.residuals_mm[b]; });
  std::string names;
  for (std::size_t j = 0; j < std::min<std::size_t>(3, n); ++j)
    names += fmt::format("{}{} {} mm", j ? ", " : "", pair_name(pairs, order[j]), mm(c.residuals_mm[order[j]]));
  k.problem = fmt::format("{}: the misfit is spread over the pairs (median residual {} mm; worst {}): noisy or "
                          "inconsistent pairs (the part moved, a wrong TCP, frames mixed up)?",
                          head, mm(c.median_mm), names);
  return k;
}

std::string calibration_to_yaml(const Calibration& c) {
  const Eigen::Matrix4d m = c.scan_to_robot.matrix();
  std::string s =
      "# cleanpath calibration: M (paper eq. 12) maps a point of the scan frame to the robot base frame, mm\n"
      "# p_robot = M * p_scan; rows of the 4x4 matrix\n"
      "scan_to_robot:\n";
  for (int i = 0; i < 4; ++i) s += fmt::format("  - [{}, {}, {}, {}]\n", m(i, 0), m(i, 1), m(i, 2), m(i, 3));
  s += fmt::format("rms_mm: {}\nmax_residual_mm: {}\nmedian_mm: {}\npairs: {}\n", c.rms_mm, c.max_mm, c.median_mm,
                   c.residuals_mm.size());
  s += fmt::format("# unit the pairs' scan columns were given in (scaled to mm before the fit)\nscan_units: {}\nresiduals_mm: [",
                   c.scan_units);
  for (std::size_t i = 0; i < c.residuals_mm.size(); ++i) s += fmt::format("{}{}", i ? ", " : "", c.residuals_mm[i]);
  s += "]\nlines: [";
  for (std::size_t i = 0; i < c.lines.size(); ++i) s += fmt::format("{}{}", i ? ", " : "", c.lines[i]);
  s += "]\n# pairs (1-based) whose residual is above 3x the median: check those points\nflagged_pairs: [";
  for (std::size_t i = 0; i < c.flagged.size(); ++i) s += fmt::format("{}{}", i ? ", " : "", c.flagged[i] + 1);
  s += "]\n";
  return s;
}

Eigen::Isometry3d parse_matrix4(const std::vector<double>& v, const std::string& origin) {
  const std::string o = origin.empty() ? std::string("calibration matrix") : origin;
  if (v.size() != 16) throw Error(o, fmt::format("a 4x4 matrix needs 16 numbers (row-major), got {}", v.size()));
  for (std::size_t i = 0; i < 16; ++i)
    if (!std::isfinite(v[i])) throw Error(o, fmt::format("matrix entry {} (row {}, column {}) is not finite", i + 1, i / 4 + 1, i % 4 + 1));
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) m(i, j) = v[static_cast<std::size_t>(4 * i + j)];
  if (std::abs(m(3, 0)) > 1e-9 || std::abs(m(3, 1)) > 1e-9 || std::abs(m(3, 2)) > 1e-9 || std::abs(m(3, 3) - 1) > 1e-9)
    throw Error(o, fmt::format("the bottom row must be 0 0 0 1, got {} {} {} {}", m(3, 0), m(3, 1), m(3, 2), m(3, 3)));
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double dev = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(dev <= kOrthonormalTolerance))
    throw Error(o, fmt::format("the rotation part is not orthonormal (max |R^T R - I| = {:.3g}, limit {:.0e}): "
                               "not a rigid transform (scaled or sheared?)",
                               dev, kOrthonormalTolerance));
  if (r.determinant() <= 0)
    throw Error(o, fmt::format("the rotation part has determinant {:.6f}: a reflection, not a rotation (mirrored axes?)",
                               r.determinant()));
  const Eigen::Vector3d shift = m.topRightCorner<3, 1>();
  if (!(shift.cwiseAbs().maxCoeff() <= kMaxCoordinateMm))
    throw Error(o, fmt::format("the translation ({}, {}, {}) mm is beyond {} km: not a robot cell (mistyped, or not mm?)",
                               shift.x(), shift.y(), shift.z(), kMaxCoordinateMm / 1e6));
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = nearest_rotation(r);
  t.translation() = shift;
  return t;
}

CalibrationFile read_calibration_file(const fs::path& yaml) {
  std::error_code ec;
  if (!fs::is_regular_file(yaml, ec)) throw Error(yaml, "calibration file not found");
  const MappedFile file(yaml);
  const std::string text(file.view());
  check_yaml_keys(text, yaml);  // two scan_to_robot (or a second document): yaml-cpp would keep one silently
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(yaml, "not valid YAML: " + e.msg, Location::line(static_cast<std::uint64_t>(e.mark.line + 1)));
  }
  if (!root.IsMap() || !root["scan_to_robot"])
    throw Error(yaml, "no 'scan_to_robot' matrix (4 rows of 4 numbers; see cleanpath calibrate)");
  const YAML::Node m = root["scan_to_robot"];
  const auto mark = [&](const YAML::Node& n) { return Location::line(static_cast<std::uint64_t>(n.Mark().line + 1)); };
  std::vector<double> v;
  const auto number = [&](const YAML::Node& n) {
    if (!n.IsScalar()) throw Error(yaml, "scan_to_robot: expected a number", mark(n));
    try {
      v.push_back(n.as<double>());
    } catch (const YAML::Exception&) {
      throw Error(yaml, fmt::format("scan_to_robot: '{}' is not a number", n.Scalar()), mark(n));
    }
  };
  if (!m.IsSequence()) throw Error(yaml, "scan_to_robot: expected 4 lists of 4 numbers", mark(m));
  if (m.size() == 4 && m[0].IsSequence()) {
    for (const auto& row : m) {
      if (!row.IsSequence() || row.size() != 4) throw Error(yaml, "scan_to_robot: each row must be a list of 4 numbers", mark(row));
      for (const auto& x : row) number(x);
    }
  } else {
    for (const auto& x : m) number(x);
  }
  CalibrationFile out;
  out.scan_to_robot = parse_matrix4(v, yaml.string());
  // The recorded quality (cleanpath calibrate since issue 14; older and hand-written files may lack it).
  const auto quality = [&](const char* key, double lo) -> std::optional<double> {
    const YAML::Node q = root[key];
    if (!q || q.IsNull()) return std::nullopt;
    double x = 0;
    bool is_number = q.IsScalar();
    if (is_number) {
      try {
        x = q.as<double>();
      } catch (const YAML::Exception&) {
        is_number = false;
      }
    }
    if (!is_number) throw Error(yaml, fmt::format("{}: expected a number", key), mark(q));
    if (!std::isfinite(x) || x < lo) throw Error(yaml, fmt::format("{}: must be a finite number >= {}, got {}", key, lo, q.Scalar()), mark(q));
    return x;
  };
  out.rms_mm = quality("rms_mm", 0.0);
  out.max_residual_mm = quality("max_residual_mm", 0.0);
  if (const auto p = quality("pairs", 3.0)) {
    if (*p != std::floor(*p) || *p > 1e15) throw Error(yaml, fmt::format("pairs: expected a whole number, got {}", *p), mark(root["pairs"]));
    out.pairs = static_cast<std::uint64_t>(*p);
  }
  return out;
}

Eigen::Isometry3d read_calibration(const fs::path& yaml) { return read_calibration_file(yaml).scan_to_robot; }

}  // namespace cleanpath
