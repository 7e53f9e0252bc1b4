// KUKA KRL writer (post/krl.hpp). Syntax per the KUKA System Software programming manual:
// DEF/END, DEFDAT/ENDDAT, DECL E6POS {X,Y,Z,A,B,C}, LIN ... C_DIS, $VEL.CP in m/s, $APO.CDIS in
// mm, TRIGGER WHEN DISTANCE=0|1 DELAY=ms DO $OUT[n]=..., BAS(#INITMOV,0) for the motion defaults.
#include "cleanpath/post/krl.hpp"

#include <fmt/format.h>

#include <cmath>

#include "cleanpath/core/error.hpp"
#include "post/common.hpp"

namespace cleanpath {
namespace {
using post_detail::fixed;
constexpr std::size_t kIdent = 24;  // KRL names: at most 24 characters
constexpr int kPos = 4;             // mm
constexpr int kAng = 7;             // degrees (the controller's REAL keeps ~7 significant digits)

std::string frame_text(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  const Eigen::Vector3d abc = krl_abc_deg(q);
  return fmt::format("{{X {},Y {},Z {},A {},B {},C {}}}", fixed(p.x(), kPos), fixed(p.y(), kPos),
                     fixed(p.z(), kPos), fixed(abc.x(), kAng), fixed(abc.y(), kAng), fixed(abc.z(), kAng));
}

std::string e6pos_text(const Program& p, const ProgramTarget& t) {
  std::string f = frame_text(t.position, t.orientation);
  if (p.turntable.present) f.insert(f.size() - 1, fmt::format(",E1 {}", fixed(t.table_deg, kAng - 3)));
  return f;
}

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) {
    s += l;
    s += '\n';
  }
  return s;
}
}  // namespace

Eigen::Vector3d krl_abc_deg(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  // R = Rz(A) Ry(B) Rx(C): r20 = -sin B, r21 = cos B sin C, r22 = cos B cos C, r10 = sin A cos B,
  // r00 = cos A cos B.
  const double cb = std::hypot(r(0, 0), r(1, 0));
  const double b = std::atan2(-r(2, 0), cb);
  double a = 0, c = 0;
  if (cb > 1e-12) {
    a = std::atan2(r(1, 0), r(0, 0));
    c = std::atan2(r(2, 1), r(2, 2));
  } else {
    // B = +-90: only A -+ C is defined; C = 0. Then r01 = -sin A, r11 = cos A.
    a = std::atan2(-r(0, 1), r(1, 1));
  }
  return {a * kDeg, b * kDeg, c * kDeg};
}

std::vector<PostFile> write_krl(const Program& p) {
  post_detail::validate(p, "krl", kIdent);
  if (p.turntable.coordinated)
    fail("post krl: a coordinated turntable needs the controller's external kinematics (EK, MACHINE_DEF) for the "
         "table; not written (turntable.mode indexed writes KRL)");
  const std::string out = fmt::format("$OUT[{}]", p.laser_output);
  std::vector<std::string> dat{"&ACCESS RVP", "&REL 1", fmt::format("DEFDAT {}", p.name)};
  std::vector<std::string> src{"&ACCESS RVP", "&REL 1", fmt::format("DEF {}( )", p.name)};
  if (!p.warning.empty()) dat.push_back("  ; " + post_detail::to_ascii(p.warning));
  for (const std::string& h : post_detail::header_lines(p, true)) src.push_back("  ; " + h);
  if (!p.robot_model.empty()) src.push_back("  ; robot: " + p.robot_model);
  src.push_back("  ; $WORLD is taken to be the robot base; BASE_DATA[k] is the work object of routine k, TOOL_DATA[1] the laser.");
  src.push_back(fmt::format("  ; Laser off on every stop: add to the USER PLC loop of sps.sub: IF ($PRO_STATE1<>#P_ACTIVE) OR "
                            "$STOPMESS THEN {}=FALSE ENDIF", out));
  if (p.turntable.present)
    src.push_back(fmt::format("  ; Turntable {}: external axis E1 (deg), its axis at {} in the robot base (z up the axis).",
                              p.turntable.unit, frame_text(p.turntable.base_to_table.translation(),
                                                           Eigen::Quaterniond(p.turntable.base_to_table.rotation()))));
  src.push_back("  BAS(#INITMOV,0)");
  // The work object of each routine: fixed without a turntable; the part at the routine's table
  // angle with one (the targets are in the part frame, the table holds that angle all routine).
  std::vector<Eigen::Isometry3d> bases;
  for (const Routine& r : p.routines) bases.push_back(post_detail::wobj_on_table(p, r.targets.front().table_deg));
  for (std::size_t k = 0; k < bases.size(); ++k) {
    if (!p.turntable.present && k > 0) break;
    src.push_back(fmt::format("  BASE_DATA[{}]={}", k + 1, frame_text(bases[k].translation(), Eigen::Quaterniond(bases[k].rotation()))));
  }
  src.push_back(fmt::format("  TOOL_DATA[1]={}", frame_text(p.tool.tcp_mm, p.tool.tcp_orientation)));
  src.push_back(fmt::format("  LOAD_DATA[1]={{M {},CM {{X {},Y {},Z {},A 0,B 0,C 0}},J {{X 0,Y 0,Z 0}}}}",
                            fixed(p.tool.mass_kg, 3), fixed(p.tool.cog_mm.x(), 3), fixed(p.tool.cog_mm.y(), 3),
                            fixed(p.tool.cog_mm.z(), 3)));
  src.push_back("  $TOOL=TOOL_DATA[1]");
  src.push_back("  $LOAD=LOAD_DATA[1]");
  src.push_back(fmt::format("  $APO.CDIS={}", fixed(p.zone_mm, 3)));
  src.push_back(fmt::format("  {}=FALSE", out));
  if (p.laser_ready_input > 0) src.push_back(fmt::format("  WAIT FOR $IN[{}]", p.laser_ready_input));
  const bool prompts = !p.turntable.present && p.routines.size() > 1;
  for (std::size_t k = 0; k < p.routines.size(); ++k) {
    const Routine& r = p.routines[k];
    if (k == 0 || r.home_before) src.push_back("  PTP XHOME");
    if (prompts) {
      src.push_back("  WAIT SEC 0");
      src.push_back(fmt::format("  ; turn the part to {} deg (mark at 0 deg), then press Start", fixed(r.turn_deg, 2)));
      src.push_back("  HALT");
    }
    src.push_back(fmt::format("  $BASE=BASE_DATA[{}]", p.turntable.present ? k + 1 : 1));
    src.push_back(fmt::format("  {}( )", r.name));
  }
  src.push_back("  PTP XHOME");
  src.push_back("END");

  const bool never_fly = p.zone_mm <= 0;
  for (std::size_t ri = 0; ri < p.routines.size(); ++ri) {
    const Routine& r = p.routines[ri];
    src.push_back("");
    src.push_back(fmt::format("DEF {}( )", r.name));
    bool laser = false;
    long long vel = -1;  // $VEL.CP in 0.1 mm/s
    for (std::size_t i = 0; i < r.targets.size(); ++i) {
      const ProgramTarget& t = r.targets[i];
      const bool first = i == 0, last = i + 1 == r.targets.size();
      const bool exact = t.fine || t.dwell_s > 0 || last || never_fly;
      const std::string name = fmt::format("P{}_{}", ri + 1, i + 1);
      if (name.size() > kIdent) fail(fmt::format("post krl: point name {} is too long", name));
      dat.push_back(fmt::format("  DECL E6POS {}={}", name, e6pos_text(p, t)));
      if (first) {
        // The approach point, by a joint move (exact stop, laser off; a dwell there switches it on
        // standing still).
        src.push_back(fmt::format("  PTP {}", name));
        if (t.dwell_s > 0)
          src.insert(src.end(), {fmt::format("  {}=TRUE", out), fmt::format("  WAIT SEC {}", fixed(t.dwell_s, 3)),
                                 fmt::format("  {}=FALSE", out)});
        continue;
      }
      const long long v = std::max(1LL, std::llround(t.speed_mm_s * 10));
      if (v != vel) src.push_back(fmt::format("  $VEL.CP={}", fixed(v / 10000.0, 5)));
      vel = v;
      const bool want = t.laser;
      if (want != laser)
        src.push_back(fmt::format("  TRIGGER WHEN DISTANCE=0 DELAY=0 DO {}={}", out, want ? "TRUE" : "FALSE"));
      laser = want;
      if (t.dwell_s > 0 && !laser) {
        src.push_back(fmt::format("  TRIGGER WHEN DISTANCE=1 DELAY=0 DO {}=TRUE", out));
        laser = true;
      }
      const bool off_at_end = last && laser && t.dwell_s <= 0;
      if (off_at_end) src.push_back(fmt::format("  TRIGGER WHEN DISTANCE=1 DELAY=0 DO {}=FALSE", out));
      src.push_back(fmt::format("  LIN {}{}", name, exact ? "" : " C_DIS"));
      if (t.dwell_s > 0) src.push_back(fmt::format("  WAIT SEC {}", fixed(t.dwell_s, 3)));
      if (last && laser && !off_at_end) src.push_back(fmt::format("  {}=FALSE", out));  // after WAIT SEC
      if (last) laser = false;
    }
    src.push_back("END");
  }
  dat.push_back("ENDDAT");
  return {{p.name + ".src", join(src)}, {p.name + ".dat", join(dat)}};
}

}  // namespace cleanpath
