// ABB RAPID writer (post/rapid.hpp). Data layouts follow the RAPID reference manual:
//   tooldata  [robhold, tframe [[x,y,z],[q1..q4]], tload [mass, cog [x,y,z], aom [q1..q4], ix, iy, iz]]
//   wobjdata  [robhold, ufprog, ufmec, uframe [[x,y,z],[q]], oframe [[x,y,z],[q]]]
//   speeddata [v_tcp mm/s, v_ori deg/s, v_leax mm/s, v_reax deg/s]
//   zonedata  [finep, pzone_tcp, pzone_ori, pzone_eax, zone_ori, zone_leax, zone_reax]
//   robtarget [[x,y,z], [q1,q2,q3,q4], [cf1,cf4,cf6,cfx], [eax_a..eax_f]]
//   jointtarget [[rax_1..rax_6], [eax_a..eax_f]] (degrees)
// and the controller's SYS.cfg format for CAB_TASK_MODULES and CAB_EXEC_HOOKS (event routines).
#include "cleanpath/post/rapid.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "cleanpath/core/error.hpp"
#include "post/common.hpp"

namespace cleanpath {
namespace {
using post_detail::fixed;

constexpr int kPos = 3;   // mm: 1 um
constexpr int kQuat = 9;  // >= 7 asked; 9 keeps the printed norm within 1e-8 of 1
constexpr std::size_t kIdent = 32;
constexpr const char* kTrigOn = "trLaserOn";
constexpr const char* kTrigOff = "trLaserOff";
constexpr const char* kAnswer = "nAnswer";

std::string quat_text(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond u = post_detail::rounded_unit(q, kQuat);
  return fmt::format("[{},{},{},{}]", fixed(u.w(), kQuat), fixed(u.x(), kQuat), fixed(u.y(), kQuat),
                     fixed(u.z(), kQuat));
}
std::string vec_text(const Eigen::Vector3d& v, int d = kPos) {
  return fmt::format("[{},{},{}]", fixed(v.x(), d), fixed(v.y(), d), fixed(v.z(), d));
}
std::string pose_text(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  return fmt::format("[{},{}]", vec_text(p), quat_text(q));
}

std::string extax_text(const Program& p, double table_deg) {
  return p.turntable.present ? fmt::format("[{},9E9,9E9,9E9,9E9,9E9]", fixed(table_deg, 4)) : "[9E9,9E9,9E9,9E9,9E9,9E9]";
}

// One target: its robtarget declaration and the instructions that reach it.
struct Block {
  std::string robtarget;
  std::vector<std::string> lines;
};

class Writer {
 public:
  Writer(const Program& p, const RapidParams& params) : p_(p), params_(params) {
    post_detail::validate(p, "rapid", kIdent);
    if (params.max_module_lines < 50) fail("post rapid: max_module_lines must be at least 50");
    zone_ = zone_name(p.zone_mm);
    for (const Routine& r : p.routines) {
      for (std::size_t i = 0; i < r.targets.size(); ++i)
        speed_name(i == 0 ? p.travel_speed_mm_s : r.targets[i].speed_mm_s);
    }
    for (std::size_t r = 0; r < p.routines.size(); ++r) blocks_.push_back(routine_blocks(r));
    home_targets();
    check_names();
  }

  std::vector<PostFile> write() {
    // One module when it fits.
    std::vector<std::string> single = module_head(p_.name, true);
    data_lines(single);
    for (const auto& rb : blocks_)
      for (const Block& b : rb) single.push_back(b.robtarget);
    main_proc(single, {});
    for (std::size_t r = 0; r < blocks_.size(); ++r) proc(single, p_.routines[r].name, blocks_[r], 0, blocks_[r].size());
    single.push_back("ENDMODULE");
    std::vector<PostFile> files;
    if (single.size() <= params_.max_module_lines) files = {file(p_.name, single)};
    else files = split();
    files.push_back(laser_module());
    files.push_back(laser_cfg());
    return files;
  }

  std::string laser_off_name() const { return p_.name + "_laser_off"; }
  std::string laser_module_name() const { return p_.name + "_laser"; }

  // The system module with the laser-off event routine (always loaded: CAB_TASK_MODULES).
  PostFile laser_module() const {
    std::vector<std::string> m{fmt::format("MODULE {}(SYSMODULE,NOSTEPIN)", laser_module_name())};
    if (!p_.warning.empty()) m.push_back("  ! " + post_detail::to_ascii(p_.warning));
    m.push_back(fmt::format("  ! Program {}: switches the laser off on every stop, quick stop, reset and power-on.", p_.name));
    m.push_back(fmt::format("  ! Registered as an event routine by {}_SYS.cfg (CAB_EXEC_HOOKS).", p_.name));
    m.push_back(fmt::format("  PROC {}()", laser_off_name()));
    m.push_back(fmt::format("    SetDO {}, 0;", p_.laser_signal));
    m.push_back("  ENDPROC");
    m.push_back("ENDMODULE");
    PostFile f = file(laser_module_name(), m);
    f.name = laser_module_name() + ".sys";
    return f;
  }

  // The SYS.cfg fragment (Load parameters, "if no duplicates"): load the module, hook the routine.
  PostFile laser_cfg() const {
    // No comment lines ('#' is the controller's type separator) but the forced mark, where a
    // separator stands anyway.
    std::vector<std::string> c{"SYS:CFG_1.0:6:0::", "#"};
    if (!p_.warning.empty()) c.push_back("# " + post_detail::to_ascii(p_.warning));
    c.insert(c.end(), {"CAB_TASK_MODULES:", "",
                               fmt::format("      -File \"HOME:/{}/{}.sys\" -ModName \"{}\" -Task \"T_ROB1\"", p_.name,
                                           laser_module_name(), laser_module_name()),
                               "#", "CAB_EXEC_HOOKS:"});
    for (const char* shelf : {"STOP", "QSTOP", "RESET", "POWER_ON"}) {
      c.push_back("");
      c.push_back(fmt::format("      -Routine \"{}\" -Shelf \"{}\" -Task \"T_ROB1\"", laser_off_name(), shelf));
    }
    c.push_back("#");
    PostFile f = file(p_.name, c);
    f.name = p_.name + "_SYS.cfg";
    return f;
  }

 private:
  struct Part {
    std::size_t routine, begin, end;
    std::string name;
  };

  std::vector<PostFile> split() {
    // Greedy packing of target blocks into modules of at most max_module_lines lines.
    const std::size_t limit = params_.max_module_lines;
    std::vector<std::vector<Part>> modules(1);
    // MODULE, comment, ENDMODULE (and the forced mark's line).
    const std::size_t head = 3 + (p_.warning.empty() ? 0 : 1);
    std::size_t used = head;
    for (std::size_t r = 0; r < blocks_.size(); ++r) {
      bool part_open = false;
      for (std::size_t i = 0; i < blocks_[r].size(); ++i) {
        const std::size_t cost = 1 + blocks_[r][i].lines.size() + (part_open ? 0 : 2);
        if (used + cost > limit) {
          modules.emplace_back();
          used = head;
          part_open = false;
        }
        if (!part_open) {
          modules.back().push_back({r, i, i, {}});
          used += 2;
          part_open = true;
        }
        used += 1 + blocks_[r][i].lines.size();
        modules.back().back().end = i + 1;
      }
    }
    // Name the parts: a routine in one part keeps its name, else <routine>_p<k>.
    std::map<std::size_t, std::vector<Part*>> parts_of;
    for (auto& m : modules)
      for (Part& part : m) parts_of[part.routine].push_back(&part);
    std::vector<std::vector<std::string>> wrappers(blocks_.size());
    for (auto& [r, parts] : parts_of) {
      const std::string& base = p_.routines[r].name;
      if (parts.size() == 1) {
        parts[0]->name = base;
        continue;
      }
      for (std::size_t k = 0; k < parts.size(); ++k) {
        parts[k]->name = fmt::format("{}_p{}", base, k + 1);
        if (!post_detail::is_identifier(parts[k]->name, kIdent))
          fail(fmt::format("post rapid: routine part name '{}' is longer than {} characters",
                           parts[k]->name, kIdent));
        wrappers[r].push_back(parts[k]->name);
      }
    }
    std::vector<PostFile> files;
    std::vector<std::string> main = module_head(p_.name, true);
    main.push_back(fmt::format("  ! The targets and routines are in modules {}_1 to {}_{}: load all of "
                               "them into this task.", p_.name, p_.name, modules.size()));
    data_lines(main);
    main_proc(main, wrappers);
    main.push_back("ENDMODULE");
    if (main.size() > limit)
      fail(fmt::format("post rapid: the main module needs {} lines (limit {}): too many routines",
                       main.size(), limit));
    files.push_back(file(p_.name, main));
    for (std::size_t k = 0; k < modules.size(); ++k) {
      const std::string name = fmt::format("{}_{}", p_.name, k + 1);
      if (!post_detail::is_identifier(name, kIdent))
        fail(fmt::format("post rapid: module name '{}' is longer than {} characters", name, kIdent));
      std::vector<std::string> m = module_head(name, false);
      m.push_back(fmt::format("  ! Module {} of {} of program {} (main, data: module {}).", k + 1,
                              modules.size(), p_.name, p_.name));
      for (const Part& part : modules[k])
        for (std::size_t i = part.begin; i < part.end; ++i) m.push_back(blocks_[part.routine][i].robtarget);
      for (const Part& part : modules[k]) proc(m, part.name, blocks_[part.routine], part.begin, part.end);
      m.push_back("ENDMODULE");
      files.push_back(file(name, m));
    }
    return files;
  }

  static PostFile file(const std::string& module, const std::vector<std::string>& lines) {
    std::string s;
    std::size_t n = 0;
    for (const auto& l : lines) n += l.size() + 1;
    s.reserve(n);
    for (const auto& l : lines) {
      s += l;
      s += '\n';
    }
    return {module + ".mod", std::move(s)};
  }

  std::vector<std::string> module_head(const std::string& name, bool with_header) const {
    std::vector<std::string> out{fmt::format("MODULE {}", name)};
    if (!with_header) {
      if (!p_.warning.empty()) out.push_back("  ! " + post_detail::to_ascii(p_.warning));
      return out;
    }
    for (const std::string& h : post_detail::header_lines(p_, true)) out.push_back("  ! " + h);
    if (!p_.robot_model.empty()) out.push_back("  ! robot: " + p_.robot_model);
    out.push_back(fmt::format("  ! Laser off on every stop: copy {}.sys to HOME:/{}/ and load {}_SYS.cfg (Configuration > "
                              "File > Load Parameters), then restart the controller.", laser_module_name(), p_.name, p_.name));
    if (p_.turntable.present) {
      const Eigen::Quaterniond q(p_.turntable.base_to_table.rotation());
      out.push_back(fmt::format("  ! Turntable {} ({}): its base frame must be calibrated to {} in the robot base frame "
                                "(world = robot base); eax_a is its angle (deg).", p_.turntable.unit,
                                p_.turntable.coordinated ? "coordinated" : "indexed",
                                pose_text(p_.turntable.base_to_table.translation(), q)));
    }
    return out;
  }

  void data_lines(std::vector<std::string>& out) const {
    const ToolData& t = p_.tool;
    out.push_back(fmt::format("  PERS tooldata {} := [TRUE,{},[{},{},[1,0,0,0],0,0,0]];", t.name,
                              pose_text(t.tcp_mm, t.tcp_orientation), fixed(std::max(t.mass_kg, 0.001), 3),
                              vec_text(t.cog_mm)));
    if (p_.turntable.present) {
      // Coordinated with the table: the user frame is the table's (moved by the system), the object
      // frame the part on it.
      const Eigen::Isometry3d oframe = p_.turntable.base_to_table.inverse() * p_.base_to_wobj;
      out.push_back(fmt::format("  PERS wobjdata {} := [FALSE,FALSE,\"{}\",[[0,0,0],[1,0,0,0]],{}];", p_.wobj_name,
                                p_.turntable.unit, pose_text(oframe.translation(), Eigen::Quaterniond(oframe.rotation()))));
    } else {
      const Eigen::Quaterniond wq(p_.base_to_wobj.rotation());
      out.push_back(fmt::format("  PERS wobjdata {} := [FALSE,TRUE,\"\",{},[[0,0,0],[1,0,0,0]]];", p_.wobj_name,
                                pose_text(p_.base_to_wobj.translation(), wq)));
    }
    for (const auto& [name, deg] : homes_)
      out.push_back(fmt::format("  CONST jointtarget {} := [[{},{},{},{},{},{}],{}];", name, fixed(p_.home_deg[0], 4),
                                fixed(p_.home_deg[1], 4), fixed(p_.home_deg[2], 4), fixed(p_.home_deg[3], 4),
                                fixed(p_.home_deg[4], 4), fixed(p_.home_deg[5], 4), extax_text(p_, deg)));
    for (const auto& [key, name] : speeds_)
      out.push_back(fmt::format("  CONST speeddata {} := [{},500,5000,1000];", name, fixed(key / 10.0, 1)));
    if (zone_declared_) {
      const double z = p_.zone_mm;  // the proportions of the predefined z1
      out.push_back(fmt::format("  CONST zonedata {} := [FALSE,{},{},{},{},{},{}];", zone_, fixed(z, 3),
                                fixed(z, 3), fixed(z, 3), fixed(0.1 * z, 3), fixed(z, 3), fixed(0.1 * z, 3)));
    }
    out.push_back(fmt::format("  VAR triggdata {};", kTrigOn));
    out.push_back(fmt::format("  VAR triggdata {};", kTrigOff));
    out.push_back(fmt::format("  VAR num {} := 0;", kAnswer));
  }

  void main_proc(std::vector<std::string>& out, const std::vector<std::vector<std::string>>& wrappers) const {
    const std::string& v = speeds_.at(speed_key(p_.travel_speed_mm_s));
    const std::string tool = p_.tool.name;
    out.push_back("  PROC main()");
    out.push_back(p_.conf_off ? "    ConfL\\Off;" : "    ConfL\\On;");
    out.push_back(p_.sing_wrist ? "    SingArea\\Wrist;" : "    SingArea\\Off;");
    out.push_back(fmt::format("    SetDO {}, 0;", p_.laser_signal));
    if (p_.turntable.present) out.push_back(fmt::format("    ActUnit {};", p_.turntable.unit));
    if (!p_.laser_ready.empty()) {
      out.push_back(fmt::format("    TPWrite \"Waiting for {} (laser ready)\";", p_.laser_ready));
      out.push_back(fmt::format("    WaitDI {}, 1;", p_.laser_ready));
    }
    const bool prompts = !p_.turntable.present && p_.routines.size() > 1;
    for (std::size_t r = 0; r < p_.routines.size(); ++r) {
      const Routine& rt = p_.routines[r];
      if (r == 0 || rt.home_before) out.push_back(fmt::format("    MoveAbsJ {}, {}, fine, {};", home_name(r), v, tool));
      if (prompts) {
        // Absolute, so a restart asks for the right angle (the mark: the part's azimuth zero).
        out.push_back(fmt::format("    TPWrite \"Turn the part to {} deg (mark at 0 deg)\";", fixed(rt.turn_deg, 2)));
        out.push_back(fmt::format("    TPReadFK {}, \"Part at {} deg? OK runs {}\", stEmpty, stEmpty, stEmpty, "
                                  "stEmpty, \"OK\";", kAnswer, fixed(rt.turn_deg, 2), rt.name));
      }
      out.push_back(fmt::format("    {};", rt.name));
    }
    out.push_back(fmt::format("    MoveAbsJ {}, {}, fine, {};", home_name(p_.routines.size()), v, tool));
    if (p_.turntable.present) out.push_back(fmt::format("    DeactUnit {};", p_.turntable.unit));
    out.push_back("  ENDPROC");
    for (std::size_t r = 0; r < wrappers.size(); ++r) {
      if (wrappers[r].empty()) continue;
      out.push_back(fmt::format("  PROC {}()", p_.routines[r].name));
      for (const std::string& w : wrappers[r]) out.push_back(fmt::format("    {};", w));
      out.push_back("  ENDPROC");
    }
  }

  // The home jointtargets: one without a turntable; with one, one per table angle used (before
  // routine r, at its first target's angle; `routines.size()`: the end, at the last angle).
  void home_targets() {
    for (std::size_t r = 0; r <= p_.routines.size(); ++r) {
      const bool end = r == p_.routines.size();
      if (!end && r > 0 && !p_.routines[r].home_before) continue;  // home always first
      const double deg = !p_.turntable.present ? 0.0
                         : end                 ? p_.routines.back().targets.back().table_deg
                                               : p_.routines[r].targets.front().table_deg;
      const std::string name = home_key(deg);
      homes_.emplace(name, deg);
      home_index_[r] = name;
    }
  }
  std::string home_key(double deg) const {
    if (!p_.turntable.present) return "jHome";
    // jHome_90, jHome_m45 (m: minus), jHome_22_5.
    std::string n = post_detail::name_number(std::abs(deg), 2);
    return fmt::format("jHome_{}{}", deg < 0 && n != "0" ? "m" : "", n);
  }
  const std::string& home_name(std::size_t r) const { return home_index_.at(r); }

  static void proc(std::vector<std::string>& out, const std::string& name, const std::vector<Block>& blocks,
                   std::size_t begin, std::size_t end) {
    out.push_back(fmt::format("  PROC {}()", name));
    for (std::size_t i = begin; i < end; ++i)
      out.insert(out.end(), blocks[i].lines.begin(), blocks[i].lines.end());
    out.push_back("  ENDPROC");
  }

  // The names we generate must not meet the program's own names (one task, one name space).
  void check_names() const {
    std::set<std::string> taken = {"trlaseron", "trlaseroff", "nanswer", "main", lower(p_.name), lower(laser_off_name()),
                                   lower(laser_module_name())};
    for (const auto& [name, deg] : homes_) taken.insert(lower(name));
    for (const auto& [key, name] : speeds_) taken.insert(lower(name));
    if (zone_declared_) taken.insert(lower(zone_));
    std::vector<std::string> own{p_.tool.name, p_.wobj_name};
    for (const Routine& r : p_.routines) own.push_back(r.name);
    std::set<std::string> seen;
    for (const std::string& n : own) {
      const std::string l = lower(n);
      bool robtarget_like = l.size() > 1 && l[0] == 'p' && l.find('_') != std::string::npos;
      for (std::size_t i = 1; i < l.size() && robtarget_like; ++i)
        robtarget_like = std::isdigit(static_cast<unsigned char>(l[i])) || (l[i] == '_' && i > 1);
      if (taken.count(l) || robtarget_like || !seen.insert(l).second)
        fail(fmt::format("post rapid: the name '{}' is used twice or clashes with a generated name (robtargets "
                         "p<r>_<i>, speeddata vcp*, jHome*, {}, {}, {}, main, the module names)", n, kTrigOn, kTrigOff, kAnswer));
    }
  }
  static std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }

  std::string zone_name(double zone) {
    if (zone <= 0) return "fine";
    for (int z : {1, 5, 10, 15, 20, 30, 40, 50, 60, 80, 100, 150, 200})
      if (std::abs(zone - z) < 1e-9) return fmt::format("z{}", z);
    zone_declared_ = true;
    return "zcp" + post_detail::name_number(zone, 3);
  }

  static long long speed_key(double v) { return std::max(1LL, std::llround(v * 10)); }  // 0.1 mm/s resolution
  const std::string& speed_name(double v) {
    const long long key = speed_key(v);
    auto it = speeds_.find(key);
    if (it == speeds_.end()) it = speeds_.emplace(key, "vcp" + post_detail::name_number(key / 10.0, 1)).first;
    return it->second;
  }

  std::vector<Block> routine_blocks(std::size_t r) {
    const Routine& rt = p_.routines[r];
    const std::string tool_wobj = fmt::format("{}\\WObj:={}", p_.tool.name, p_.wobj_name);
    const std::string& sig = p_.laser_signal;
    std::vector<Block> out;
    bool laser = false;      // output state at the start of the next move
    bool prev_fine = true;   // the routine starts standing still
    for (std::size_t i = 0; i < rt.targets.size(); ++i) {
      const ProgramTarget& t = rt.targets[i];
      const bool first = i == 0, last = i + 1 == rt.targets.size();
      const bool fine = t.fine || t.dwell_s > 0 || last || zone_ == "fine";
      const std::string name = rapid_target_name(r, i);
      Block b;
      b.robtarget = fmt::format("  CONST robtarget {} := [{},{},[{},{},{},{}],{}];", name, vec_text(t.position),
                                quat_text(t.orientation), t.conf[0], t.conf[1], t.conf[2], t.conf[3],
                                extax_text(p_, t.table_deg));
      const std::string& v = speed_name(first ? p_.travel_speed_mm_s : t.speed_mm_s);
      const std::string z = fine ? "fine" : zone_;
      const bool want = first ? false : t.laser;
      if (first) {
        // The approach point on the tool axis, by a joint move (from home or the last retract).
        b.lines.push_back(fmt::format("    MoveJ {}, {}, {}, {};", name, v, z, tool_wobj));
      } else if (want != laser && prev_fine) {
        b.lines.push_back(fmt::format("    SetDO {}, {};", sig, want ? 1 : 0));  // standing at a fine point
        b.lines.push_back(fmt::format("    MoveL {}, {}, {}, {};", name, v, z, tool_wobj));
      } else if (want != laser) {
        const char* trig = want ? kTrigOn : kTrigOff;  // switch where the move starts, by position
        b.lines.push_back(fmt::format("    TriggIO {}, 0\\Start\\DOp:={}, {};", trig, sig, want ? 1 : 0));
        b.lines.push_back(fmt::format("    TriggL {}, {}, {}, {}, {};", name, v, trig, z, tool_wobj));
      } else {
        b.lines.push_back(fmt::format("    MoveL {}, {}, {}, {};", name, v, z, tool_wobj));
      }
      laser = want;
      if (t.dwell_s > 0) {
        if (!laser) b.lines.push_back(fmt::format("    SetDO {}, 1;", sig));
        laser = true;
        b.lines.push_back(fmt::format("    WaitTime\\InPos, {};", fixed(t.dwell_s, 3)));
      }
      if (last && laser) b.lines.push_back(fmt::format("    SetDO {}, 0;", sig));
      prev_fine = fine;
      out.push_back(std::move(b));
    }
    return out;
  }

  const Program& p_;
  RapidParams params_;
  std::string zone_;
  bool zone_declared_ = false;
  std::map<long long, std::string> speeds_;
  std::vector<std::vector<Block>> blocks_;
  std::map<std::string, double> homes_;          // jointtarget name -> table angle
  std::map<std::size_t, std::string> home_index_;  // routine (size(): the end) -> its home jointtarget
};

}  // namespace

std::vector<PostFile> write_rapid(const Program& program, const RapidParams& params) {
  return Writer(program, params).write();
}

}  // namespace cleanpath
