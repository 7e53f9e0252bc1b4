// libFuzzer target: the PLY reader (ascii, binary both endians, faces), then mesh sampling; an
// Error's message must quote file content safely.
#include "cleanpath/cloud/io.hpp"
#include "fuzz_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cleanpath::fuzz::run([&] {
    try {
      const cleanpath::PointCloud c = cleanpath::read_ply(cleanpath::fuzz::input_file(data, size, ".ply"));
      cleanpath::fuzz::check_cloud(c);
      if (c.is_mesh()) cleanpath::fuzz::check_cloud(cleanpath::sample_mesh(c, {.points = 64}));
    } catch (const cleanpath::Error& e) {
      cleanpath::fuzz::check_message(e);
      throw;
    }
  });
  return 0;
}
