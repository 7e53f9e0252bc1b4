// libFuzzer target: the PCD reader (ascii, binary, binary_compressed / LZF, organized clouds).
#include "cleanpath/cloud/io.hpp"
#include "fuzz_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cleanpath::fuzz::run([&] {
    try {
      cleanpath::fuzz::check_cloud(cleanpath::read_pcd(cleanpath::fuzz::input_file(data, size, ".pcd")));
    } catch (const cleanpath::Error& e) {
      cleanpath::fuzz::check_message(e);
      throw;
    }
  });
  return 0;
}
