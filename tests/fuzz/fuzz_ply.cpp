// libFuzzer target: the PLY reader (ascii, binary both endians, faces), then mesh sampling; an
// Error's message must quote file content safely.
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
  cleanpath::fuzz::run([&] {
    try {
      const cleanpath::PointCloud c = cleanpath::read_ply(cleanpath::fuzz::input_file(data, size, ".ply"));
      cleanpath::fuzz::check_cloud(c);
      if (c.is_mesh()) cleanpath::fuzz::check_cloud(cleanpath::sample_mesh(c, {.points = 64}));
    } catch (const cleanpath::Error& e) {
      check_message(e);
      throw;
    }
  });
  return 0;
}
