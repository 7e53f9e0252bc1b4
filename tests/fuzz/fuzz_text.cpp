// libFuzzer target: the text reader (XYZ, CSV, PTS). The first byte picks the extension (which
// changes header and PTS handling); the rest is the file.
#include "cleanpath/cloud/io.hpp"
#include "fuzz_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* const kExt[] = {".xyz", ".csv", ".pts", ".txt"};
  const char* ext = kExt[data[0] % 4];
  cleanpath::fuzz::run([&] {
    try {
      cleanpath::fuzz::check_cloud(cleanpath::read_text(cleanpath::fuzz::input_file(data + 1, size - 1, ext)));
    } catch (const cleanpath::Error& e) {
      cleanpath::fuzz::check_message(e);
      throw;
    }
  });
  return 0;
}
