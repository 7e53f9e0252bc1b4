// libFuzzer target: the text reader (XYZ, CSV, PTS). The first byte picks the extension (which
// changes header and PTS handling); the rest is the file.
#include "cleanpath/cloud/io.hpp"
#include "fuzz_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace {
/// File content in a message is quote() (issue 15): nothing in it that quote() would escape.
void check_message(const cleanpath::Error& e) {
  const std::string_view m = e.what();
  const std::string q = cleanpath::quote(m, m.size());
  if (q.size() != m.size() + 2 || q.compare(1, m.size(), m) != 0) {
    std::fprintf(stderr, "fuzz: a control character or bad UTF-8 in the message: %s\n", q.c_str());
    std::abort();
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* const kExt[] = {".xyz", ".csv", ".pts", ".txt"};
  const char* ext = kExt[data[0] % 4];
  cleanpath::fuzz::run([&] {
    try {
      cleanpath::fuzz::check_cloud(cleanpath::read_text(cleanpath::fuzz::input_file(data + 1, size - 1, ext)));
    } catch (const cleanpath::Error& e) {
      check_message(e);
      throw;
    }
  });
  return 0;
}
