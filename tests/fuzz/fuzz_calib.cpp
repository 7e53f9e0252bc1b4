// libFuzzer target: the calibration inputs: point-pair CSV (read_point_pairs + calibrate +
// check_calibration) and calib.yaml (read_calibration_file). Bad bytes may only produce
// cleanpath::Error; a calibration that is computed must be a proper rigid transform with finite
// residuals, and its check must give a reason when it refuses.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "cleanpath/robot/calibration.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cleanpath::fuzz::run([&] {
    const auto pairs = cleanpath::read_point_pairs(cleanpath::fuzz::input_file(data, size, ".csv"));
    const cleanpath::Calibration c = cleanpath::calibrate(pairs, "fuzz.csv");
    const double det = c.scan_to_robot.linear().determinant();
    if (!std::isfinite(c.rms_mm) || std::fabs(det - 1) > 1e-6) {
      std::fprintf(stderr, "fuzz: calibration not rigid (det %g) or rms not finite\n", det);
      std::abort();
    }
    const cleanpath::CalibrationCheck k = cleanpath::check_calibration(pairs, c);  // its diagnosis fits too
    if (!std::isfinite(k.reflection_rms_mm) || (!k.ok && k.problem.empty())) {
      std::fprintf(stderr, "fuzz: calibration check without a finite reflection fit or a reason\n");
      std::abort();
    }
  });
  cleanpath::fuzz::run([&] { (void)cleanpath::read_calibration_file(cleanpath::fuzz::input_file(data, size, ".yaml")); });
  return 0;
}
