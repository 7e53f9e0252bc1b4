// The dialect writers: every output passes our checker, printed poses reproduce the input poses
// (quaternions, KRL A/B/C, URScript axis-angle incl. 180 degrees), long programs split into
// modules within the line limit, output is deterministic, and bad programs are refused.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <regex>
#include <sstream>

#include "cleanpath/core/error.hpp"
#include "cleanpath/post/check.hpp"
#include "cleanpath/post/csv.hpp"
#include "cleanpath/post/krl.hpp"
#include "cleanpath/post/rapid.hpp"
#include "cleanpath/post/urscript.hpp"
#include "post/program_fixture.hpp"

using namespace cleanpath;
using test::fixture_program;
using test::kPi;

namespace {

std::string problems_text(const std::vector<ProgramProblem>& ps) {
  std::string s;
  for (const auto& p : ps) s += format_problem(p) + "\n";
  return s;
}

// Rotation angle between two orientations (rad), robust near 0.
double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
  return 2 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<double> numbers_in(const std::string& s) {
  std::vector<double> v;
  static const std::regex num(R"([-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)");
  for (std::sregex_iterator it(s.begin(), s.end(), num), end; it != end; ++it) v.push_back(std::stod(it->str()));
  return v;
}

const ProgramTarget& target_named(const Program& p, int r, int i) { return p.routines.at(r - 1).targets.at(i - 1); }

}  // namespace

TEST(Post, DialectsAreListedAndUnknownIsAnError) {
  EXPECT_EQ(post_dialects(), (std::vector<std::string>{"rapid", "krl", "urscript", "csv"}));
  EXPECT_THROW(post_program(fixture_program(), "fanuc"), Error);
}

TEST(Post, EveryDialectPassesTheChecker) {
  const Program p = fixture_program();
  for (const std::string& d : post_dialects()) {
    const auto files = post_program(p, d);
    ASSERT_FALSE(files.empty()) << d;
    for (const auto& f : files) {
      ASSERT_FALSE(f.content.empty()) << f.name;
      EXPECT_EQ(f.content.back(), '\n') << f.name;
    }
    const auto problems = check_program(files);
    EXPECT_TRUE(problems.empty()) << d << ":\n" << problems_text(problems);
  }
}

TEST(Post, OutputIsDeterministic) {
  const Program p = fixture_program();
  for (const std::string& d : post_dialects()) {
    const auto a = post_program(p, d), b = post_program(p, d);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].name, b[i].name);
      EXPECT_EQ(a[i].content, b[i].content) << a[i].name;
    }
  }
}

TEST(Rapid, RobtargetsReproduceThePosesAndAreUnit) {
  const Program p = fixture_program();
  const auto files = write_rapid(p);
  ASSERT_EQ(files.size(), 3u);  // the module, the laser-off system module, its SYS.cfg fragment
  EXPECT_EQ(files[0].name, "cleanpath.mod");
  EXPECT_EQ(files[1].name, "cleanpath_laser.sys");
  EXPECT_EQ(files[2].name, "cleanpath_SYS.cfg");
  static const std::regex rt(R"(CONST robtarget p(\d+)_(\d+) := (.*);)");
  std::size_t seen = 0;
  for (const std::string& l : lines_of(files[0].content)) {
    std::smatch m;
    if (!std::regex_search(l, m, rt)) continue;
    const ProgramTarget& t = target_named(p, std::stoi(m[1]), std::stoi(m[2]));
    const auto v = numbers_in(m[3]);
    ASSERT_EQ(v.size(), 17u) << l;  // 3 + 4 + 4 + 6
    EXPECT_LT((Eigen::Vector3d(v[0], v[1], v[2]) - t.position).norm(), 0.5e-3 * std::sqrt(3.0)) << l;  // 3 decimals
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    EXPECT_NEAR(q.norm(), 1.0, 1e-8) << l;
    EXPECT_GE(q.w(), 0.0) << l;
    EXPECT_LT(angle_between(q, t.orientation), 1e-7) << l;
    // Quaternion digits: at least 7 decimals.
    const std::regex q_digits(R"(\],\[(-?\d+\.(\d+)),)");
    std::smatch qd;
    ASSERT_TRUE(std::regex_search(l, qd, q_digits)) << l;
    EXPECT_GE(qd[2].length(), 7) << l;
    EXPECT_EQ(v[7], t.conf[0]);
    EXPECT_EQ(v[8], t.conf[1]);
    EXPECT_EQ(v[11], 9e9);
    ++seen;
  }
  std::size_t total = 0;
  for (const auto& r : p.routines) total += r.targets.size();
  EXPECT_EQ(seen, total);
}

TEST(Rapid, ModuleHasDataRoutinesMainAndOperatorPrompts) {
  Program p = fixture_program();
  const std::string s = write_rapid(p)[0].content;
  for (const std::string& h : p.header) EXPECT_NE(s.find("! " + h), std::string::npos) << h;
  // Controller files are ASCII: a UTF-8 header line is transliterated, a newline splits it.
  Program u = p;
  u.header = {"efficiency 12.5 m\u00b2/h \u2014 ok", "two\nlines"};
  const std::string su = write_rapid(u)[0].content;
  EXPECT_NE(su.find("  ! efficiency 12.5 m2/h ? ok\n"), std::string::npos) << su.substr(0, 200);
  EXPECT_NE(su.find("  ! two\n  ! lines\n"), std::string::npos);
  for (char c : su) EXPECT_GE(static_cast<signed char>(c), 0);
  EXPECT_TRUE(check_program(write_rapid(u)).empty());
  EXPECT_NE(write_krl(u)[0].content.find("  ; efficiency 12.5 m2/h ? ok\n"), std::string::npos);
  EXPECT_NE(s.find("PERS tooldata tLaser := [TRUE,[[12.500,-3.000,480.000],"), std::string::npos);
  EXPECT_NE(s.find("PERS wobjdata wRadome := [FALSE,TRUE,\"\",[[1800.000,-200.000,400.000],"), std::string::npos);
  EXPECT_NE(s.find("CONST speeddata vcp80_5 := [80.5,500,5000,1000];"), std::string::npos);
  EXPECT_NE(s.find("CONST speeddata vcp250 := [250.0,500,5000,1000];"), std::string::npos);  // travel
  EXPECT_NE(s.find("ConfL\\Off;"), std::string::npos);
  EXPECT_NE(s.find("SingArea\\Wrist;"), std::string::npos);
  // main goes home, then calls the routines in order, with an absolute prompt before each (a
  // restart asks for the right angle), and goes home at the end.
  const auto h0 = s.find("    MoveAbsJ jHome, vcp250, fine, tLaser;"), t1 = s.find("Turn the part to 0.00 deg (mark at 0 deg)"),
             r1 = s.find("    region_1;"), t2 = s.find("Turn the part to 120.00 deg (mark at 0 deg)"),
             r2 = s.find("    region_2;"), t3 = s.find("Turn the part to -37.50 deg (mark at 0 deg)"),
             r3 = s.find("    region_3;"), h1 = s.rfind("    MoveAbsJ jHome, vcp250, fine, tLaser;");
  ASSERT_NE(r3, std::string::npos);
  EXPECT_TRUE(h0 < t1 && t1 < r1 && r1 < t2 && t2 < r2 && r2 < t3 && t3 < r3 && r3 < h1) << s.substr(s.find("PROC main"), 900);
  EXPECT_NE(s.find("CONST jointtarget jHome := [[0.0000,-20.0000,20.0000,0.0000,60.0000,0.0000],[9E9,9E9,9E9,9E9,9E9,9E9]];"),
            std::string::npos);
  EXPECT_NE(s.find("TPReadFK nAnswer, \"Part at 120.00 deg? OK runs region_2\""), std::string::npos);
  // Each routine reaches its approach point by a joint move, then moves linearly.
  EXPECT_NE(s.find("    MoveJ p1_1, vcp250, "), std::string::npos);
  EXPECT_EQ(s.find("    MoveL p1_1,"), std::string::npos);
  // Laser: switched on by position after a fly-by point, dwell at a fine point.
  EXPECT_NE(s.find("TriggIO trLaserOn, 0\\Start\\DOp:=doLaserOn, 1;"), std::string::npos);
  EXPECT_NE(s.find("TriggIO trLaserOff, 0\\Start\\DOp:=doLaserOn, 0;"), std::string::npos);
  EXPECT_NE(s.find("TriggL p2_"), std::string::npos);
  EXPECT_NE(s.find("WaitTime\\InPos, 0.750;"), std::string::npos);
  for (const std::string& id : {std::string("p1_1"), std::string("region_3")})
    EXPECT_NE(s.find(id), std::string::npos);
  // The configured variants.
  p.conf_off = false;
  p.sing_wrist = false;
  p.turntable.present = true;
  for (auto& rt : p.routines)
    for (auto& t : rt.targets) t.table_deg = rt.turn_deg;
  p.laser_signal = "doLaser2";
  p.laser_ready = "diReady";
  p.zone_mm = 2.5;
  const auto f2 = write_rapid(p);
  const std::string s2 = f2[0].content;
  EXPECT_NE(s2.find("ConfL\\On;"), std::string::npos);
  EXPECT_NE(s2.find("SingArea\\Off;"), std::string::npos);
  // The turntable drives the turns: no prompt, the unit active, the angle in every target.
  EXPECT_EQ(s2.find("Turn the part"), std::string::npos);
  EXPECT_LT(s2.find("    ActUnit STN1;"), s2.find("    region_1;"));
  EXPECT_GT(s2.find("    DeactUnit STN1;"), s2.find("    region_3;"));
  EXPECT_NE(s2.find("PERS wobjdata wRadome := [FALSE,FALSE,\"STN1\","), std::string::npos);
  EXPECT_NE(s2.find(",[120.0000,9E9,9E9,9E9,9E9,9E9]];"), std::string::npos);
  EXPECT_NE(s2.find("CONST jointtarget jHome_m37_5 := [[0.0000,-20.0000,20.0000,0.0000,60.0000,0.0000],[-37.5000,9E9,"),
            std::string::npos);
  EXPECT_LT(s2.find("    WaitDI diReady, 1;"), s2.find("    region_1;"));
  EXPECT_NE(f2[1].content.find("    SetDO doLaser2, 0;"), std::string::npos);
  EXPECT_NE(s2.find("DOp:=doLaser2"), std::string::npos);
  EXPECT_NE(s2.find("CONST zonedata zcp2_5 := [FALSE,2.500,"), std::string::npos);
  EXPECT_EQ(s2.find("doLaserOn"), std::string::npos);
  EXPECT_TRUE(check_program(f2).empty()) << problems_text(check_program(f2));
}

TEST(Rapid, LongProgramSplitsIntoModulesWithinTheLimit) {
  Program p = fixture_program();
  // 3 routines; the second alone needs more than one module.
  std::vector<Routine> rs;
  for (int r = 0; r < 3; ++r) {
    Routine rt;
    rt.name = fmt::format("ring_{}", r + 1);
    rt.turn_deg = r == 0 ? 0 : 90;
    const int n = r == 1 ? 7000 : 2200;
    for (int i = 0; i < n; ++i) {
      const double a = 2 * kPi * i / n;
      const Eigen::Vector3d pos(400 * std::cos(a), 400 * std::sin(a), 100.0 + r * 40);
      rt.targets.push_back(test::target(pos, test::tool_frame({-std::cos(a), -std::sin(a), -0.2},
                                                              {-std::sin(a), std::cos(a), 0}),
                                        i % 500 > 3, i % 1000 == 0, i % 1500 == 7 ? 0.5 : 0));
    }
    rs.push_back(rt);
  }
  p.routines = rs;
  const auto files = write_rapid(p);
  ASSERT_GE(files.size(), 4u);
  EXPECT_EQ(files[0].name, "cleanpath.mod");
  std::size_t robtargets = 0;
  std::map<std::string, int> names;
  for (const auto& f : files) {
    const auto ls = lines_of(f.content);
    EXPECT_LE(ls.size(), 5000u) << f.name;
    for (const auto& l : ls)
      if (l.find("CONST robtarget ") != std::string::npos) {
        ++robtargets;
        ++names[l.substr(0, l.find(" :="))];
      }
  }
  EXPECT_EQ(robtargets, 2200u + 7000u + 2200u);
  for (const auto& [n, c] : names) EXPECT_EQ(c, 1) << n;
  const auto problems = check_program(files);
  EXPECT_TRUE(problems.empty()) << problems_text(problems);
  // main calls the rings in order; ring_2 runs its parts in order.
  const std::string& m = files[0].content;
  EXPECT_LT(m.find("    ring_1;"), m.find("    ring_2;"));
  EXPECT_LT(m.find("    ring_2;"), m.find("    ring_3;"));
  const auto w = m.find("PROC ring_2()");
  ASSERT_NE(w, std::string::npos);
  EXPECT_LT(m.find("ring_2_p1;", w), m.find("ring_2_p2;", w));
  // Every module passes alone except for names declared in the main module: checked as a set.
  std::vector<PostFile> without_main(files.begin() + 1, files.end());
  EXPECT_FALSE(check_program(without_main).empty());
  // A smaller limit gives more, smaller modules, all valid.
  const auto small = write_rapid(p, RapidParams{1000});
  EXPECT_GT(small.size(), files.size());
  CheckProgramParams cp;
  cp.max_module_lines = 1000;
  EXPECT_TRUE(check_program(small, cp).empty()) << problems_text(check_program(small, cp));
}

TEST(Rapid, RefusesWhatItCannotRepresent) {
  Program p = fixture_program();
  p.routines[1].name = std::string(33, 'r');
  EXPECT_THROW(write_rapid(p), Error);
  p = fixture_program();
  p.routines[0].targets[3].position.x() = std::nan("");
  EXPECT_THROW(write_rapid(p), Error);
  EXPECT_THROW(post_program(p, "csv"), Error);
  p = fixture_program();
  p.routines[2].targets.clear();
  EXPECT_THROW(post_program(p, "krl"), Error);
  p = fixture_program();
  p.routines[0].targets[1].speed_mm_s = 0;
  EXPECT_THROW(post_program(p, "urscript"), Error);
  p = fixture_program();
  p.name = "2bad";
  EXPECT_THROW(write_rapid(p), Error);
  // KRL names hold 24 characters, RAPID names 32.
  p = fixture_program();
  p.routines[0].name = std::string(25, 'k');
  EXPECT_THROW(write_krl(p), Error);
  EXPECT_NO_THROW(write_rapid(p));
  p.routines[0].name = "region_2";  // two routines of one name
  EXPECT_THROW(write_rapid(p), Error);
  for (const char* clash : {"p2_7", "trLaserOn", "vcp250", "cleanpath", "tLaser"}) {
    p = fixture_program();
    p.routines[0].name = clash;  // would meet a generated robtarget/triggdata/speeddata/module/tool name
    EXPECT_THROW(write_rapid(p), Error) << clash;
  }
  p = fixture_program();
  p.routines[0].name = "p2_scan";  // not robtarget-like
  EXPECT_NO_THROW(write_rapid(p));
}

TEST(Krl, AbcReproduceTheRotation) {
  const Program p = fixture_program();
  const auto files = write_krl(p);
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0].name, "cleanpath.src");
  EXPECT_EQ(files[1].name, "cleanpath.dat");
  static const std::regex e6(R"(DECL E6POS P(\d+)_(\d+)=\{X ([^,]+),Y ([^,]+),Z ([^,]+),A ([^,]+),B ([^,]+),C ([^}]+)\})");
  std::size_t seen = 0;
  const double deg = kPi / 180;
  for (const std::string& l : lines_of(files[1].content)) {
    std::smatch m;
    if (!std::regex_search(l, m, e6)) continue;
    const ProgramTarget& t = target_named(p, std::stoi(m[1]), std::stoi(m[2]));
    EXPECT_LT((Eigen::Vector3d(std::stod(m[3]), std::stod(m[4]), std::stod(m[5])) - t.position).norm(), 1e-4);
    const double a = std::stod(m[6]), b = std::stod(m[7]), c = std::stod(m[8]);
    EXPECT_LE(std::abs(b), 90.0);
    // Z-Y'-X'': R = Rz(A) Ry(B) Rx(C), rebuilt from the printed degrees.
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(a * deg, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(b * deg, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(c * deg, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    EXPECT_LT(angle_between(Eigen::Quaterniond(r), t.orientation) / deg, 1e-6) << l;
    ++seen;
  }
  std::size_t total = 0;
  for (const auto& r : p.routines) total += r.targets.size();
  EXPECT_EQ(seen, total);
  const std::string& src = files[0].content;
  EXPECT_NE(src.find("TRIGGER WHEN DISTANCE=0 DELAY=0 DO $OUT[1]=TRUE"), std::string::npos);
  EXPECT_NE(src.find("$VEL.CP=0.08050"), std::string::npos);  // 80.5 mm/s in m/s
  EXPECT_NE(src.find("$APO.CDIS=1.000"), std::string::npos);
  EXPECT_NE(src.find("WAIT SEC 0.750"), std::string::npos);
  EXPECT_NE(src.find(" C_DIS"), std::string::npos);
  EXPECT_NE(src.find("BASE_DATA[1]={X 1800.0000,Y -200.0000,Z 400.0000,A "), std::string::npos);
}

TEST(Krl, GimbalLockAndGeneralAngles) {
  const double deg = kPi / 180;
  for (double a : {-170.0, -30.0, 0.0, 45.0, 179.0})
    for (double b : {-90.0, -89.999, -45.0, 0.0, 60.0, 90.0})
      for (double c : {-179.0, 0.0, 10.0, 135.0}) {
        const Eigen::Quaterniond q(Eigen::AngleAxisd(a * deg, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(b * deg, Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(c * deg, Eigen::Vector3d::UnitX()));
        const Eigen::Vector3d abc = krl_abc_deg(q);
        const Eigen::Quaterniond back(Eigen::AngleAxisd(abc.x() * deg, Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(abc.y() * deg, Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(abc.z() * deg, Eigen::Vector3d::UnitX()));
        EXPECT_LT(angle_between(q, back) / deg, 1e-6) << a << " " << b << " " << c;
      }
}

TEST(UrScript, AxisAngleReproducesTheRotationAtAndNear180) {
  // Direct: exactly pi about skew axes, just under pi, tiny angles.
  for (const Eigen::Quaterniond& q : test::hard_rotations()) {
    const Eigen::Vector3d rv = rotation_vector(q);
    EXPECT_LE(rv.norm(), kPi + 1e-12);
    const Eigen::Quaterniond back =
        rv.norm() > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(rv.norm(), rv.normalized())) : Eigen::Quaterniond::Identity();
    EXPECT_LT(angle_between(q, back), 1e-12) << q.coeffs().transpose();
  }
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.81).normalized();
  const Eigen::Vector3d rv = rotation_vector(Eigen::Quaterniond(Eigen::AngleAxisd(kPi, axis)));
  EXPECT_NEAR(rv.norm(), kPi, 1e-12);
  EXPECT_NEAR(std::abs(rv.normalized().dot(axis)), 1.0, 1e-12);
  // Printed: every movel (and each routine's first movej) pose reproduces its target.
  const Program p = fixture_program();
  const PostFile f = write_urscript(p);
  EXPECT_EQ(f.name, "cleanpath.script");
  static const std::regex mv(R"((?:movel|movej)\(pose_trans\(wobj, p\[([^\]]+)\]\), a=([^,]+), v=([^,]+), r=([^)]+)\))");
  std::vector<const ProgramTarget*> order;
  for (const auto& r : p.routines)
    for (const auto& t : r.targets) order.push_back(&t);
  std::size_t k = 0;
  for (const std::string& l : lines_of(f.content)) {
    std::smatch m;
    if (!std::regex_search(l, m, mv)) continue;
    ASSERT_LT(k, order.size());
    const auto v = numbers_in(m[1]);
    ASSERT_EQ(v.size(), 6u);
    EXPECT_LT((1000 * Eigen::Vector3d(v[0], v[1], v[2]) - order[k]->position).norm(), 1e-3);
    const Eigen::Vector3d r(v[3], v[4], v[5]);
    const Eigen::Quaterniond q = r.norm() > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(r.norm(), r.normalized()))
                                              : Eigen::Quaterniond::Identity();
    EXPECT_LT(angle_between(q, order[k]->orientation), 1e-8) << l;
    ++k;
  }
  EXPECT_EQ(k, order.size());
  EXPECT_NE(f.content.find("popup(\"Turn the part to 120.00 deg (mark at 0 deg)"), std::string::npos);
  EXPECT_NE(f.content.find("set_standard_digital_out(1, True)"), std::string::npos);
  EXPECT_NE(f.content.find("sleep(0.750)"), std::string::npos);
}

TEST(Csv, OneRowATargetWithUnitQuaternions) {
  const Program p = fixture_program();
  const PostFile f = write_csv(p);
  const auto ls = lines_of(f.content);
  ASSERT_FALSE(ls.empty());
  EXPECT_EQ(ls[0].rfind("x,y,z,qw,qx,qy,qz,speed,laser", 0), 0u);
  std::vector<const ProgramTarget*> order;
  for (const auto& r : p.routines)
    for (const auto& t : r.targets) order.push_back(&t);
  ASSERT_EQ(ls.size(), order.size() + 1);
  for (std::size_t i = 0; i < order.size(); ++i) {
    const auto v = numbers_in(ls[i + 1]);
    ASSERT_GE(v.size(), 9u);
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    EXPECT_NEAR(q.norm(), 1.0, 1e-8);
    EXPECT_LT(angle_between(q, order[i]->orientation), 1e-7);
    EXPECT_NEAR(v[7], order[i]->speed_mm_s, 1e-3);
    EXPECT_EQ(v[8], order[i]->laser ? 1 : 0);
  }
}

// Replays each dialect's laser switching and checks it against the targets: during the move that
// ends at target i the laser is t.laser (off on the approach to a routine's first target), a
// dwell waits at a stop point with the laser on, an output is only set where the robot stands
// still (or by position), and every routine ends with the laser off.
namespace {
struct Replay {
  const Program& p;
  std::size_t routine = 0, next = 0;  // next target index expected
  bool laser = false;
  void move(int r, int i, bool during, bool stop) {
    ASSERT_EQ(static_cast<std::size_t>(r), routine + 1);
    ASSERT_EQ(static_cast<std::size_t>(i), next + 1);
    const ProgramTarget& t = p.routines[routine].targets[next];
    const bool want = next == 0 ? false : t.laser;
    EXPECT_EQ(during, want) << "routine " << r << " target " << i;
    if (t.fine || t.dwell_s > 0 || next + 1 == p.routines[routine].targets.size()) {
      EXPECT_TRUE(stop) << r << "_" << i;
    }
    ++next;
  }
  void dwell(double d) {
    ASSERT_GT(next, 0u);
    EXPECT_TRUE(laser);
    EXPECT_NEAR(d, p.routines[routine].targets[next - 1].dwell_s, 1e-3);
  }
  void end_routine() {
    EXPECT_EQ(next, p.routines[routine].targets.size());
    EXPECT_FALSE(laser) << "routine " << routine + 1 << " ends with the laser on";
    ++routine;
    next = 0;
    laser = false;
  }
};
}  // namespace

TEST(Post, LaserSwitchingReplaysTheTargets) {
  const Program p = fixture_program();
  {  // RAPID
    Replay rp{p};
    bool in_region = false, pending = false, last_stop = true;
    static const std::regex move(R"(^\s*(MoveL|MoveJ|TriggL) p(\d+)_(\d+), \w+, (?:(\w+), )?(\w+), )");
    for (const std::string& l : lines_of(write_rapid(p)[0].content)) {
      std::smatch m;
      if (l.find("PROC region_") != std::string::npos) in_region = true, last_stop = true;
      if (!in_region) continue;
      if (l.find("ENDPROC") != std::string::npos) {
        rp.end_routine();
        in_region = false;
      } else if (std::regex_search(l, m, move)) {
        const bool trig = m[1] == "TriggL";
        const bool stop = m[5] == "fine";
        if (trig) rp.laser = pending;  // TriggIO distance 0 \Start: at the start of the move
        rp.move(std::stoi(m[2]), std::stoi(m[3]), rp.laser, stop);
        last_stop = stop;
      } else if (l.find("TriggIO") != std::string::npos) {
        EXPECT_NE(l.find(", 0\\Start\\DOp:=doLaserOn, "), std::string::npos) << l;
        pending = l.find(", 1;") != std::string::npos;
      } else if (l.find("SetDO doLaserOn") != std::string::npos) {
        EXPECT_TRUE(last_stop) << "SetDO after a fly-by point: " << l;
        rp.laser = l.find(", 1;") != std::string::npos;
      } else if (l.find("WaitTime") != std::string::npos) {
        EXPECT_TRUE(last_stop);
        rp.dwell(numbers_in(l).back());
      }
    }
    EXPECT_EQ(rp.routine, p.routines.size());
  }
  {  // KRL: TRIGGER DISTANCE=0 switches at the start of the next LIN, DISTANCE=1 at its end.
    Replay rp{p};
    bool in_region = false;
    int at_start = -1, at_end = -1;
    bool last_stop = true;
    static const std::regex lin(R"(^\s*(?:LIN|PTP) P(\d+)_(\d+)( C_DIS)?$)");
    for (const std::string& l : lines_of(write_krl(p)[0].content)) {
      std::smatch m;
      if (l.rfind("DEF region_", 0) == 0) in_region = true, last_stop = true;
      if (!in_region) continue;
      if (l == "END") {
        rp.end_routine();
        in_region = false;
      } else if (l.find("TRIGGER WHEN DISTANCE=") != std::string::npos) {
        (l.find("DISTANCE=0") != std::string::npos ? at_start : at_end) = l.find("=TRUE") != std::string::npos;
      } else if (std::regex_search(l, m, lin)) {
        if (at_start >= 0) rp.laser = at_start == 1;
        const bool stop = !m[3].matched;
        rp.move(std::stoi(m[1]), std::stoi(m[2]), rp.laser, stop);
        if (at_end >= 0) {
          EXPECT_TRUE(stop) << l;
          rp.laser = at_end == 1;
        }
        at_start = at_end = -1;
        last_stop = stop;
      } else if (l.find("WAIT SEC") != std::string::npos) {
        EXPECT_TRUE(last_stop);
        rp.dwell(numbers_in(l).back());
      } else if (l.find("$OUT[1]=") != std::string::npos) {
        EXPECT_TRUE(last_stop) << l;
        rp.laser = l.find("=TRUE") != std::string::npos;
      }
    }
    EXPECT_EQ(rp.routine, p.routines.size());
  }
  {  // URScript: outputs only after a stop point (r=0).
    Replay rp{p};
    bool in_region = false, last_stop = true;
    int r = 0, i = 0;
    for (const std::string& l : lines_of(write_urscript(p).content)) {
      if (l.find("  def region_") == 0) in_region = true, last_stop = true, ++r, i = 0;
      if (!in_region) continue;
      if (l == "  end") {
        rp.end_routine();
        in_region = false;
      } else if (l.find("movel(") != std::string::npos || l.find("movej(") != std::string::npos) {
        const bool stop = l.find(", r=0)") != std::string::npos;
        rp.move(r, ++i, rp.laser, stop);
        last_stop = stop;
      } else if (l.find("set_standard_digital_out(1, ") != std::string::npos) {
        EXPECT_TRUE(last_stop) << l;
        rp.laser = l.find("True") != std::string::npos;
      } else if (l.find("sleep(") != std::string::npos) {
        rp.dwell(numbers_in(l).back());
      }
    }
    EXPECT_EQ(rp.routine, p.routines.size());
  }
}
