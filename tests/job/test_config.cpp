#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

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
  for (const Case& c : {Case{"segment:\n  h_mm: -5\n", "segment.h_mm", "> 0"},
                        Case{"segment:\n  theta_deg: 90\n", "segment.theta_deg", "[0, 90)"},
                        Case{"segment:\n  overlap: 1\n", "segment.overlap", "[0, 1)"},
                        Case{"segment:\n  layering: spiral\n", "segment.layering", "adaptive"},
                        Case{"preprocess:\n  sor_k: 0\n", "preprocess.sor_k", ">= 1"},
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
  EXPECT_TRUE(contains(error_of([&] { apply_override(j, "safety.max_calibration_rms_mm=0"); }), "must be > 0"));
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
