#pragma once
// Shared pieces of the program checkers (post/check.hpp): the per-dialect entry points and small
// text helpers. Every checker appends ProgramProblem{file, line, message}.
#include <string>
#include <string_view>
#include <vector>

#include "cleanpath/post/check.hpp"

namespace cleanpath::check_detail {

struct Source {
  std::string name;                 ///< as given (printed in problems)
  std::string stem;                 ///< file name without folder and extension
  std::string text;
  std::vector<std::string_view> lines;  ///< without '\n' (and without a trailing '\r')
};
/// Name, stem and text; then index_lines() once the Source is where it stays (the line views
/// point into `text`, so moving a Source with a short text would leave them dangling).
Source make_source(const PostFile& f);
void index_lines(Source& s);

using Problems = std::vector<ProgramProblem>;

/// Problems common to every dialect: no trailing newline.
void check_trailing_newline(const Source& s, Problems& out);

std::string lower(std::string_view s);
/// strtod over the whole token; false when it is not a number.
bool parse_number(std::string_view s, double& v);
bool is_nonfinite_word(std::string_view s);  ///< nan, inf, infinity (any case)

/// Whether a number literal starts at l[i]: a digit, or '.' and a digit (RAPID and KRL alike).
bool number_starts(std::string_view l, std::size_t i);
/// The end of the number literal starting at l[i]: digits and '.', then an exponent (e/E, an
/// optional sign, digits) when a complete one follows.
std::size_t number_end(std::string_view l, std::size_t i);

void check_rapid(const std::vector<const Source*>& files, const CheckProgramParams& p, Problems& out);
void check_krl(const std::vector<const Source*>& files, const CheckProgramParams& p, Problems& out);
void check_urscript(const Source& file, const CheckProgramParams& p, Problems& out);
void check_csv(const Source& file, const CheckProgramParams& p, Problems& out);
/// A SYS.cfg fragment: the SYS:CFG header, CAB_EXEC_HOOKS rows (-Routine, a known -Shelf, -Task)
/// whose routine is a PROC without parameters of the RAPID files given with it, CAB_TASK_MODULES
/// rows (-File, -ModName) whose module is one of them (both cross-checks only when RAPID files
/// are given).
void check_cfg(const Source& file, const std::vector<const Source*>& rapid, Problems& out);

}  // namespace cleanpath::check_detail
