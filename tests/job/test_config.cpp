#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include <fmt/format.h>

#include "cleanpath/core/error.hpp"
#include "cleanpath/job/config.hpp"
#include "cleanpath/job/pipeline.hpp"
#include "support/test_support.hpp"

using namespace cleanpath;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST(JobConfig, DefaultsMatchThePaper) {
  const JobConfig j;
  EXPECT_EQ(j.preprocess.sor.k, 50);           // paper 2.1.2: 50 nearest neighbours
  EXPECT_DOUBLE_EQ(j.preprocess.sor.std_mul, 1.0);  // T = mu + 1 sigma
  EXPECT_NEAR(j.segment.theta_rad * 180 / std::numbers::pi, 36.87, 1e-9);  // paper section 3
  EXPECT_DOUBLE_EQ(j.segment.h_mm, 100.0);
}

TEST(JobConfig, YamlSetsNestedKeysInFileUnits) {
  const JobConfig j = parse_job(
      "preprocess:\n  voxel_mm: 2.5\n  sor_k: 30\n  sor: false\n"
      "segment:\n  theta_deg: 30\n  layering: paper\n  w_mm: 80\n"
      "align:\n  axis: \"0,0,1\"\n  azimuth_ref: [1, 1, 0]\n",
      "job.yaml");
  EXPECT_EQ(j.preprocess.voxel.leaf_mm, Eigen::Vector3d::Constant(2.5));
  EXPECT_EQ(j.preprocess.sor.k, 30);
  EXPECT_FALSE(j.preprocess.sor.enabled);
  EXPECT_NEAR(j.segment.theta_rad, std::numbers::pi / 6, 1e-12);  // degrees in the file, radians inside
  EXPECT_EQ(j.segment.layering, Layering::paper);
  EXPECT_DOUBLE_EQ(j.segment.w_mm, 80);
  EXPECT_EQ(j.align.mode, AxisMode::given);
  ASSERT_TRUE(j.align.azimuth_ref.has_value());
}

TEST(JobConfig, SetOverridesWin) {
  JobConfig j = parse_job("segment:\n  h_mm: 120\n", "job.yaml");
  apply_override(j, "segment.h_mm=80");
  apply_override(j, "preprocess.voxel_xyz_mm=[1, 2, 3]");
  EXPECT_DOUBLE_EQ(j.segment.h_mm, 80);
  EXPECT_EQ(j.preprocess.voxel.leaf_mm, Eigen::Vector3d(1, 2, 3));
}

TEST(JobConfig, UnknownKeyIsRejectedWithASuggestion) {
  const std::string e = error_of([] { parse_job("segment:\n  h_m: 100\n", "job.yaml"); });
  EXPECT_TRUE(contains(e, "job.yaml")) << e;
  EXPECT_TRUE(contains(e, "unknown key")) << e;
  EXPECT_TRUE(contains(e, "did you mean 'segment.h_mm'")) << e;
  const std::string e2 = error_of([] {
    JobConfig j;
    apply_override(j, "preprocess.sor_kk=3");
  });
  EXPECT_TRUE(contains(e2, "preprocess.sor_k")) << e2;
}

TEST(JobConfig, BadValuesNameTheKey) {
  struct Case {
    const char* yaml;
    const char* key;
    const char* what;
  };
  for (const Case& c : {Case{"segment:\n  h_mm: -5\n", "segment.h_mm", "out of range [10, 1000] mm"},
                        Case{"segment:\n  theta_deg: 90\n", "segment.theta_deg", "out of range [0, 80] degrees"},
                        Case{"segment:\n  overlap: 1\n", "segment.overlap", "out of range [0, 0.9]"},
                        Case{"segment:\n  layering: spiral\n", "segment.layering", "adaptive"},
                        Case{"preprocess:\n  sor_k: 0\n", "preprocess.sor_k", "out of range [1, 500]"},
                        Case{"preprocess:\n  sor_k: many\n", "preprocess.sor_k", "integer"},
                        Case{"preprocess:\n  voxel_mm: [1, 2]\n", "preprocess.voxel_mm", "number"},
                        Case{"align:\n  axis: sideways\n", "align.axis", "sideways"},
                        Case{"align:\n  azimuth_ref: [0, 0, 0]\n", "align.azimuth_ref", "zero"}}) {
    const std::string e = error_of([&] { parse_job(c.yaml, "job.yaml"); });
    EXPECT_TRUE(contains(e, "job.yaml")) << c.yaml << " -> " << e;
    EXPECT_TRUE(contains(e, c.key)) << c.yaml << " -> " << e;
    EXPECT_TRUE(contains(e, c.what)) << c.yaml << " -> " << e;
  }
}

TEST(JobConfig, MalformedYamlReportsTheLine) {
  const std::string e = error_of([] { parse_job("segment:\n  h_mm: [1, 2\n", "job.yaml"); });
  EXPECT_TRUE(contains(e, "job.yaml: not valid YAML")) << e;
  EXPECT_TRUE(contains(e, "line")) << e;
  EXPECT_TRUE(contains(error_of([] { parse_job("- 1\n- 2\n", "j.yaml"); }), "map of sections"));
  EXPECT_TRUE(contains(error_of([] { load_job("/nonexistent/job.yaml"); }), "not found"));
}

TEST(JobConfig, PrintedJobParsesBackToTheSameJob) {
  JobConfig j;
  apply_override(j, "segment.theta_deg=41.5");
  apply_override(j, "preprocess.voxel_xyz_mm=[1.5, 2, 2.5]");
  apply_override(j, "align.axis=paper");
  const std::string yaml = job_to_yaml(j);
  const JobConfig k = parse_job(yaml, "printed");
  EXPECT_EQ(job_to_yaml(k), yaml);
  EXPECT_NEAR(k.segment.theta_rad, j.segment.theta_rad, 1e-12);
  EXPECT_EQ(k.preprocess.voxel.leaf_mm, j.preprocess.voxel.leaf_mm);
  EXPECT_EQ(k.align.mode, AxisMode::paper);
  // Every key appears once, with a comment.
  for (const auto& key : job_keys()) {
    const std::string leaf = key.name.substr(key.name.find('.') + 1) + ":";
    EXPECT_TRUE(contains(yaml, leaf)) << key.name;
    EXPECT_FALSE(key.doc.empty()) << key.name;
  }
}

// safety.max_calibration_rms_mm against the RMS a calib.yaml recorded (issue 14).
TEST(JobConfig, CalibrationRmsLimit) {
  test::TempDir dir;
  const std::string m = "scan_to_robot: [1, 0, 0, 2200, 0, 1, 0, 0, 0, 0, 1, 25, 0, 0, 0, 1]\n";
  test::write_bytes(dir / "over.yaml", m + "rms_mm: 1.5\n");
  test::write_bytes(dir / "old.yaml", m);  // no recorded RMS: hand-written or older
  test::write_bytes(dir / "job.yaml", "robot:\n  calibration: over.yaml\n");
  EXPECT_DOUBLE_EQ(JobConfig{}.safety.max_calibration_rms_mm, 1.0);

  JobConfig j = load_job(dir / "job.yaml");
  ASSERT_TRUE(j.robot.calibration_rms_mm);
  EXPECT_DOUBLE_EQ(*j.robot.calibration_rms_mm, 1.5);
  try {
    check_calibration_limit(j);
    ADD_FAILURE() << "1.5 mm passed a 1 mm limit";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), (dir / "over.yaml").string());
    EXPECT_TRUE(contains(e.message(), "RMS residual 1.5 mm")) << e.what();
    EXPECT_TRUE(contains(e.message(), "safety.max_calibration_rms_mm = 1 mm")) << e.what();
  }
  apply_override(j, "safety.max_calibration_rms_mm=1.5");  // at the limit: accepted
  EXPECT_NO_THROW(check_calibration_limit(j));
  apply_override(j, "safety.max_calibration_rms_mm=1.49");
  EXPECT_THROW(check_calibration_limit(j), Error);
  // Old files and inline matrices record no RMS: not checked, whatever the limit.
  apply_override(j, "robot.calibration=" + (dir / "old.yaml").string());
  EXPECT_FALSE(j.robot.calibration_rms_mm);
  EXPECT_NO_THROW(check_calibration_limit(j));
  apply_override(j, "robot.calibration=" + (dir / "over.yaml").string());
  apply_override(j, "robot.calibration=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]");
  EXPECT_FALSE(j.robot.calibration_rms_mm);
  EXPECT_NO_THROW(check_calibration_limit(j));
  apply_override(j, "robot.calibration=null");
  EXPECT_FALSE(j.robot.calibration_rms_mm);
  // The key itself: > 0, printed with the others.
  EXPECT_TRUE(contains(error_of([&] { apply_override(j, "safety.max_calibration_rms_mm=0"); }), "out of range [0.001, 100] mm"));
  EXPECT_TRUE(contains(job_to_yaml(JobConfig{}), "max_calibration_rms_mm: 1"));
}

// job_changes (issue 14): what program headers and plan.json say about the job.
TEST(JobConfig, ChangesListExactlyTheKeysThatDifferFromTheDefaultsInFileOrder) {
  EXPECT_TRUE(job_changes(JobConfig{}).empty());
  JobConfig j;
  apply_override(j, "output.zone_mm=2");
  apply_override(j, "segment.h_mm=120");
  apply_override(j, "preprocess.sor=true");  // the default value: not a change
  const auto c = job_changes(j);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0], (std::pair<std::string, std::string>{"segment.h_mm", "120"}));  // file order, not --set order
  EXPECT_EQ(c[1], (std::pair<std::string, std::string>{"output.zone_mm", "2"}));
  // Setting a key back to its default removes it from the list.
  for (const auto& k : job_keys())
    if (k.name == "output.zone_mm") apply_override(j, k.name + "=" + k.default_value);
  const auto d = job_changes(j);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].first, "segment.h_mm");
}

// Issue 15, class 3: every numeric key has a physical range, refused at load naming key, value and
// range; the same bug must not come back with another number.
TEST(JobConfig, AbsurdValuesAreOutOfRangeNamingKeyValueAndRange) {
  struct Case {
    const char* set;
    const char* what;
  };
  for (const Case& c : {
           Case{"laser.rep_rate_khz=1e300", "laser.rep_rate_khz = 1e+300 is out of range [1, 10000] kHz"},
           Case{"laser.rep_rate_khz=-1e300", "laser.rep_rate_khz = -1e+300 is out of range"},
           Case{"laser.rep_rate_khz=0", "laser.rep_rate_khz = 0 is out of range"},
           Case{"plan.travel_speed_mm_s=1e300", "plan.travel_speed_mm_s = 1e+300 is out of range [1, 5000] mm/s"},
           Case{"plan.travel_speed_mm_s=1e-6", "plan.travel_speed_mm_s = 1e-06 is out of range"},
           Case{"tool.mass_kg=1e300", "tool.mass_kg = 1e+300 is out of range [0.1, 300] kg"},
           Case{"tool.mass_kg=1e20", "tool.mass_kg = 1e+20 is out of range"},
           Case{"tool.focal_mm=1e300", "tool.focal_mm = 1e+300 is out of range [10, 2000] mm"},
           Case{"segment.pixel_mm=1e300", "segment.pixel_mm = 1e+300 is out of range [0.01, 10] mm"},
           Case{"segment.overlap=0.9999999", "segment.overlap = 0.9999999 is out of range [0, 0.9]"},
           Case{"laser.line_overlap=0.9999999", "laser.line_overlap = 0.9999999 is out of range [0, 0.95]"},
           Case{"robot.regions=2147483647", "robot.regions = 2147483647 is out of range [0, 36]"},
           Case{"robot.regions=2147483648", "robot.regions = 2147483648 is out of range [0, 36]"},
           Case{"robot.regions=-2147483649", "robot.regions = -2147483649 is out of range"},
           Case{"robot.regions=99999999999999999999999", "robot.regions = 99999999999999999999999 is out of range"},
           Case{"robot.regions=1e300", "robot.regions = 1e300 is out of range"},
           Case{"robot.regions=.inf", "robot.regions = .inf is out of range"},
           Case{"robot.regions=2.5", "expected an integer, got '2.5'"},
           Case{"robot.regions=.nan", "expected an integer"},
           Case{"plan.normal_k=40000", "plan.normal_k = 40000 is out of range [3, 500]"},
           Case{"plan.touch_up_rounds=0", "plan.touch_up_rounds = 0 is out of range [1, 10]"},
           Case{"plan.touch_up_rounds=1.5", "expected an integer, got '1.5'"},
           Case{"preprocess.sor_k=2147483647", "preprocess.sor_k = 2147483647 is out of range [1, 500]"},
           Case{"segment.min_points=2147483648", "segment.min_points = 2147483648 is out of range"},
           Case{"robot.roll_step_deg=1e-9", "out of range: 0 (none) or [1, 360] degrees"},
           Case{"preprocess.voxel_mm=1e-300", "out of range: 0 (off) or [0.01, 100] mm"},
           Case{"preprocess.voxel_xyz_mm=[1, 1, 1e300]", "preprocess.voxel_xyz_mm = 1e+300 is out of range"},
           Case{"tool.tcp_mm=[0, 0, -1e300]", "tool.tcp_mm = -1e+300 is out of range [-5000, 5000] mm"},
           Case{"safety.workspace=[0, 0, 0, 1e300, 1, 1]", "safety.workspace = 1e+300 is out of range"},
           Case{"output.zone_mm=0", "output.zone_mm = 0 is out of range"},
           Case{"robot.calibration=[1, 0, 0, 1e300, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]", "robot.calibration = 1e+300 is out of range"},
           Case{"output.laser_signal=\"a b\"", "is not a signal name"},
       }) {
    JobConfig j;
    const std::string e = error_of([&] { apply_override(j, c.set); });
    const std::string key = std::string(c.set).substr(0, std::string(c.set).find('='));
    EXPECT_TRUE(contains(e, c.what)) << c.set << " -> " << e;
    EXPECT_TRUE(contains(e, "(at key '" + key + "')")) << c.set << " -> " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    // The same through a job file.
    const std::string k = key.substr(key.find('.') + 1), sec = key.substr(0, key.find('.'));
    const std::string v = std::string(c.set).substr(key.size() + 1);
    const std::string f = error_of([&] { parse_job(sec + ":\n  " + k + ": " + v + "\n", "job.yaml"); });
    EXPECT_TRUE(contains(f, "job.yaml: ")) << f;
    EXPECT_TRUE(contains(f, c.what)) << c.set << " -> " << f;
  }
  // Every default is inside its range (the printed default job loads), and every numeric key's help
  // text states its range.
  EXPECT_NO_THROW(parse_job(job_to_yaml(JobConfig{}), "default.yaml"));
  for (const auto& k : job_keys()) {
    const bool numeric = !k.default_value.empty() &&
                         (std::isdigit(static_cast<unsigned char>(k.default_value[0])) || k.default_value[0] == '-');
    if (numeric) {
      EXPECT_TRUE(contains(k.doc, "[") || contains(k.doc, "(0, 90)") || contains(k.doc, "(-90, 90)")) << k.name;
    }
  }
}

// Combinations of in-range values that are absurd together: refused at load, naming the key set.
TEST(JobConfig, AbsurdCombinationsNameTheKeySet) {
  JobConfig j;
  apply_override(j, "segment.pixel_mm=2");
  apply_override(j, "segment.h_mm=10");  // step 10 mm: 2.5 mm pixels at most
  try {
    apply_override(j, "segment.overlap=0.5");
    ADD_FAILURE() << "2 mm pixels on a 5 mm step passed";
  } catch (const Error& e) {
    EXPECT_EQ(e.location().key, "segment.overlap") << e.what();
    EXPECT_TRUE(contains(e.message(), "segment.pixel_mm = 2 is too coarse")) << e.what();
  }
  JobConfig t;
  apply_override(t, "plan.transition_speed_factor=0.05");
  try {
    apply_override(t, "plan.travel_speed_mm_s=10");
    ADD_FAILURE() << "0.5 mm/s transitions passed";
  } catch (const Error& e) {
    EXPECT_EQ(e.location().key, "plan.travel_speed_mm_s") << e.what();
  }
  JobConfig s;
  apply_override(s, "laser.spot_mm=0.05");  // 0.31 mm/s with the defaults
  const std::string e = error_of([&] { apply_override(s, "laser.spot_overlap=0.95"); });
  EXPECT_TRUE(contains(e, "continuous cleaning speed")) << e;
  EXPECT_TRUE(contains(e, "(at key 'laser.spot_overlap')")) << e;
  // A file naming a combination is refused as a whole.
  EXPECT_TRUE(contains(error_of([] { parse_job("plan:\n  mode: step\nsegment:\n  h_mm: 1000\n  w_mm: 1000\n"
                                                "laser:\n  rep_rate_khz: 1\n  spot_mm: 0.01\n", "job.yaml"); }),
                       "longer than an hour"));
}

// Issue 15, class 6: YAML that yaml-cpp took silently.
TEST(JobConfig, DuplicateKeysAndSecondDocumentsAreRefused) {
  const std::string e = error_of([] { parse_job("segment:\n  h_mm: 80\n  w_mm: 90\n  h_mm: 120\n", "job.yaml"); });
  EXPECT_TRUE(contains(e, "job.yaml: key 'segment.h_mm' appears twice (lines 2 and 4)")) << e;
  EXPECT_TRUE(contains(e, "(at line 4)")) << e;
  EXPECT_TRUE(contains(error_of([] { parse_job("segment:\n  h_mm: 80\nsegment:\n  w_mm: 90\n", "j.yaml"); }),
                       "key 'segment' appears twice (lines 1 and 3)"));
  EXPECT_TRUE(contains(error_of([] { parse_job("segment: {h_mm: 80, h_mm: 90}\n", "j.yaml"); }), "appears twice"));
  EXPECT_TRUE(contains(error_of([] { parse_job("a:\n  b:\n    c: 1\n    c: 2\n", "j.yaml"); }), "key 'a.b.c' appears twice"));
  EXPECT_TRUE(contains(error_of([] { parse_job("segment:\n  h_mm: 80\n---\nsegment:\n  h_mm: 5\n", "j.yaml"); }),
                       "a second YAML document"));
  // The same key in two maps of a list, or in two sections, is no duplicate.
  EXPECT_NO_THROW(parse_job("segment:\n  h_mm: 80\nplan:\n  approach_mm: 80\n", "j.yaml"));
  EXPECT_NO_THROW(parse_job("---\nsegment:\n  h_mm: 80\n...\n", "j.yaml"));
  // A calib.yaml with two scan_to_robot: refused naming that file, not the last one kept.
  test::TempDir dir;
  test::write_bytes(dir / "calib.yaml", "scan_to_robot: [1, 0, 0, 5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"
                                        "scan_to_robot: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n");
  test::write_bytes(dir / "job.yaml", "robot:\n  calibration: calib.yaml\n");
  const std::string c = error_of([&] { load_job(dir / "job.yaml"); });
  EXPECT_TRUE(contains(c, "calib.yaml: key 'scan_to_robot' appears twice (lines 1 and 2)")) << c;
}

TEST(JobConfig, CommentedOutSectionsEmptyValuesAndDirectories) {
  // An edited --print-default: a section whose keys are all commented out is an empty section.
  const JobConfig j = parse_job("plan:\n  # mode: step\nsegment:\n  h_mm: 90\ntool:\n", "job.yaml");
  EXPECT_DOUBLE_EQ(j.segment.h_mm, 90);
  EXPECT_EQ(j.plan.process.mode, CleaningMode::continuous);
  // A key with no value says so (not "got a map").
  const std::string e = error_of([] { parse_job("segment:\n  h_mm:\n", "job.yaml"); });
  EXPECT_TRUE(contains(e, "segment.h_mm has no value")) << e;
  EXPECT_TRUE(contains(error_of([] { parse_job("robot:\n  regions:\n", "job.yaml"); }), "robot.regions has no value"));
  // A directory as -c.
  test::TempDir dir;
  EXPECT_TRUE(contains(error_of([&] { load_job(dir.path()); }), "is a directory, not a job file"));
  // Keys and values with control characters stay on one line.
  for (const char* y : {"segment:\n  \"h\\nmm\": 80\n", "segment:\n  layering: \"a\\nb\"\n",
                        "\"seg\\nment\":\n  h_mm: 80\n", "output:\n  laser_signal: \"x\\x1b[2J\"\n"}) {
    const std::string m = error_of([&] { parse_job(y, "job.yaml"); });
    EXPECT_FALSE(m.empty()) << y;
    for (const char ch : m) EXPECT_FALSE(static_cast<unsigned char>(ch) < 0x20) << m;
  }
  JobConfig k;
  const std::string m = error_of([&] { apply_override(k, "segment.h\nmm=3"); });
  EXPECT_TRUE(contains(m, "segment.h\\nmm")) << m;
}

// `job -c sub/job.yaml` prints a calibration path that loads from wherever the printed job is used.
TEST(JobConfig, PrintedJobCarriesACalibrationPathThatLoads) {
  test::TempDir dir;
  std::filesystem::create_directories(dir / "sub");
  test::write_bytes(dir / "sub" / "calib.yaml", "scan_to_robot: [1, 0, 0, 2200, 0, 1, 0, 0, 0, 0, 1, 25, 0, 0, 0, 1]\n");
  test::write_bytes(dir / "sub" / "job.yaml", "robot:\n  calibration: calib.yaml\n");
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  const test::CliResult r = test::run_cli({"job", "-c", "sub/job.yaml"});
  std::filesystem::current_path(cwd);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Saved beside the job, elsewhere, or read from another directory: it loads.
  for (const auto& where : {dir / "sub" / "printed.yaml", dir / "printed.yaml"}) {
    test::write_bytes(where, r.out);
    const JobConfig j = load_job(where);
    ASSERT_TRUE(j.robot.scan_to_robot);
    EXPECT_DOUBLE_EQ(j.robot.scan_to_robot->translation().x(), 2200);
  }
}

// The range each key's help text states is the range the loader applies: both ends load (unless a
// combination refuses them, which then says so) and print + parse back; just outside is refused.
TEST(JobConfig, DocumentedRangesAreTheCheckedRanges) {
  int checked = 0;
  for (const auto& k : job_keys()) {
    if (k.default_value.empty() || !(std::isdigit(static_cast<unsigned char>(k.default_value[0])) || k.default_value[0] == '-'))
      continue;
    const auto open = k.doc.rfind('[');
    if (open == std::string::npos) continue;
    double lo = 0, hi = 0;
    ASSERT_EQ(std::sscanf(k.doc.c_str() + open, "[%lf, %lf]", &lo, &hi), 2) << k.name << ": " << k.doc;
    for (const double v : {lo, hi}) {
      JobConfig j;
      const std::string set = k.name + "=" + fmt::format("{}", v);
      const std::string e = error_of([&] { apply_override(j, set); });
      if (!e.empty()) {
        EXPECT_FALSE(contains(e, "out of range")) << set << " -> " << e;
        continue;
      }
      const std::string yaml = job_to_yaml(j);
      EXPECT_EQ(job_to_yaml(parse_job(yaml, "printed.yaml")), yaml) << set;
      ++checked;
    }
    const double span = std::max(1.0, hi - lo);
    for (const double v : {lo - span * 1e-3, hi + span * 1e-3}) {
      JobConfig j;
      const std::string set = k.name + "=" + fmt::format("{}", v);
      EXPECT_TRUE(contains(error_of([&] { apply_override(j, set); }), k.name)) << set;
    }
  }
  EXPECT_GT(checked, 50);
}
