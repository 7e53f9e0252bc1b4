#include "cleanpath/job/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <charconv>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/core/yaml_keys.hpp"
#include "cleanpath/post/program.hpp"
#include "cleanpath/robot/calibration.hpp"
#include "cleanpath/robot/placement.hpp"
#include "cleanpath/robot/kinematics.hpp"

namespace cleanpath {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Context of one value being set: where it came from, for error messages.
struct Ctx {
  std::string origin;  // file name, or "--set"
  std::string key;
  /// One line, whatever the key or value held (a newline in a YAML key or value is shown as \n).
  [[noreturn]] void bad(const std::string& what) const {
    throw Error(origin, printable(what), Location::at_key(printable(key)));
  }
};

// The physical range of a numeric key (issue 15): values outside it are refused when the job loads,
// naming the key, the value and the range, so no stage, program or controller ever sees them.
struct Range {
  double lo, hi;
  const char* unit = "";
  bool lo_open = false, hi_open = false;  ///< (lo, ...] / [..., hi)
};
std::string range_text(const Range& r) {
  std::string s = fmt::format("{}{}, {}{}", r.lo_open ? "(" : "[", r.lo, r.hi, r.hi_open ? ")" : "]");
  if (*r.unit) s += fmt::format(" {}", r.unit);
  return s;
}
bool inside(double v, const Range& r) {
  return (r.lo_open ? v > r.lo : v >= r.lo) && (r.hi_open ? v < r.hi : v <= r.hi);
}
[[noreturn]] void out_of_range(const Ctx& c, const std::string& value, const Range& r) {
  c.bad(fmt::format("{} = {} is out of range {}", c.key, value, range_text(r)));
}

template <typename T>
T as(const YAML::Node& n, const Ctx& c, const char* type) {
  if (n.IsNull()) c.bad(fmt::format("{} has no value (expected {})", c.key, type));
  if (!n.IsScalar()) c.bad(fmt::format("expected {}, got a {}", type, n.IsSequence() ? "list" : "map"));
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    c.bad(fmt::format("expected {}, got '{}'", type, n.Scalar()));
  }
}
double as_double(const YAML::Node& n, const Ctx& c) {
  const double v = as<double>(n, c, "a number");
  if (!std::isfinite(v)) c.bad(fmt::format("expected a finite number, got '{}'", n.Scalar()));
  return v;
}
double number(const YAML::Node& n, const Ctx& c, const Range& r) {
  const double v = as_double(n, c);
  if (!inside(v, r)) out_of_range(c, fmt::format("{}", v), r);
  return v;
}
/// An integer in [lo, hi], parsed without overflow: a value beyond the int range is out of range,
/// never wrapped; 1e3 is 1000, 2.5 is not an integer.
int integer(const YAML::Node& n, const Ctx& c, int lo, int hi, const char* unit = "") {
  const Range r{double(lo), double(hi), unit};
  if (n.IsNull()) c.bad(fmt::format("{} has no value (expected an integer)", c.key));
  if (!n.IsScalar()) c.bad(fmt::format("expected an integer, got a {}", n.IsSequence() ? "list" : "map"));
  const std::string& s = n.Scalar();
  long long v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec == std::errc::result_out_of_range) out_of_range(c, s, r);
  if (ec != std::errc{} || ptr != s.data() + s.size()) {
    double d = 0;
    try {
      d = n.as<double>();
    } catch (const YAML::Exception&) {
      c.bad(fmt::format("expected an integer, got '{}'", s));
    }
    if (std::isnan(d) || (std::isfinite(d) && d != std::floor(d)))
      c.bad(fmt::format("expected an integer, got '{}'", s));
    if (!(d >= lo && d <= hi)) out_of_range(c, s, r);
    v = static_cast<long long>(d);
  }
  if (v < lo || v > hi) out_of_range(c, s, r);
  return static_cast<int>(v);
}
bool as_bool(const YAML::Node& n, const Ctx& c) { return as<bool>(n, c, "true or false"); }
std::string as_string(const YAML::Node& n, const Ctx& c) { return as<std::string>(n, c, "text"); }
Eigen::Vector3d as_vec3(const YAML::Node& n, const Ctx& c, const Range& r) {
  if (!n.IsSequence() || n.size() != 3) c.bad("expected a list of three numbers [x, y, z]");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v[i] = number(n[i], c, r);
  return v;
}
template <typename E>
E as_enum(const YAML::Node& n, const Ctx& c, std::initializer_list<std::pair<const char*, E>> options) {
  const std::string s = as_string(n, c);
  std::string names;
  for (const auto& [name, value] : options) {
    if (s == name) return value;
    names += (names.empty() ? "" : ", ") + std::string(name);
  }
  c.bad(fmt::format("'{}' is not one of {}", s, names));
}
/// A YAML double-quoted string: a path with a quote, backslash or newline prints and reads back.
std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') out += std::string("\\") + ch;
    else if (ch == '\n') out += "\\n";
    else if (u < 0x20 || u == 0x7f) out += fmt::format("\\x{:02x}", u);
    else out += ch;
  }
  return out + "\"";
}
std::string num(double v) { return fmt::format("{}", v); }
std::string axis_spec_to_string(const AlignParams& a) {
  switch (a.mode) {
    case AxisMode::automatic: return "auto";
    case AxisMode::paper: return "paper";
    case AxisMode::x: return "x";
    case AxisMode::y: return "y";
    case AxisMode::z: return "z";
    case AxisMode::given:
      return fmt::format("\"{},{},{}\"", a.given_axis.x(), a.given_axis.y(), a.given_axis.z());
  }
  return "auto";
}
/// A controller identifier: a letter, then up to 31 letters, digits or _.
bool is_name(const std::string& s) {
  return !s.empty() && s.size() <= 32 && std::isalpha(static_cast<unsigned char>(s[0])) &&
         std::all_of(s.begin(), s.end(), [](char ch) {
           return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_';
         });
}
std::string vec(const Eigen::Vector3d& v) { return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z()); }

/// A voxel leaf: 0 (off) or [0.01, 100] mm.
double leaf(const YAML::Node& n, const Ctx& c) {
  const double v = as_double(n, c);
  if (v != 0 && !inside(v, {0.01, 100}))
    c.bad(fmt::format("{} = {} is out of range: 0 (off) or [0.01, 100] mm", c.key, v));
  return v;
}

struct KeyDef {
  std::string name;
  std::string doc;  ///< what it does, with its allowed range and why
  std::function<void(JobConfig&, const YAML::Node&, const Ctx&)> set;
  std::function<std::string(const JobConfig&)> get;
};

const std::vector<KeyDef>& keys() {
  static const std::vector<KeyDef> k = {
      // ---- scan: the part a robot cell can clean ----
      {"scan.min_size_mm", "smallest part (mm, the largest side of the scan's bounding box): a scan below it is refused "
       "before any stage, with the --units that would fit (a part in metres read as mm); [1, 100000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.part_size.min_mm = number(n, c, {1, 100000, "mm"}); },
       [](const JobConfig& j) { return num(j.part_size.min_mm); }},
      {"scan.max_size_mm", "largest part (mm, the largest side of the bounding box after outlier removal): refused "
       "before align, with the --units that would fit (a mm scan read with --units m is 1000 times too large; an "
       "IRB 6700 reaches 2.6 m, a turntable cell cleans at most ~2 x that); [1, 100000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.part_size.max_mm = number(n, c, {1, 100000, "mm"}); },
       [](const JobConfig& j) { return num(j.part_size.max_mm); }},
      // ---- preprocess (paper 2.1.2) ----
      {"preprocess.voxel_mm", "voxel grid leaf size, all axes (mm); 0 disables the voxel filter; 0 or [0.01, 100] mm (a scanner's point "
       "spacing is 0.05-5 mm; a 100 mm leaf leaves a few points on a radome)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.preprocess.voxel.leaf_mm = Eigen::Vector3d::Constant(leaf(n, c));
       },
       [](const JobConfig& j) { return num(j.preprocess.voxel.leaf_mm.x()); }},
      {"preprocess.voxel_xyz_mm", "per-axis leaf size [x, y, z] (mm); overrides voxel_mm when given; each 0 or [0.01, 100] mm as voxel_mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) return;
         if (!n.IsSequence() || n.size() != 3) c.bad("expected a list of three numbers [x, y, z]");
         Eigen::Vector3d v;
         for (int i = 0; i < 3; ++i) v[i] = leaf(n[static_cast<std::size_t>(i)], c);
         j.preprocess.voxel.leaf_mm = v;
       },
       [](const JobConfig& j) {
         const auto& l = j.preprocess.voxel.leaf_mm;
         return (l.x() == l.y() && l.y() == l.z()) ? std::string("null") : vec(l);
       }},
      {"preprocess.sor", "statistical outlier removal on/off",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.preprocess.sor.enabled = as_bool(n, c); },
       [](const JobConfig& j) { return std::string(j.preprocess.sor.enabled ? "true" : "false"); }},
      {"preprocess.sor_k", "neighbours per point for outlier removal (paper: 50); [1, 500] (more only costs time: the mean "
       "distance to 500 neighbours is already a regional, not a local, measure)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.preprocess.sor.k = integer(n, c, 1, 500); },
       [](const JobConfig& j) { return num(j.preprocess.sor.k); }},
      {"preprocess.sor_std", "threshold T = mu + sor_std * sigma (paper eq. 4 text: 1); [0, 10] (beyond 10 sigma nothing is removed)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.preprocess.sor.std_mul = number(n, c, {0, 10}); },
       [](const JobConfig& j) { return num(j.preprocess.sor.std_mul); }},
      {"preprocess.outer_skin", "hollow shells (issue 17): keep only the outer skin, the surface the laser sees from outside, "
       "removing an inner skin, the rim face and whatever lies inside the shell or below its base plane (a stand); auto (when "
       "a second sheet is found, up to 60 mm inside the outer one), on, off",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.outer_skin.mode = as_enum<OuterSkinMode>(
             n, c, {{"auto", OuterSkinMode::automatic}, {"on", OuterSkinMode::on}, {"off", OuterSkinMode::off}});
       },
       [](const JobConfig& j) { return outer_skin_mode_name(j.outer_skin.mode); }},
      // ---- align (paper 2.1.3) ----
      {"align.axis", "symmetry axis: auto (fit a surface of revolution), paper (PCA, eqs. 5-11), x, y, z, or \"ax,ay,az\"",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         const std::string s = as_string(n, c);
         try {
           j.align = parse_axis_spec(s, j.align);
         } catch (const Error& e) {
           c.bad(e.message());
         }
       },
       [](const JobConfig& j) { return axis_spec_to_string(j.align); }},
      {"align.azimuth_ref", "direction [x, y, z] in the scan frame that defines azimuth zero (null: scan X); components in [-1e6, 1e6], "
       "not all 0",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) {
           j.align.azimuth_ref.reset();
           return;
         }
         const Eigen::Vector3d v = as_vec3(n, c, {-1e6, 1e6});
         if (v.norm() < 1e-9) c.bad("must not be the zero vector");
         j.align.azimuth_ref = v;
       },
       [](const JobConfig& j) { return j.align.azimuth_ref ? vec(*j.align.azimuth_ref) : std::string("null"); }},
      // ---- segment (paper 2.2) ----
      {"segment.layering", "height layers: focus (each ring where its line, in focus and within the incidence limit along the "
       "measured meridian, reaches the previous one's by segment.seam_mm; rings shrink to the apex), adaptive (equal slant "
       "height h along the surface) or paper (dh = h cos theta)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.segment.layering = as_enum<Layering>(
             n, c, {{"focus", Layering::focus}, {"adaptive", Layering::adaptive}, {"paper", Layering::paper}});
       },
       [](const JobConfig& j) { return layering_name(j.segment.layering); }},
      {"segment.seam_mm", "focus layering: how far neighbouring rings' lines overlap along the meridian (mm), for the error of "
       "a ring's placement (the surface model's standoff and the profile's bin); [0, 50] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.segment.seam_mm = number(n, c, {0, 50, "mm"}); },
       [](const JobConfig& j) { return num(j.segment.seam_mm); }},
      {"segment.h_mm", "laser cleaning range h: slant height of a layer (mm); [10, 1000] mm (a galvo head's line is 10-500 mm)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.segment.h_mm = number(n, c, {10, 1000, "mm"}); },
       [](const JobConfig& j) { return num(j.segment.h_mm); }},
      {"segment.theta_deg", "paper layering angle theta (degrees; paper experiment 36.87); [0, 80] degrees (dh = h cos theta: 80 already "
       "cuts layers 6 times thinner than h)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.segment.theta_rad = number(n, c, {0, 80, "degrees"}) * kDeg;
       },
       [](const JobConfig& j) { return num(std::round(j.segment.theta_rad / kDeg * 1e9) / 1e9); }},
      {"segment.overlap", "overlap between neighbouring bands and sectors, fraction of h and of w; [0, 0.9] (0.9 already cleans every "
       "spot 10 times; towards 1 the step between layers goes to 0)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.segment.overlap = number(n, c, {0, 0.9});
       },
       [](const JobConfig& j) { return num(j.segment.overlap); }},
      {"segment.pixel_mm", "projection image resolution (mm per pixel); [0.01, 10] mm and at most a quarter of the layer and sector "
       "step (h and w times 1 - overlap)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.segment.pixel_mm = number(n, c, {0.01, 10, "mm"}); },
       [](const JobConfig& j) { return num(j.segment.pixel_mm); }},
      {"segment.w_mm", "horizontal cleaning range w: arc length of a sector (mm); [10, 1000] mm as h",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.segment.w_mm = number(n, c, {10, 1000, "mm"}); },
       [](const JobConfig& j) { return num(j.segment.w_mm); }},
      {"segment.min_points", "slices with fewer points are merged with a neighbour; [1, 100000]",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.segment.min_points = integer(n, c, 1, 100000); },
       [](const JobConfig& j) { return num(j.segment.min_points); }},
      {"segment.labelling", "how points get their sector: projection (the paper's label image) or polar (atan2)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.segment.labelling = as_enum<Labelling>(n, c, {{"projection", Labelling::projection}, {"polar", Labelling::polar}});
       },
       [](const JobConfig& j) { return std::string(j.segment.labelling == Labelling::polar ? "polar" : "projection"); }},
      // ---- plan (paper 2.3) ----
      {"plan.mode", "continuous (galvo line swept along each layer) or step (stop and dwell at each cleaning point)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.process.mode = as_enum<CleaningMode>(n, c, {{"continuous", CleaningMode::continuous}, {"step", CleaningMode::step}});
       },
       [](const JobConfig& j) { return cleaning_mode_name(j.plan.process.mode); }},
      {"plan.pattern", "serpentine (layer k one way, k+1 back) or one_way",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.pattern = as_enum<Pattern>(n, c, {{"serpentine", Pattern::serpentine}, {"one_way", Pattern::one_way}});
       },
       [](const JobConfig& j) { return pattern_name(j.plan.pattern); }},
      {"plan.order", "layer order: base_to_apex or apex_to_base",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.order = as_enum<LayerOrder>(n, c, {{"base_to_apex", LayerOrder::base_to_apex}, {"apex_to_base", LayerOrder::apex_to_base}});
       },
       [](const JobConfig& j) { return layer_order_name(j.plan.order); }},
      {"plan.normal_k", "neighbours of the normal's plane fit (paper eq. 14: 30); [3, 500] (a plane needs 3; 500 points span a "
       "patch of several cm at scanner densities)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.points.normal_k = static_cast<std::size_t>(integer(n, c, 3, 500)); },
       [](const JobConfig& j) { return num(static_cast<double>(j.plan.points.normal_k)); }},
      {"plan.normal_method", "cleaning-point normals: quadric (fit with curvature, default) or pca (paper eqs. 14-17)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.points.normal_method = as_enum<NormalMethod>(n, c, {{"quadric", NormalMethod::quadric}, {"pca", NormalMethod::pca}});
       },
       [](const JobConfig& j) { return std::string(j.plan.points.normal_method == NormalMethod::pca ? "pca" : "quadric"); }},
      {"plan.project_to_surface", "move each slice centroid (eq. 13, inside the shell) onto the local surface",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.points.project_to_surface = as_bool(n, c); },
       [](const JobConfig& j) { return std::string(j.plan.points.project_to_surface ? "true" : "false"); }},
      {"plan.travel_speed_mm_s", "TCP speed of laser-off moves: approach, retract, step-mode moves (mm/s); [1, 5000] mm/s (5000: RAPID's vmax)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.travel_speed_mm_s = number(n, c, {1, 5000, "mm/s"}); },
       [](const JobConfig& j) { return num(j.plan.travel_speed_mm_s); }},
      {"plan.transition_speed_factor", "layer transitions run at this fraction of the travel speed; [0.01, 1], and at least 1 mm/s with "
       "plan.travel_speed_mm_s",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.transition_speed_factor = number(n, c, {0.01, 1});
       },
       [](const JobConfig& j) { return num(j.plan.transition_speed_factor); }},
      {"plan.approach_mm", "approach and retract distance along the tool axis (mm); [0, 1000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.approach_mm = number(n, c, {0, 1000, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.approach_mm); }},
      {"plan.chord_tol_mm", "largest deviation of a straight move from the planned curve (mm); [0.01, 10] mm (below 0.01 mm is under "
       "the robot's repeatability, above 10 mm far outside the depth of focus)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.chord_tol_mm = number(n, c, {0.01, 10, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.chord_tol_mm); }},
      {"plan.max_step_mm", "largest distance between consecutive targets (mm); [1, 1000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.max_step_mm = number(n, c, {1, 1000, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.max_step_mm); }},
      {"plan.station_spacing_mm", "largest distance between surface stations the path is fitted through (mm); [1, 1000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.station_spacing_mm = number(n, c, {1, 1000, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.station_spacing_mm); }},
      {"plan.unscanned", "over surface the scan did not measure: skip (laser off there; rings become arcs over the "
                         "scanned side), refuse (the safety gate refuses laser over it: exit 3) or revolve (clean it over "
                         "the fitted surface of revolution, marked unmeasured)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.unscanned = as_enum<UnscannedPolicy>(
             n, c, {{"skip", UnscannedPolicy::skip}, {"refuse", UnscannedPolicy::refuse}, {"revolve", UnscannedPolicy::revolve}});
       },
       [](const JobConfig& j) { return unscanned_name(j.plan.unscanned); }},
      {"plan.bridge_gap_mm", "scan holes up to this size are bridged by the surface model and cleaned; larger unscanned "
                             "areas follow plan.unscanned (mm); [0, 10000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.bridge_gap_mm = number(n, c, {0, 10000, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.bridge_gap_mm); }},
      {"plan.touch_up", "after verification, clean the uncovered patches by a touch-up pass (short arcs, laser on only over "
                        "them), planned and verified with the rest: true or false",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.touch_up = as_bool(n, c); },
       [](const JobConfig& j) { return std::string(j.plan.touch_up ? "true" : "false"); }},
      {"plan.touch_up_min_mm2", "uncovered patches smaller than this are not touched up (they are reported); [0, 1e6] mm2",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.touch_up_min_mm2 = number(n, c, {0, 1e6, "mm2"}); },
       [](const JobConfig& j) { return num(j.plan.touch_up_min_mm2); }},
      {"plan.touch_up_rounds", "at most this many touch-up rounds, each over the patches the last one left (a round that does "
                               "not raise the coverage is dropped and ends it); [1, 10]",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.touch_up_rounds = static_cast<int>(integer(n, c, 1, 10)); },
       [](const JobConfig& j) { return num(static_cast<double>(j.plan.touch_up_rounds)); }},
      // ---- tool ----
      {"tool.focal_mm", "focal distance L from the laser head to the surface (paper eq. 18, mm); [10, 2000] mm (f-theta lenses of "
       "cleaning heads: 100-1000 mm)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.focal_mm = number(n, c, {10, 2000, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.focal_mm); }},
      // ---- tool (beyond focal_mm) ----
      {"tool.tcp_mm", "TCP (the laser focal point) in the flange frame [x, y, z] (mm); null: head_length_mm + focal_mm along the "
       "beam axis; each in [-5000, 5000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) {
           j.tool.tcp_mm.reset();
           return;
         }
         j.tool.tcp_mm = as_vec3(n, c, {-5000, 5000, "mm"});
       },
       [](const JobConfig& j) { return j.tool.tcp_mm ? vec(*j.tool.tcp_mm) : std::string("null"); }},
      {"tool.tcp", "a measured 6-DOF TCP in the flange frame [x, y, z, qw, qx, qy, qz] (mm; the quaternion turns the flange frame "
       "into the tool frame, whose z is the beam towards the focal point; normalised when read); overrides tool.tcp_mm and "
       "tool.mount_tilt_deg; null: those two",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) {
           j.tool.tcp.reset();
           return;
         }
         if (!n.IsSequence() || n.size() != 7) c.bad("expected [x, y, z, qw, qx, qy, qz]");
         std::array<double, 7> t{};
         for (std::size_t i = 0; i < 3; ++i) t[i] = number(n[i], c, {-5000, 5000, "mm"});
         for (std::size_t i = 3; i < 7; ++i) t[i] = number(n[i], c, {-1, 1});
         const double norm = std::sqrt(t[3] * t[3] + t[4] * t[4] + t[5] * t[5] + t[6] * t[6]);
         if (std::abs(norm - 1) > 1e-3)
           c.bad(fmt::format("the quaternion [{}, {}, {}, {}] has norm {:.6f}, not 1 (give qw, qx, qy, qz of a rotation)", t[3],
                             t[4], t[5], t[6], norm));
         for (std::size_t i = 3; i < 7; ++i) t[i] /= norm;
         j.tool.tcp = t;
       },
       [](const JobConfig& j) {
         if (!j.tool.tcp) return std::string("null");
         const auto& t = *j.tool.tcp;
         return fmt::format("[{}, {}, {}, {}, {}, {}, {}]", t[0], t[1], t[2], t[3], t[4], t[5], t[6]);
       }},
      {"tool.mount_tilt_deg", "the laser head's beam axis turned from the flange z about the flange y (degrees); keeps the wrist out of its "
       "singularity on steep tool axes; (-90, 90) degrees",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.tool.mount_tilt_deg = number(n, c, {-90, 90, "degrees", true, true});
       },
       [](const JobConfig& j) { return num(j.tool.mount_tilt_deg); }},
      {"tool.mass_kg", "laser head mass (kg), for the controller's tool data; [0.1, 300] kg (the IRB 6700 carries 150-300 kg)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.tool.mass_kg = number(n, c, {0.1, 300, "kg"}); },
       [](const JobConfig& j) { return num(j.tool.mass_kg); }},
      {"tool.head_radius_mm", "laser head body: radius of the cylinder checked for clearance (mm); [1, 1000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.tool.head_radius_mm = number(n, c, {1, 1000, "mm"}); },
       [](const JobConfig& j) { return num(j.tool.head_radius_mm); }},
      {"tool.head_length_mm", "laser head body: length from the beam exit back to the flange (mm); [1, 3000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.tool.head_length_mm = number(n, c, {1, 3000, "mm"}); },
       [](const JobConfig& j) { return num(j.tool.head_length_mm); }},
      // ---- laser (paper Table 1) ----
      {"laser.spot_mm", "beam (spot) diameter at focus (mm; Table 1: 0.34); [0.01, 10] mm (cleaning lasers: 0.05-5 mm)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.process.laser.spot_mm = number(n, c, {0.01, 10, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.process.laser.spot_mm); }},
      {"laser.rep_rate_khz", "pulse repetition rate (kHz; Table 1: 20-50); [1, 10000] kHz (pulsed cleaning sources: 1 kHz-4 MHz)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.process.laser.rep_rate_khz = number(n, c, {1, 10000, "kHz"}); },
       [](const JobConfig& j) { return num(j.plan.process.laser.rep_rate_khz); }},
      {"laser.pulse_ns", "pulse width (ns; Table 1: 100); [0.001, 1000000] ns (picosecond to millisecond pulses)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.process.laser.pulse_ns = number(n, c, {0.001, 1e6, "ns"}); },
       [](const JobConfig& j) { return num(j.plan.process.laser.pulse_ns); }},
      {"laser.pulse_mj", "single pulse energy (mJ; Table 1: at most 50; the default 20 mJ at 50 kHz is the 1000 W source's full power), "
       "capped by power / rep rate; [0.0001, 1000] mJ",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.process.laser.pulse_mj = number(n, c, {0.0001, 1000, "mJ"}); },
       [](const JobConfig& j) { return num(j.plan.process.laser.pulse_mj); }},
      {"laser.power_w", "maximum mean power of the source (W; section 3: 1000); [1, 50000] W (cleaning sources: 20 W-6 kW)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.process.laser.power_w = number(n, c, {1, 50000, "W"}); },
       [](const JobConfig& j) { return num(j.plan.process.laser.power_w); }},
      {"laser.spot_overlap", "overlap of neighbouring spots along the galvo line; [0, 0.95] (0.95: every point hit 20 times; towards 1 the pitch and "
       "the cleaning speed go to 0)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.process.laser.spot_overlap = number(n, c, {0, 0.95});
       },
       [](const JobConfig& j) { return num(j.plan.process.laser.spot_overlap); }},
      {"laser.line_overlap", "overlap of neighbouring galvo lines; [0, 0.95] (0.95: every point hit 20 times; towards 1 the pitch and "
       "the cleaning speed go to 0)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.process.laser.line_overlap = number(n, c, {0, 0.95});
       },
       [](const JobConfig& j) { return num(j.plan.process.laser.line_overlap); }},
      {"laser.focal_depth_mm", "depth of focus: the surface is cleaned within +- this of the focal point (mm); [0.01, 100] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.plan.process.laser.focal_depth_mm = number(n, c, {0.01, 100, "mm"}); },
       [](const JobConfig& j) { return num(j.plan.process.laser.focal_depth_mm); }},
      {"laser.max_incidence_deg", "largest angle between beam and surface normal that still cleans (degrees); [0.1, 89] degrees (closed: "
       "the printed value, rounded to 1e-9 degrees, stays inside)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.plan.process.laser.max_incidence_rad = number(n, c, {0.1, 89, "degrees"}) * kDeg;
       },
       [](const JobConfig& j) { return num(std::round(j.plan.process.laser.max_incidence_rad / kDeg * 1e9) / 1e9); }},
      // ---- robot (paper 2.3.1 and section 3) ----
      {"robot.model", "robot: IRB6700-200/2.60, IRB6700-235/2.65 or IRB6700-150/3.20",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         const std::string m = as_string(n, c);
         try {
           (void)robot_model(m);
         } catch (const Error& e) {
           c.bad(e.message());
         }
         j.robot.model = m;
       },
       [](const JobConfig& j) { return quoted(j.robot.model); }},
      {"robot.calibration", "scan -> robot base: a calib.yaml from `cleanpath calibrate`, or 16 numbers (4x4 row major, each in [-100000, 100000], translation in mm); null: no robot stage",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) {
           j.robot.scan_to_robot.reset();
           j.robot.calibration_source.clear();
           j.robot.calibration_rms_mm.reset();
           return;
         }
         if (n.IsSequence()) {
           std::vector<double> m;
           for (const auto& x : n) m.push_back(number(x, c, {-1e5, 1e5, "mm"}));  // a cell is metres, not 100 m
           try {
             j.robot.scan_to_robot = parse_matrix4(m, c.origin);
           } catch (const Error& e) {
             c.bad(e.message());
           }
           j.robot.calibration_source = "inline";
           j.robot.calibration_rms_mm.reset();
           return;
         }
         std::filesystem::path f = as_string(n, c);
         if (f.is_relative() && c.origin != "--set") f = std::filesystem::path(c.origin).parent_path() / f;
         try {
           const CalibrationFile cal = read_calibration_file(f);
           j.robot.scan_to_robot = cal.scan_to_robot;
           j.robot.calibration_rms_mm = cal.rms_mm;
         } catch (const Error& e) {
           c.bad(fmt::format("{}: {}", e.file(), e.message()));  // the job file and key, then the calibration file
         }
         j.robot.calibration_source = f.string();
       },
       [](const JobConfig& j) {
         if (!j.robot.scan_to_robot) return std::string("null");
         if (j.robot.calibration_source != "inline") return quoted(j.robot.calibration_source);
         std::string s = "[";
         for (int r = 0; r < 4; ++r)
           for (int col = 0; col < 4; ++col)
             s += fmt::format("{}{}", r + col ? ", " : "", j.robot.scan_to_robot->matrix()(r, col));
         return s + "]";
       }},
      {"robot.placement", "a nominal part placement: a placement.yaml from `cleanpath place` (its part_to_robot, mm), planned "
       "when robot.calibration is null (setting both is an error); every program header, plan.json and the report then say "
       "NOT CALIBRATED; null: none",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.robot.placement.reset();
         j.robot.placement_source.clear();
         if (n.IsNull()) return;
         std::filesystem::path f = as_string(n, c);
         if (f.is_relative() && c.origin != "--set") f = std::filesystem::path(c.origin).parent_path() / f;
         try {
           j.robot.placement = read_placement_file(f);
         } catch (const Error& e) {
           c.bad(fmt::format("{}: {}", e.file(), e.message()));  // the job file and key, then the placement file
         }
         j.robot.placement_source = f.string();
       },
       [](const JobConfig& j) { return j.robot.placement ? quoted(j.robot.placement_source) : std::string("null"); }},
      {"robot.max_joint_step_deg",
       "largest joint change between consecutive targets (degrees); a larger step goes on a laser-off move where one "
       "can take it, the safety gate refuses one on a laser-on move; [0.1, 360] degrees",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.robot.max_joint_step_deg = number(n, c, {0.1, 360, "degrees"}); },
       [](const JobConfig& j) { return num(j.robot.max_joint_step_deg); }},
      {"robot.roll_step_deg", "allowed turns of the tool about its axis, in steps of this (180: the galvo line's half turn only; 0: none); "
       "0 or [1, 360] degrees (each step is a candidate pose tried at every target)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         const double v = as_double(n, c);
         if (v != 0 && !inside(v, {1, 360})) c.bad(fmt::format("{} = {} is out of range: 0 (none) or [1, 360] degrees", c.key, v));
         j.robot.roll_step_deg = v;
       },
       [](const JobConfig& j) { return num(j.robot.roll_step_deg); }},
      {"robot.regions", "angular regions the part is cleaned in (turned between them); 0: as few as the robot's reach allows; [0, 36] "
       "(36: 10 degrees of the part each)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.robot.regions = integer(n, c, 0, 36); },
       [](const JobConfig& j) { return num(j.robot.regions); }},
      {"robot.max_regions", "most regions tried when robot.regions is 0; [1, 36]",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.robot.max_regions = integer(n, c, 1, 36); },
       [](const JobConfig& j) { return num(j.robot.max_regions); }},
      {"robot.turn_time_s", "time to turn the part between two regions, counted in the cell cycle time and the cell "
                            "rate (s; a manual turn by an operator ~120 s); [0, 86400] s",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.robot.turn_time_s = number(n, c, {0, 86400, "s"}); },
       [](const JobConfig& j) { return num(j.robot.turn_time_s); }},
      {"robot.turntable", "a turntable (external axis, turntable.*) turns the part, driven by the programs (else the operator "
       "is asked to turn it)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.robot.turntable = as_bool(n, c); },
       [](const JobConfig& j) { return std::string(j.robot.turntable ? "true" : "false"); }},
      {"robot.home_deg", "home position, joints J1..J6 (degrees, ABB convention): the programs start and end there and go there "
       "before a manual turn and where the arm configuration changes; inside the robot's joint limits",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (!n.IsSequence() || n.size() != 6) c.bad("expected six joint angles [j1, j2, j3, j4, j5, j6] in degrees");
         std::array<double, 6> h{};
         for (std::size_t i = 0; i < 6; ++i) h[i] = number(n[i], c, {-360, 360, "degrees"});
         j.robot.home_deg = h;
       },
       [](const JobConfig& j) {
         const auto& h = j.robot.home_deg;
         return fmt::format("[{}, {}, {}, {}, {}, {}]", h[0], h[1], h[2], h[3], h[4], h[5]);
       }},
      {"robot.escape_mm", "joint moves (home, region changes) start and end this far out along the tool axis beyond each "
       "region's approach and retract, reached by a linear move along the beam (mm; shortened where the robot cannot reach); "
       "[0, 2000] mm, 0: none",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.robot.escape_mm = number(n, c, {0, 2000, "mm"}); },
       [](const JobConfig& j) { return num(j.robot.escape_mm); }},
      // ---- turntable (robot.turntable: true) ----
      {"turntable.unit", "the turntable's mechanical unit (RAPID ActUnit, wobjdata ufmec; KRL drives it as E1)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         const std::string s = as_string(n, c);
         if (!is_name(s)) c.bad(fmt::format("'{}' is not a unit name (a letter, then up to 15 letters, digits or _)", s));
         if (s.size() > 16) c.bad(fmt::format("'{}' is longer than 16 characters", s));
         j.turntable.unit = s;
       },
       [](const JobConfig& j) { return quoted(j.turntable.unit); }},
      {"turntable.mode", "indexed: the table turns the part between regions (laser off); coordinated: it turns during each ring "
       "while the arm holds its pose, one region, the work object moving with the table (RAPID and CSV; KRL and URScript "
       "are not written)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.turntable.coordinated = as_enum<bool>(n, c, {{"indexed", false}, {"coordinated", true}});
       },
       [](const JobConfig& j) { return std::string(j.turntable.coordinated ? "coordinated" : "indexed"); }},
      {"turntable.axis", "the table axis in the robot base [x, y, z, dx, dy, dz] (mm: a point on the axis, then its upward "
       "direction); null: the fitted part axis through the calibration (the part centred on the table)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) {
           j.turntable.axis.reset();
           return;
         }
         if (!n.IsSequence() || n.size() != 6) c.bad("expected [x, y, z, dx, dy, dz]");
         std::array<double, 6> a{};
         for (std::size_t i = 0; i < 3; ++i) a[i] = number(n[i], c, {-1e5, 1e5, "mm"});
         for (std::size_t i = 3; i < 6; ++i) a[i] = number(n[i], c, {-1e5, 1e5});
         if (std::hypot(a[3], a[4], a[5]) < 1e-9) c.bad("the direction [dx, dy, dz] is zero");
         j.turntable.axis = a;
       },
       [](const JobConfig& j) {
         if (!j.turntable.axis) return std::string("null");
         const auto& a = *j.turntable.axis;
         return fmt::format("[{}, {}, {}, {}, {}, {}]", a[0], a[1], a[2], a[3], a[4], a[5]);
       }},
      {"turntable.limits_deg", "the table's angle limits [min, max] (degrees); each in [-36000, 36000], min < max, at least one turn "
       "apart",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (!n.IsSequence() || n.size() != 2) c.bad("expected [min, max] in degrees");
         const double lo = number(n[0], c, {-36000, 36000, "degrees"}), hi = number(n[1], c, {-36000, 36000, "degrees"});
         if (hi - lo < 360) c.bad(fmt::format("[{}, {}] is less than one turn: every region angle must fit", lo, hi));
         j.turntable.min_deg = lo, j.turntable.max_deg = hi;
       },
       [](const JobConfig& j) { return fmt::format("[{}, {}]", j.turntable.min_deg, j.turntable.max_deg); }},
      {"turntable.speed_deg_s", "the table's speed (degrees/s): region changes, and the coordinated mode's largest rate; [1, 720]",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.turntable.speed_deg_s = number(n, c, {1, 720, "degrees/s"}); },
       [](const JobConfig& j) { return num(j.turntable.speed_deg_s); }},
      // ---- safety gate (verify/validation.hpp) ----
      {"safety.min_coverage", "the coverage gate: the least share of the measured surface the plan must cover (on the surface model, "
       "with the footprint model of verify/coverage.hpp); below it the plan is refused (exit 3) with the uncovered patches listed; "
       "[0, 1] (0 turns the gate off)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.safety.min_coverage = number(n, c, {0, 1}); },
       [](const JobConfig& j) { return num(j.safety.min_coverage); }},
      {"safety.standoff_tol_mm", "largest focal-point distance from the measured surface at a cleaning target (mm); [0.01, 100] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.safety.standoff_tol_mm = number(n, c, {0.01, 100, "mm"}); },
       [](const JobConfig& j) { return num(j.safety.standoff_tol_mm); }},
      {"safety.max_incidence_deg", "largest angle between the tool axis and the measured surface normal at a cleaning target (degrees); [0.1, 89] "
       "degrees",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.safety.max_incidence_deg = number(n, c, {0.1, 89, "degrees"});
       },
       [](const JobConfig& j) { return num(j.safety.max_incidence_deg); }},
      {"safety.clearance_mm", "smallest distance from the laser head (tool point and body) to any scan point (mm); [0, 1000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.safety.clearance_mm = number(n, c, {0, 1000, "mm"}); },
       [](const JobConfig& j) { return num(j.safety.clearance_mm); }},
      {"safety.max_removed_fraction",
       "never a PASS for part of the part: a plan is refused when the outer-skin or base step removed more than this share "
       "of the part (points on the skin's continuation below the rim, or taken from inside without a second sheet to show "
       "for it); [0, 1] (1 accepts any)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.safety.max_removed_fraction = number(n, c, {0, 1}); },
       [](const JobConfig& j) { return num(j.safety.max_removed_fraction); }},
      {"safety.max_calibration_rms_mm",
       "largest RMS residual a robot.calibration file may record (mm; `plan` refuses more); files recording none "
       "(hand-written, older) and inline matrices are not checked; [0.001, 100] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.safety.max_calibration_rms_mm = number(n, c, {0.001, 100, "mm"}); },
       [](const JobConfig& j) { return num(j.safety.max_calibration_rms_mm); }},
      {"safety.workspace", "box the tool must stay in, robot frame [xmin, ymin, zmin, xmax, ymax, zmax] (mm); null: none; each in "
       "[-100000, 100000] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) {
           j.safety.workspace.reset();
           return;
         }
         if (!n.IsSequence() || n.size() != 6) c.bad("expected [xmin, ymin, zmin, xmax, ymax, zmax]");
         std::array<double, 6> w{};
         for (std::size_t i = 0; i < 6; ++i) w[i] = number(n[i], c, {-1e5, 1e5, "mm"});
         for (int i = 0; i < 3; ++i)
           if (w[static_cast<std::size_t>(i)] >= w[static_cast<std::size_t>(i + 3)]) c.bad("each min must be below its max");
         j.safety.workspace = w;
       },
       [](const JobConfig& j) {
         if (!j.safety.workspace) return std::string("null");
         const auto& w = *j.safety.workspace;
         return fmt::format("[{}, {}, {}, {}, {}, {}]", w[0], w[1], w[2], w[3], w[4], w[5]);
       }},
      // ---- output ----
      {"output.formats", "robot programs to write: any of rapid, krl, urscript, csv",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (!n.IsSequence()) c.bad("expected a list, e.g. [rapid, csv]");
         if (n.size() == 0) c.bad("the list is empty: name at least one of rapid, krl, urscript, csv");
         std::vector<std::string> f;
         const auto known = post_dialects();
         for (const auto& x : n) {
           const std::string s = as_string(x, c);
           if (std::find(known.begin(), known.end(), s) == known.end())
             c.bad(fmt::format("'{}' is not a program format (rapid, krl, urscript, csv)", s));
           if (std::find(f.begin(), f.end(), s) == f.end()) f.push_back(s);
         }
         j.output.formats = f;
       },
       [](const JobConfig& j) {
         std::string s = "[";
         for (std::size_t i = 0; i < j.output.formats.size(); ++i) s += (i ? ", " : "") + j.output.formats[i];
         return s + "]";
       }},
      {"output.zone_mm", "fly-by zone radius of the programs' moves (mm); [0.01, 500] mm",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.output.zone_mm = number(n, c, {0.01, 500, "mm"}); },
       [](const JobConfig& j) { return num(j.output.zone_mm); }},
      {"output.laser_signal", "controller digital output that switches the laser (RAPID); a name: a letter, then up to 31 letters, digits "
       "or _",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         const std::string s = as_string(n, c);
         if (!is_name(s)) c.bad(fmt::format("'{}' is not a signal name (a letter, then up to 31 letters, digits or _)", s));
         j.output.laser_signal = s;
       },
       [](const JobConfig& j) { return quoted(j.output.laser_signal); }},
      {"output.laser_ready", "controller digital input the RAPID program waits on (high) before the first laser-on, e.g. "
       "diLaserReady; null: none",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         if (n.IsNull()) {
           j.output.laser_ready.clear();
           return;
         }
         const std::string s = as_string(n, c);
         if (!is_name(s)) c.bad(fmt::format("'{}' is not a signal name (a letter, then up to 31 letters, digits or _)", s));
         j.output.laser_ready = s;
       },
       [](const JobConfig& j) { return j.output.laser_ready.empty() ? std::string("null") : quoted(j.output.laser_ready); }},
      {"output.krl_laser_out", "KRL: the $OUT[n] that switches the laser; [1, 4096]",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.output.krl_laser_out = integer(n, c, 1, 4096); },
       [](const JobConfig& j) { return num(j.output.krl_laser_out); }},
      {"output.krl_laser_ready_in", "KRL: the $IN[n] waited on before the first laser-on; [0, 4096], 0: none",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.output.krl_laser_ready_in = integer(n, c, 0, 4096); },
       [](const JobConfig& j) { return num(j.output.krl_laser_ready_in); }},
      {"output.urscript_laser_out", "URScript: the standard digital output that switches the laser; [0, 7]",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.output.urscript_laser_out = integer(n, c, 0, 7); },
       [](const JobConfig& j) { return num(j.output.urscript_laser_out); }},
      {"output.urscript_laser_ready_in", "URScript: the standard digital input waited on before the first laser-on; [-1, 7], -1: none",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.output.urscript_laser_ready_in = integer(n, c, -1, 7); },
       [](const JobConfig& j) { return num(j.output.urscript_laser_ready_in); }},
      {"output.plan_json", "plan.json's layout: compact (one line, no indentation; the same keys and values, about 25 % smaller) or full "
       "(indented, one value per line, for reading by eye)",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) {
         j.output.plan_json_compact = as_enum<bool>(n, c, {{"compact", true}, {"full", false}});
       },
       [](const JobConfig& j) { return std::string(j.output.plan_json_compact ? "compact" : "full"); }},
      {"output.surface_ply", "also write surface.ply, the report's whole cloud (part frame, slice, coverage, standoff, unfolded "
       "coordinates) beside plan.json, which `cleanpath report PLAN.json` needs to show the cloud again; true or false",
       [](JobConfig& j, const YAML::Node& n, const Ctx& c) { j.output.surface_ply = as_bool(n, c); },
       [](const JobConfig& j) { return std::string(j.output.surface_ply ? "true" : "false"); }},
  };
  return k;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

const KeyDef& find_key(const std::string& name, const std::string& origin) {
  const auto& all = keys();
  for (const auto& k : all)
    if (k.name == name) return k;
  const KeyDef* best = nullptr;
  std::size_t best_d = 1000;
  for (const auto& k : all) {
    // Compare against the full name and against the last component, so "sor_k" finds "preprocess.sor_k".
    const std::string leaf = k.name.substr(k.name.rfind('.') + 1);
    const std::size_t d = std::min(edit_distance(name, k.name), edit_distance(name, leaf) + 1);
    if (d < best_d) {
      best_d = d;
      best = &k;
    }
  }
  std::string hint = (best && best_d <= std::max<std::size_t>(3, name.size() / 3))
                         ? fmt::format("; did you mean '{}'?", best->name)
                         : std::string("; see cleanpath job --print-default");
  throw Error(origin, "unknown key" + hint, Location::at_key(printable(name)));
}

bool is_section(const std::string& name) {
  for (const auto& k : keys())
    if (k.name.rfind(name + ".", 0) == 0) return true;
  return false;
}

// Keys whose combination is absurd though each is in its range: checked once every key is set
// (after the file, after each --set), naming the key that was set last where it is one of them.
void check_combinations(const JobConfig& j, const std::string& origin, const std::string& last_key) {
  const auto blame = [&](std::initializer_list<const char*> keys_involved) {
    for (const char* k : keys_involved)
      if (last_key == k) return std::string(k);
    return std::string(*keys_involved.begin());
  };
  const auto bad = [&](const std::string& key, const std::string& what) {
    throw Error(origin, what, Location::at_key(key));
  };
  if (j.part_size.min_mm >= j.part_size.max_mm) {
    const std::string k = blame({"scan.min_size_mm", "scan.max_size_mm"});
    bad(k, fmt::format("scan.min_size_mm = {} mm is not below scan.max_size_mm = {} mm", j.part_size.min_mm,
                       j.part_size.max_mm));
  }
  const SegmentParams& s = j.segment;
  const double step = std::min(s.h_mm, s.w_mm) * (1 - s.overlap);
  if (s.pixel_mm > step / 4) {
    const std::string k = blame({"segment.pixel_mm", "segment.h_mm", "segment.w_mm", "segment.overlap"});
    bad(k, fmt::format("segment.pixel_mm = {} is too coarse for a layer/sector step of {:.3g} mm (min(segment.h_mm, "
                       "segment.w_mm) x (1 - segment.overlap)): at most a quarter of it, {:.3g} mm",
                       s.pixel_mm, step, step / 4));
  }
  const double transition = j.plan.travel_speed_mm_s * j.plan.transition_speed_factor;
  if (transition < 1) {
    const std::string k = blame({"plan.transition_speed_factor", "plan.travel_speed_mm_s"});
    bad(k, fmt::format("plan.travel_speed_mm_s = {} x plan.transition_speed_factor = {} gives layer transitions at "
                       "{:.3g} mm/s, below 1 mm/s",
                       j.plan.travel_speed_mm_s, j.plan.transition_speed_factor, transition));
  }
  ProcessParams p = j.plan.process;
  p.line_mm = s.h_mm;
  p.field_w_mm = s.w_mm;
  const ProcessRates r = process_rates(p);
  const auto laser_keys = {"laser.rep_rate_khz", "laser.spot_mm", "laser.spot_overlap", "laser.line_overlap",
                           "segment.h_mm", "segment.w_mm"};
  if (p.mode == CleaningMode::continuous && !(r.tcp_speed_mm_s >= 0.1 && r.tcp_speed_mm_s <= 5000)) {
    bad(blame(laser_keys),
        fmt::format("the continuous cleaning speed laser.rep_rate_khz x spot pitch x line pitch / segment.h_mm = "
                    "{:.3g} mm/s is outside [0.1, 5000] mm/s (the programs' speed resolution and RAPID's vmax): "
                    "check laser.rep_rate_khz, laser.spot_mm, laser.spot_overlap, laser.line_overlap, segment.h_mm",
                    r.tcp_speed_mm_s));
  }
  if (p.mode == CleaningMode::step && !(r.dwell_s <= 3600)) {
    bad(blame(laser_keys),
        fmt::format("the step-mode dwell segment.h_mm x segment.w_mm / (laser.rep_rate_khz x spot pitch x line pitch) "
                    "= {:.3g} s per cleaning point is longer than an hour: check laser.rep_rate_khz, laser.spot_mm, "
                    "laser.spot_overlap, laser.line_overlap, segment.h_mm, segment.w_mm",
                    r.dwell_s));
  }
}

void walk(JobConfig& job, const YAML::Node& node, const std::string& prefix, const std::string& origin) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      // YAML allows maps and lists as keys ("? a: 1"); a job key is a plain name.
      if (!kv.first.IsScalar())
        throw Error(origin, fmt::format("a key under '{}' is a {}, not a name", prefix.empty() ? "the top level" : printable(prefix),
                                        kv.first.IsMap() ? "map" : kv.first.IsSequence() ? "list" : "null"),
                    Location::line(static_cast<std::uint64_t>(kv.first.Mark().line + 1)));
      const std::string key = kv.first.as<std::string>();
      walk(job, kv.second, prefix.empty() ? key : prefix + "." + key, origin);
    }
    return;
  }
  if (node.IsNull() && (prefix.empty() || is_section(prefix)))
    return;  // an empty file, or a section whose keys are all commented out: the defaults
  if (prefix.empty()) {
    throw Error(origin, "a job file must be a map of sections (preprocess:, align:, segment:, ...)");
  }
  const KeyDef& k = find_key(prefix, origin);
  k.set(job, node, Ctx{origin, prefix});
}

}  // namespace

std::vector<std::pair<std::string, std::string>> job_values(const JobConfig& job) {
  std::vector<std::pair<std::string, std::string>> v;
  for (const KeyDef& k : keys()) v.emplace_back(k.name, k.get(job));
  return v;
}

std::vector<std::pair<std::string, std::string>> job_changes(const JobConfig& job) {
  const JobConfig defaults;
  std::vector<std::pair<std::string, std::string>> v;
  for (const KeyDef& k : keys()) {
    std::string now = k.get(job);
    if (now != k.get(defaults)) v.emplace_back(k.name, std::move(now));
  }
  return v;
}

std::vector<JobKeyInfo> job_keys() {
  const JobConfig defaults;
  std::vector<JobKeyInfo> out;
  for (const auto& k : keys()) out.push_back({k.name, k.doc, k.get(defaults)});
  return out;
}

JobConfig parse_job(const std::string& text, const std::string& origin) {
  check_yaml_keys(text, origin);  // duplicate keys and a second document: yaml-cpp would drop them silently
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(origin, "not valid YAML: " + e.msg, Location::line(static_cast<std::uint64_t>(e.mark.line + 1)));
  }
  JobConfig job;
  walk(job, root, "", origin);
  check_combinations(job, origin, "");
  job.source = origin;
  return job;
}

JobConfig load_job(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw Error(path, "is a directory, not a job file");
  if (!std::filesystem::exists(path, ec)) throw Error(path, "job file not found");
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path, "is not a regular file, not a job file");
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  if (!f && !f.eof()) throw Error(path, "cannot read the job file");
  return parse_job(s.str(), path.string());
}

void apply_override(JobConfig& job, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw Error("--set", fmt::format("expected key=value, got '{}'", printable(assignment)));
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  YAML::Node node;
  try {
    node = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw Error("--set", printable(fmt::format("value '{}' is not valid YAML: {}", value, e.msg)),
                Location::at_key(printable(key)));
  }
  const KeyDef& k = find_key(key, "--set");
  k.set(job, node, Ctx{"--set", key});
  check_combinations(job, "--set", key);
}

std::string job_to_yaml(const JobConfig& job) {
  std::string out = "# cleanpath job file: every key with its value. Units: mm and degrees.\n";
  std::string section;
  for (const auto& k : keys()) {
    const auto dot = k.name.find('.');
    const std::string sec = k.name.substr(0, dot);
    if (sec != section) {
      out += fmt::format("\n{}:\n", sec);
      section = sec;
    }
    out += fmt::format("  # {}\n  {}: {}\n", k.doc, k.name.substr(dot + 1), k.get(job));
  }
  return out;
}

}  // namespace cleanpath
