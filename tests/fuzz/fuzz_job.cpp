// libFuzzer target: the job YAML parser (duplicate-key scan, yaml-cpp, key lookup with suggestions,
// value ranges, combination checks) and the --set override parser; a job that parses must print
// and re-parse to the same YAML. The job VALUE paths too (issue 15): the first byte picks a key of
// job_keys() and the rest is its value, applied with --set and written into a job file; whatever
// is accepted must print, re-parse and survive the stages' own parameter checks.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cleanpath/job/config.hpp"
#include "cleanpath/plan/process.hpp"
#include "fuzz_support.hpp"

namespace {
void must_round_trip(const cleanpath::JobConfig& job) {
  const std::string yaml = cleanpath::job_to_yaml(job);
  if (cleanpath::job_to_yaml(cleanpath::parse_job(yaml, "printed.yaml")) != yaml) {
    std::fprintf(stderr, "fuzz: a parsed job does not survive print + parse:\n%s\n", yaml.c_str());
    std::abort();
  }
  // An accepted job never trips the process model's own checks (its values are in range).
  cleanpath::ProcessParams p = job.plan.process;
  p.line_mm = job.segment.h_mm;
  p.field_w_mm = job.segment.w_mm;
  (void)cleanpath::process_rates(p);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  cleanpath::fuzz::run([&] { must_round_trip(cleanpath::parse_job(text, "fuzz.yaml")); });
  cleanpath::fuzz::run([&] {
    cleanpath::JobConfig job;
    cleanpath::apply_override(job, text);
    must_round_trip(job);
  });
  if (size == 0) return 0;
  static const std::vector<cleanpath::JobKeyInfo> keys = cleanpath::job_keys();
  const cleanpath::JobKeyInfo& key = keys[data[0] % keys.size()];
  const std::string value = text.substr(1);
  cleanpath::fuzz::run([&] {
    cleanpath::JobConfig job;
    cleanpath::apply_override(job, key.name + "=" + value);
    must_round_trip(job);
  });
  cleanpath::fuzz::run([&] {
    const auto dot = key.name.find('.');
    const std::string yaml = key.name.substr(0, dot) + ":\n  " + key.name.substr(dot + 1) + ": " + value + "\n";
    must_round_trip(cleanpath::parse_job(yaml, "fuzz.yaml"));
  });
  return 0;
}
