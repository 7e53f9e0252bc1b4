// CSV writer (post/csv.hpp).
#include "cleanpath/post/csv.hpp"

#include <fmt/format.h>

#include <iterator>

#include "post/common.hpp"

namespace cleanpath {

PostFile write_csv(const Program& p) {
  using post_detail::fixed;
  post_detail::validate(p, "csv", 64);
  std::string s = p.warning.empty() ? "" : "# " + post_detail::to_ascii(p.warning) + "\n";
  const bool table = p.turntable.present;  // the table angle per target (coordinated: it changes along a routine)
  s += table ? "x,y,z,qw,qx,qy,qz,speed,laser,fine,dwell,routine,turn_deg,table_deg\n"
             : "x,y,z,qw,qx,qy,qz,speed,laser,fine,dwell,routine,turn_deg\n";
  for (const Routine& r : p.routines)
    for (const ProgramTarget& t : r.targets) {
      const Eigen::Quaterniond q = post_detail::rounded_unit(t.orientation, 9);
      s += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{}", fixed(t.position.x(), 4), fixed(t.position.y(), 4),
                       fixed(t.position.z(), 4), fixed(q.w(), 9), fixed(q.x(), 9), fixed(q.y(), 9), fixed(q.z(), 9),
                       fixed(t.speed_mm_s, 3), t.laser ? 1 : 0, t.fine ? 1 : 0, fixed(t.dwell_s, 3), r.name,
                       fixed(r.turn_deg, 3));
      if (table) fmt::format_to(std::back_inserter(s), ",{}", fixed(t.table_deg, 4));
      s += '\n';
    }
  return {p.name + ".csv", std::move(s)};
}

}  // namespace cleanpath
