#pragma once
// Helpers the dialect writers share: number formatting, identifiers, validation of a Program.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <string_view>
#include <vector>

#include "cleanpath/post/program.hpp"

namespace cleanpath::post_detail {

/// Fixed-point with `decimals` digits; never prints "-0.000".
std::string fixed(double v, int decimals);
/// Shortest round-trip-free form used for speeds in names: 120 -> "120", 120.5 -> "120_5".
std::string name_number(double v, int decimals);

/// Unit quaternion with w >= 0 (the same rotation; a deterministic sign).
Eigen::Quaterniond canonical(const Eigen::Quaterniond& q);
/// `canonical(q)` rounded to `decimals` digits and renormalised after the rounding, so the printed
/// digits are unit to ~10^-decimals.
Eigen::Quaterniond rounded_unit(const Eigen::Quaterniond& q, int decimals);

/// [A-Za-z][A-Za-z0-9_]* of at most max_len characters.
bool is_identifier(std::string_view s, std::size_t max_len);

/// Throws Error "post <dialect>: ..." for a program no dialect can represent: empty routine list,
/// an empty routine, a non-finite number, a non-positive speed, a negative dwell or zone, a zero
/// quaternion, names that are not identifiers of at most `max_ident` characters.
void validate(const Program& p, const std::string& dialect, std::size_t max_ident);

/// The work object in the robot base with the turntable at `table_deg` (Program::turntable):
/// base_to_table * Rz(table_deg) * base_to_table^-1 * base_to_wobj; base_to_wobj without a table.
/// For dialects that cannot drive the table and place each routine's targets in a fixed frame.
Eigen::Isometry3d wobj_on_table(const Program& p, double table_deg);

/// Header comment lines split at newlines (a comment never spans lines). With `ascii`, bytes past
/// 7-bit ASCII become '?' ("m²" becomes "m2"): RAPID and KRL files are not UTF-8 on the controller.
/// (Program::warning first when set.)
std::vector<std::string> header_lines(const Program& p, bool ascii = false);
/// `s` in printable ASCII for controller comments: control characters become spaces, each UTF-8
/// sequence one '?' (superscript two and three keep their digit).
std::string to_ascii(const std::string& s);

}  // namespace cleanpath::post_detail
