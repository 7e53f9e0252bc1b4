// The bad-input corpus (tests/bad_inputs/, issue 8): every malformed file, degenerate geometry and
// bad job file, run through the CLI as a user would. Each case must end with exit code 2, exactly
// one line on stderr that names the file and says what is wrong, no sanitizer report, and nothing
// in the output directory.
//
// To add a case: put the file in tests/bad_inputs/ (small, committed; or write it in the
// generator's large() for megabyte files, created at test time) and add one row to kTable.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "support/test_support.hpp"

namespace cleanpath::test {
namespace {
namespace fs = std::filesystem;

struct Case {
  const char* file;  ///< in tests/bad_inputs/, or "large/NAME" from `generate --large`
  /// Arguments; "{in}" is the file, "{out}" the output directory (which must stay empty or absent).
  std::vector<const char*> args;
  const char* expect;  ///< a substring the error line must contain (besides the file name)
};

// clang-format off
const std::vector<Case> kTable = {
    // ---- PLY ----
    {"ply_empty.ply", {"info", "{in}"}, "empty file"},
    {"ply_empty.ply", {"filter", "{in}", "{out}/f.ply"}, "empty file"},
    {"ply_truncated_header.ply", {"info", "{in}"}, "unexpected line in the PLY header"},
    {"ply_truncated_body.ply", {"convert", "{in}", "{out}/c.pcd"}, "truncated"},
    {"ply_absurd_count.ply", {"info", "{in}"}, "declares 1000000000000 vertex records"},
    {"ply_absurd_count.ply", {"filter", "{in}", "{out}/f.ply"}, "truncated or corrupt"},
    {"ply_count_overflow.ply", {"info", "{in}"}, "bad count"},
    {"ply_negative_count.ply", {"info", "{in}"}, "bad count '-5'"},
    {"ply_bad_type.ply", {"info", "{in}"}, "unknown property type 'float128'"},
    {"ply_list_coordinate.ply", {"info", "{in}"}, "is a list"},
    {"ply_missing_z.ply", {"info", "{in}"}, "no z property"},
    {"ply_no_vertex.ply", {"info", "{in}"}, "no vertex element"},
    {"ply_bad_format.ply", {"info", "{in}"}, "unknown PLY format"},
    {"ply_ascii_bad_number.ply", {"info", "{in}"}, "bad number 'five'"},
    {"ply_ascii_short.ply", {"convert", "{in}", "{out}/c.ply"}, "truncated"},
    {"ply_face_out_of_range.ply", {"convert", "{in}", "{out}/c.stl"}, "vertex index 7 out of range"},
    {"ply_face_list_huge.ply", {"info", "{in}"}, "list count 4294967295"},
    {"ply_garbage.ply", {"info", "{in}"}, "not a PLY file"},
    {"ply_magic_then_garbage.ply", {"info", "{in}"}, "format line"},
    {"ply_all_nan.ply", {"filter", "{in}", "{out}/f.ply"}, "no points"},
    {"ply_all_inf.ply", {"align", "{in}", "{out}/a.ply"}, "has 0 points"},
    {"ply_ascii_four_values.ply", {"info", "{in}"}, "line 9 has 4 values, the header declares 3 per vertex (vertex 1)"},
    {"ply_ascii_two_values.ply", {"filter", "{in}", "{out}/f.ply"}, "line 10 has 2 values, the header declares 3"},
    {"ply_ascii_seven_values.ply", {"convert", "{in}", "{out}/c.pcd"}, "line 8 has 7 values"},
    {"ply_ascii_face_too_long.ply", {"info", "{in}"}, "line 13 has 5 values, face 0 needs 4"},
    {"ply_ascii_escape.ply", {"info", "{in}"}, "bad number '\\x1b[31mfive\\x1b[0m' in vertex 1"},
    {"ply_ascii_nul.ply", {"info", "{in}"}, "bad number '5\\x00x' in vertex 1 (property y, expected a number) (at line 9)"},
    // ---- PCD ----
    {"pcd_empty.pcd", {"info", "{in}"}, "empty file"},
    {"pcd_truncated_binary.pcd", {"convert", "{in}", "{out}/c.ply"}, "binary data truncated"},
    {"pcd_absurd_points.pcd", {"info", "{in}"}, "binary data truncated: POINTS 4000000000"},
    {"pcd_points_mismatch.pcd", {"info", "{in}"}, "is not WIDTH x HEIGHT"},
    {"pcd_bad_type.pcd", {"info", "{in}"}, "TYPE 'Q'"},
    {"pcd_bad_size.pcd", {"info", "{in}"}, "SIZE '3'"},
    {"pcd_no_data.pcd", {"info", "{in}"}, "without a DATA line"},
    {"pcd_bad_data_kind.pcd", {"info", "{in}"}, "unknown DATA kind 'zipped'"},
    {"pcd_compressed_bad_sizes.pcd", {"info", "{in}"}, "compressed size"},
    {"pcd_compressed_corrupt.pcd", {"filter", "{in}", "{out}/f.pcd"}, "corrupt LZF data"},
    {"pcd_ascii_bad_number.pcd", {"info", "{in}"}, "'x' is not a number"},
    {"pcd_garbage.pcd", {"info", "{in}"}, "not a PCD header line"},
    {"pcd_all_nan.pcd", {"segment", "{in}", "{out}"}, "no points"},
    {"pcd_duplicate_x.pcd", {"info", "{in}"}, "field 'x' appears twice in FIELDS (fields 1 and 4)"},
    {"pcd_duplicate_rgb.pcd", {"convert", "{in}", "{out}/c.ply"}, "field 'rgb' appears twice in FIELDS (fields 4 and 5)"},
    // ---- text ----
    {"xyz_empty.xyz", {"info", "{in}"}, "empty file"},
    {"xyz_empty.xyz", {"segment", "{in}", "{out}"}, "empty file"},
    {"xyz_comments_only.xyz", {"align", "{in}", "{out}/a.ply"}, "has 0 points"},
    {"xyz_bad_number.xyz", {"info", "{in}"}, "bad number 'eight'"},
    {"xyz_truncated_line.xyz", {"convert", "{in}", "{out}/c.ply"}, "inconsistent column count"},
    {"xyz_garbage.xyz", {"info", "{in}"}, "binary data"},
    {"xyz_all_nan.xyz", {"filter", "{in}", "{out}/f.ply"}, "no points"},
    {"csv_two_columns.csv", {"info", "{in}"}, "x, y and z"},
    {"pts_count_mismatch.pts", {"convert", "{in}", "{out}/c.ply"}, "declare 5 points but the file holds 2"},
    {"pts_absurd_count.pts", {"info", "{in}"}, "too few columns"},
    {"csv_decimal_comma_semicolon.csv", {"info", "{in}"}, "decimal commas are not supported (line 2: '1,5'); export with a decimal point"},
    {"xyz_decimal_comma_space.xyz", {"filter", "{in}", "{out}/f.ply"}, "decimal commas are not supported (line 1: '12,5')"},
    {"pts_decimal_comma.pts", {"info", "{in}"}, "decimal commas are not supported (line 2: '1,5')"},
    {"xyz_escape_bad_number.xyz", {"info", "{in}"}, "bad number '\\x1b[2J\\x1b[31meight' in column 2"},
    {"xyz_far_origin.xyz", {"info", "{in}"}, "coordinates up to 1.00019e+07 mm: float precision 1 mm; move the origin near the part"},
    {"xyz_far_origin.xyz", {"plan", "{in}", "-o", "{out}"}, "float precision 1 mm"},
    {"geo_plane.xyz", {"info", "--columns", "x,y,z,x", "{in}"}, "column 'x' appears twice in the column list"},
    // ---- STL ----
    {"stl_empty.stl", {"info", "{in}"}, "not an STL file"},
    {"stl_truncated_binary.stl", {"convert", "{in}", "{out}/c.obj"}, "declares 10 triangles"},
    {"stl_absurd_count.stl", {"info", "{in}"}, "4294967295 triangles"},
    {"stl_ascii_truncated.stl", {"info", "{in}"}, "unexpected end of file"},
    {"stl_ascii_bad_number.stl", {"info", "{in}"}, "bad number 'zero'"},
    {"stl_garbage.stl", {"info", "{in}"}, "truncated or inconsistent binary STL"},
    {"stl_all_nan.stl", {"filter", "{in}", "{out}/f.ply"}, "no points"},
    // ---- OBJ ----
    {"obj_empty.obj", {"info", "{in}"}, "empty file"},
    {"obj_empty.obj", {"filter", "{in}", "{out}/f.ply"}, "empty file"},
    {"obj_bad_vertex.obj", {"info", "{in}"}, "bad number 'five'"},
    {"obj_short_vertex.obj", {"info", "{in}"}, "fewer than 3 coordinates"},
    {"obj_face_out_of_range.obj", {"convert", "{in}", "{out}/c.stl"}, "vertex 9"},
    {"obj_face_zero_index.obj", {"info", "{in}"}, "vertex 0"},
    {"obj_garbage.obj", {"info", "{in}"}, "binary data"},
    {"obj_no_faces.obj", {"convert", "--units", "mm", "{in}", "{out}/c.stl"}, "without faces"},
    // ---- degenerate geometry: align, segment (aligned or assumed) and filter fail with the reason ----
    {"geo_identical.xyz", {"align", "--units", "mm", "{in}", "{out}/a.ply"}, "all 500 points coincide"},
    {"geo_identical.xyz", {"segment", "--units", "mm", "{in}", "{out}"}, "all 500 points coincide"},
    {"geo_identical.xyz", {"segment", "--assume-aligned", "--units", "mm", "{in}", "{out}"}, "coincide"},
    {"geo_identical.xyz", {"filter", "--units", "mm", "{in}", "{out}/f.ply"}, "voxel grid left 1 of 500 points"},
    {"geo_plane.xyz", {"align", "{in}", "{out}/a.ply"}, "lie on a plane"},
    {"geo_plane.xyz", {"segment", "{in}", "{out}"}, "lie on a plane"},
    {"geo_plane.xyz", {"segment", "--assume-aligned", "{in}", "{out}"}, "lie on a plane"},
    {"geo_tilted_plane.xyz", {"align", "{in}", "{out}/a.ply"}, "lie on a plane"},
    {"geo_tilted_plane.xyz", {"segment", "--assume-aligned", "{in}", "{out}"}, "lie on a plane"},
    {"geo_collinear.xyz", {"align", "{in}", "{out}/a.ply"}, "lie on a line"},
    {"geo_collinear.xyz", {"segment", "{in}", "{out}"}, "lie on a line"},
    {"geo_collinear.xyz", {"segment", "--assume-aligned", "{in}", "{out}"}, "lie on a line"},
    {"geo_three_points.xyz", {"align", "{in}", "{out}/a.ply"}, "has 3 points"},
    {"geo_three_points.xyz", {"segment", "{in}", "{out}"}, "has 3 points"},
    {"geo_three_points.xyz", {"segment", "--assume-aligned", "{in}", "{out}"}, "lie on a plane"},
    {"geo_three_points.xyz", {"filter", "{in}", "{out}/f.ply"}, "k = 50 needs at least 51"},
    {"geo_one_point.xyz", {"filter", "--units", "mm", "--voxel", "0", "{in}", "{out}/f.ply"}, "the cloud has 1 points"},
    {"geo_one_point.xyz", {"segment", "--assume-aligned", "--units", "mm", "{in}", "{out}"}, "all 1 points coincide"},
    // ---- --max-points: refused from the header, before reading ----
    {"geo_plane.xyz", {"--max-points", "100", "filter", "{in}", "{out}/f.ply"}, "900 points, more than the limit of 100"},
    {"geo_collinear.xyz", {"--max-points", "100", "info", "{in}"}, "more than the limit of 100"},
    {"ply_all_inf.ply", {"--max-points", "3", "info", "{in}"}, "declares 4 vertices, more than the limit of 3"},
    // a count the file cannot hold is reported as corruption, not as a scan over the limit
    {"large/ply_large_truncated.ply", {"--max-points", "1000", "info", "{in}"}, "truncated or corrupt"},
    {"large/stl_large_valid.stl", {"--max-points", "1000", "filter", "{in}", "{out}/f.ply"}, "declares 200000 triangles"},
    {"large/stl_large_valid.stl", {"--max-points", "1000000", "filter", "--sample-points", "2000000", "{in}", "{out}/f.ply"}, "more than the limit of 1000000"},
    {"large/pcd_large_valid.pcd", {"--max-points", "1000", "info", "{in}"}, "declares 1000000 points"},
    // ---- large files (generated at test time) ----
    {"large/ply_large_truncated.ply", {"filter", "{in}", "{out}/f.ply"}, "declares 10000000 vertex records"},
    {"large/xyz_long_line.xyz", {"info", "{in}"}, "line of 2097152 bytes"},
    {"large/pcd_large_garbage.pcd", {"filter", "{in}", "{out}/f.ply"}, "compressed size"},
    {"large/stl_large_truncated.stl", {"filter", "{in}", "{out}/f.ply"}, "declares 200000 triangles"},
    // ---- job YAML ----
    {"job_unknown_key.yaml", {"job", "-c", "{in}"}, "did you mean 'segment.h_mm'?"},
    {"job_unknown_key.yaml", {"demo", "-o", "{out}", "-c", "{in}"}, "did you mean 'segment.h_mm'?"},
    {"job_unknown_section.yaml", {"job", "-c", "{in}"}, "did you mean 'segment.h_mm'?"},
    {"job_wrong_type.yaml", {"job", "-c", "{in}"}, "expected a number, got 'eighty'"},
    {"job_wrong_type.yaml", {"segment", "-c", "{in}", "geo_three_points.xyz", "{out}"}, "segment.h_mm"},
    {"job_list_for_number.yaml", {"job", "-c", "{in}"}, "expected a number, got a list"},
    {"job_negative_h.yaml", {"job", "-c", "{in}"}, "segment.h_mm = -5 is out of range [10, 1000] mm"},
    {"job_negative_h.yaml", {"demo", "-o", "{out}", "-c", "{in}"}, "segment.h_mm"},
    {"job_zero_w.yaml", {"job", "-c", "{in}"}, "segment.w_mm = 0 is out of range [10, 1000] mm"},
    {"job_theta_90.yaml", {"job", "-c", "{in}"}, "segment.theta_deg = 90 is out of range [0, 80] degrees"},
    {"job_nan.yaml", {"job", "-c", "{in}"}, "finite"},
    {"job_bad_enum.yaml", {"job", "-c", "{in}"}, "'spiral' is not one of"},
    {"job_unscanned_bad.yaml", {"job", "-c", "{in}"}, "'extrapolate' is not one of"},
    {"job_bridge_gap_negative.yaml", {"job", "-c", "{in}"}, "plan.bridge_gap_mm"},
    {"job_not_yaml.yaml", {"job", "-c", "{in}"}, "not valid YAML"},
    {"job_not_a_map.yaml", {"job", "-c", "{in}"}, "must be a map"},
    {"job_map_as_key.yaml", {"job", "-c", "{in}"}, "a key under 'tool' is a map, not a name"},
    {"job_binary.yaml", {"job", "-c", "{in}"}, ""},
    {"job_focal_zero.yaml", {"job", "-c", "{in}"}, "tool.focal_mm"},
    {"job_focal_zero.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "tool.focal_mm = 0 is out of range [10, 2000] mm"},
    {"job_formats_empty.yaml", {"job", "-c", "{in}"}, "the list is empty"},
    {"job_formats_unknown.yaml", {"job", "-c", "{in}"}, "'gcode' is not a program format"},
    {"job_robot_unknown.yaml", {"job", "-c", "{in}"}, "IRB9999"},
    {"job_calibration_missing.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "no_such_calib.yaml"},
    {"job_calibration_not_rigid.yaml", {"job", "-c", "{in}"}, "robot.calibration"},
    {"job_placement_missing.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "no_such_placement.yaml: placement file not found"},
    {"job_placement_not_rigid.yaml", {"job", "-c", "{in}"}, "robot.placement"},
    {"placement_not_rigid.yaml", {"job", "-c", "job_placement_not_rigid.yaml"}, "orthonormal"},
    {"job_placement_no_matrix.yaml", {"job", "-c", "{in}"}, "robot.placement"},
    {"placement_no_matrix.yaml", {"job", "-c", "job_placement_no_matrix.yaml"}, "no 'part_to_robot' matrix"},
    {"job_placement_and_calibration.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "are both set"},
    {"placement_ok.yaml", {"plan", "-c", "job_placement_and_calibration.yaml", "geo_plane.xyz", "-o", "{out}"}, "robot.placement ("},
    {"job_calibration_far.yaml", {"job", "-c", "{in}"}, "robot.calibration = 1e+300 is out of range [-100000, 100000] mm"},
    {"job_seam_huge.yaml", {"job", "-c", "{in}"}, "segment.seam_mm = 60 is out of range [0, 50] mm"},
    {"job_min_coverage_over_one.yaml", {"job", "-c", "{in}"}, "safety.min_coverage = 1.5 is out of range [0, 1]"},
    {"job_layering_unknown.yaml", {"job", "-c", "{in}"}, "'focused' is not one of focus, adaptive, paper"},
    {"job_touch_up_min_negative.yaml", {"job", "-c", "{in}"}, "plan.touch_up_min_mm2 = -5 is out of range [0, 1000000] mm2"},
    {"job_touch_up_not_bool.yaml", {"job", "-c", "{in}"}, "expected true or false, got 'maybe' (at key 'plan.touch_up')"},
    {"job_outer_skin_unknown.yaml", {"job", "-c", "{in}"}, "'maybe' is not one of auto, on, off"},
    // issue 18: the cell's keys
    {"job_tool_tcp_not_unit.yaml", {"job", "-c", "{in}"}, "the quaternion [0.9, 0, 0.1, 0] has norm 0.905539, not 1"},
    {"job_turntable_limits_short.yaml", {"job", "-c", "{in}"}, "[-90, 90] is less than one turn"},
    {"job_home_short.yaml", {"job", "-c", "{in}"}, "expected six joint angles [j1, j2, j3, j4, j5, j6] in degrees"},
    {"job_turntable_mode_unknown.yaml", {"job", "-c", "{in}"}, "'spinning' is not one of indexed, coordinated"},
    {"job_urscript_out_range.yaml", {"job", "-c", "{in}"}, "output.urscript_laser_out = 8 is out of range [0, 7]"},
    // issue 15: every numeric key has a physical range, checked when the job loads (1e300, -1e300,
    // 1e20, beyond int, 0 where positive); integers are parsed without overflow
    {"job_rep_rate_huge.yaml", {"job", "-c", "{in}"}, "laser.rep_rate_khz = 1e+300 is out of range [1, 10000] kHz"},
    {"job_rep_rate_huge.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "laser.rep_rate_khz = 1e+300"},
    {"job_rep_rate_negative.yaml", {"job", "-c", "{in}"}, "laser.rep_rate_khz = -1e+300 is out of range [1, 10000] kHz"},
    {"job_rep_rate_zero.yaml", {"job", "-c", "{in}"}, "laser.rep_rate_khz = 0 is out of range [1, 10000] kHz"},
    {"job_travel_huge.yaml", {"job", "-c", "{in}"}, "plan.travel_speed_mm_s = 1e+300 is out of range [1, 5000] mm/s"},
    {"job_travel_tiny.yaml", {"job", "-c", "{in}"}, "plan.travel_speed_mm_s = 1e-09 is out of range [1, 5000] mm/s"},
    {"job_travel_tiny.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "plan.travel_speed_mm_s = 1e-09"},
    {"job_mass_huge.yaml", {"job", "-c", "{in}"}, "tool.mass_kg = 1e+300 is out of range [0.1, 300] kg"},
    {"job_mass_1e20.yaml", {"job", "-c", "{in}"}, "tool.mass_kg = 1e+20 is out of range [0.1, 300] kg"},
    {"job_regions_int_max.yaml", {"job", "-c", "{in}"}, "robot.regions = 2147483647 is out of range [0, 36]"},
    {"job_plan_json_pretty.yaml", {"job", "-c", "{in}"}, "output.plan_json"},
    {"job_surface_ply_number.yaml", {"job", "-c", "{in}"}, "output.surface_ply"},
    {"job_regions_int_max.yaml", {"demo", "-o", "{out}", "-c", "{in}"}, "robot.regions = 2147483647"},
    {"job_regions_beyond_int.yaml", {"job", "-c", "{in}"}, "robot.regions = 2147483648 is out of range [0, 36]"},
    {"job_regions_beyond_int64.yaml", {"job", "-c", "{in}"}, "robot.regions = -99999999999999999999999 is out of range [0, 36]"},
    {"job_max_regions_1e300.yaml", {"job", "-c", "{in}"}, "robot.max_regions = 1e300 is out of range [1, 36]"},
    {"job_normal_k_huge.yaml", {"job", "-c", "{in}"}, "plan.normal_k = 40000 is out of range [3, 500]"},
    {"job_sor_k_int_max.yaml", {"job", "-c", "{in}"}, "preprocess.sor_k = 2147483647 is out of range [1, 500]"},
    {"job_sor_k_int_max.yaml", {"segment", "-c", "{in}", "geo_plane.xyz", "{out}"}, "preprocess.sor_k = 2147483647"},
    {"job_sor_k_fraction.yaml", {"job", "-c", "{in}"}, "expected an integer, got '2.5'"},
    {"job_min_points_negative.yaml", {"job", "-c", "{in}"}, "segment.min_points = -2147483649 is out of range [1, 100000]"},
    {"job_focal_huge.yaml", {"job", "-c", "{in}"}, "tool.focal_mm = 1e+300 is out of range [10, 2000] mm"},
    {"job_focal_huge.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "tool.focal_mm = 1e+300"},
    {"job_pixel_huge.yaml", {"job", "-c", "{in}"}, "segment.pixel_mm = 1e+300 is out of range [0.01, 10] mm"},
    {"job_pixel_huge.yaml", {"segment", "-c", "{in}", "geo_plane.xyz", "{out}"}, "segment.pixel_mm = 1e+300"},
    {"job_overlap_near_one.yaml", {"job", "-c", "{in}"}, "segment.overlap = 0.9999999 is out of range [0, 0.9]"},
    {"job_overlap_near_one.yaml", {"segment", "-c", "{in}", "geo_plane.xyz", "{out}"}, "segment.overlap = 0.9999999"},
    {"job_spot_overlap_near_one.yaml", {"job", "-c", "{in}"}, "laser.spot_overlap = 0.9999999 is out of range [0, 0.95]"},
    {"job_h_1e20.yaml", {"job", "-c", "{in}"}, "segment.h_mm = 1e+20 is out of range [10, 1000] mm"},
    {"job_zone_zero.yaml", {"job", "-c", "{in}"}, "output.zone_mm = 0 is out of range [0.01, 500] mm"},
    {"job_tcp_huge.yaml", {"job", "-c", "{in}"}, "tool.tcp_mm = 1e+300 is out of range [-5000, 5000] mm"},
    {"job_workspace_huge.yaml", {"job", "-c", "{in}"}, "safety.workspace = -1e+300 is out of range [-100000, 100000] mm"},
    {"job_voxel_tiny.yaml", {"job", "-c", "{in}"}, "preprocess.voxel_mm = 1e-300 is out of range: 0 (off) or [0.01, 100] mm"},
    {"job_roll_step_tiny.yaml", {"job", "-c", "{in}"}, "robot.roll_step_deg = 1e-09 is out of range: 0 (none) or [1, 360] degrees"},
    {"job_turn_time_huge.yaml", {"job", "-c", "{in}"}, "robot.turn_time_s = 1e+300 is out of range [0, 86400] s"},
    {"job_chord_tiny.yaml", {"job", "-c", "{in}"}, "plan.chord_tol_mm = 1e-12 is out of range [0.01, 10] mm"},
    {"job_power_zero.yaml", {"job", "-c", "{in}"}, "laser.power_w = 0 is out of range [1, 50000] W"},
    {"job_pulse_huge.yaml", {"job", "-c", "{in}"}, "laser.pulse_ns = 1e+300 is out of range [0.001, 1000000] ns"},
    {"job_incidence_huge.yaml", {"job", "-c", "{in}"}, "safety.max_incidence_deg = 1e+300 is out of range [0.1, 89] degrees"},
    {"job_azimuth_huge.yaml", {"job", "-c", "{in}"}, "align.azimuth_ref = 1e+300 is out of range [-1000000, 1000000]"},
    // combinations: each value in range, together absurd, refused naming the keys
    {"job_combo_pixel.yaml", {"job", "-c", "{in}"}, "segment.pixel_mm = 5 is too coarse for a layer/sector step of 10 mm"},
    {"job_combo_transition.yaml", {"job", "-c", "{in}"}, "plan.transition_speed_factor = 0.01 gives layer transitions at 0.1 mm/s"},
    {"job_combo_slow_cleaning.yaml", {"job", "-c", "{in}"}, "continuous cleaning speed"},
    {"job_combo_slow_cleaning.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "laser.rep_rate_khz"},
    {"job_combo_dwell.yaml", {"job", "-c", "{in}"}, "per cleaning point is longer than an hour"},
    // YAML that yaml-cpp takes silently: duplicate keys, a second document; an empty value
    {"job_duplicate_key.yaml", {"job", "-c", "{in}"}, "key 'segment.h_mm' appears twice (lines 2 and 4)"},
    {"job_duplicate_key.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "appears twice"},
    {"job_duplicate_section.yaml", {"job", "-c", "{in}"}, "key 'segment' appears twice (lines 1 and 5)"},
    {"job_two_documents.yaml", {"job", "-c", "{in}"}, "a second YAML document"},
    {"job_empty_value.yaml", {"job", "-c", "{in}"}, "segment.h_mm has no value"},
    // one line whatever the key or value holds (a newline or ESC is shown escaped)
    {"job_newline_in_key.yaml", {"job", "-c", "{in}"}, "unknown key; did you mean 'segment.h_mm'? (at key 'segment.h\\nmm')"},
    {"job_newline_in_value.yaml", {"job", "-c", "{in}"}, "'spi\\nral' is not one of"},
    {"job_escape_in_value.yaml", {"job", "-c", "{in}"}, "'do\\x1bLaser' is not a signal name"},
    {"job_calibration_duplicate.yaml", {"job", "-c", "{in}"}, "robot.calibration"},
    {"calib_duplicate_matrix.yaml", {"job", "-c", "job_calibration_duplicate.yaml"}, "key 'scan_to_robot' appears twice (lines 1 and 3)"},
    // ---- plan on degenerate geometry ----
    {"geo_plane.xyz", {"plan", "{in}", "-o", "{out}"}, "lie on a plane"},
    {"geo_identical.xyz", {"plan", "--units", "mm", "{in}", "-o", "{out}"}, "the part measures 0 mm across, less than scan.min_size_mm"},
    {"geo_identical.xyz", {"filter", "{in}", "{out}/f.ply"}, "voxel grid left 1 of 500 points"},
    {"ply_garbage.ply", {"plan", "{in}", "-o", "{out}"}, "not a PLY file"},
    // ---- calibration point pairs ----
    {"calib_two_pairs.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "at least 3"},
    {"calib_collinear.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "collinear"},
    {"calib_huge_coordinate.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "field 5 is 122222222222222222222222222222222222222"},
    {"calib_duplicate.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "duplicate"},
    {"calib_bad_number.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "zero"},
    {"calib_short_row.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "line 3"},
    {"calib_empty.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, ""},
    {"calib_robot_metres.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "robot side looks like metres (best-fit scale 0.001"},
    {"calib_mirrored.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "the scan frame looks mirrored"},
    {"calib_mistyped.csv", {"calibrate", "{in}", "-o", "{out}/calib.yaml"}, "pair 4 (line 5) is 30 mm off"},
    {"calib_mistyped.csv", {"calibrate", "--max-rms", "20", "{in}", "-o", "{out}/calib.yaml"}, "within the limit 20 mm, but 1 pair(s) are off by more than the limit and by more than 3x the median residual 4.32 mm: pair 4 (line 5) is 24.1 mm off"},
    {"calib_rms_over.yaml", {"plan", "-c", "job_calibration_rms_over.yaml", "geo_plane.xyz", "-o", "{out}"}, "RMS residual 8.25 mm"},
    {"job_calibration_rms_over.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "safety.max_calibration_rms_mm = 1 mm"},
    // ---- units and sizes (a warning folds into the one error line), plan.json schemas ----
    {"geo_plane_metres.xyz", {"plan", "{in}", "-o", "{out}"}, "less than scan.min_size_mm = 50 mm"},
    {"geo_plane_metres.xyz", {"plan", "{in}", "-o", "{out}"}, "read it with --units m (after warning:"},
    {"job_scan_min_size_tiny.yaml", {"job", "-c", "{in}"}, "scan.min_size_mm = 0.1 is out of range [1, 100000] mm"},
    {"job_scan_min_over_max.yaml", {"plan", "-c", "{in}", "geo_plane.xyz", "-o", "{out}"}, "scan.min_size_mm = 20000 mm is not below scan.max_size_mm = 15000 mm"},
    {"geo_plane.xyz", {"plan", "{in}", "-o", "{out}", "--set", "scan.min_size_mm=3000"}, "less than scan.min_size_mm = 3000 mm, too small for a radome; if the file is in in"},
    {"geo_plane.xyz", {"plan", "{in}", "--units", "m", "-o", "{out}"}, "more than scan.max_size_mm = 10000 mm"},
    {"geo_plane.xyz", {"plan", "{in}", "--units", "in", "-o", "{out}", "--set", "scan.max_size_mm=5000"}, "), read it with --units mm"},
    {"geo_tiny_collinear.xyz", {"align", "{in}", "{out}/a.ply"}, "(after warning:"},
    {"plan_schema_999.json", {"report", "{in}", "-o", "{out}/r.html"}, "schema_version 999 is not 1"},
    {"plan_schema_text.json", {"report", "{in}", "-o", "{out}/r.html"}, "schema_version \"1\" is not 1"},
    {"plan_format_other.json", {"report", "{in}", "-o", "{out}/r.html"}, "format \"noether-toolpath\""},
    // ---- outputs ----
    {"geo_plane.xyz", {"filter", "{in}", "{in}"}, "is the input scan: refusing to overwrite it"},
    {"geo_plane.xyz", {"convert", "{in}", "{in}"}, "is the input scan: refusing to overwrite it"},
    {"calib_two_pairs.csv", {"calibrate", "{in}", "-o", "{in}"}, "is the input point pairs file"},
    {"geo_plane.xyz", {"plan", "{in}", "-o", "{in}"}, "is a file, not a folder"},
    {"geo_plane.xyz", {"segment", "{in}", "{in}"}, "is a file, not a folder"},
};
// clang-format on

fs::path corpus_dir() { return fs::path(CLEANPATH_SOURCE_DIR) / "tests" / "bad_inputs"; }

/// The large files, written once per test process by `generate --large` into a temp dir.
const fs::path& large_dir() {
  static TempDir dir;
  static const bool made = [] {
    const std::string cmd = "python3 '" + (corpus_dir() / "generate").string() + "' --large '" +
                            dir.path().string() + "'";
    return std::system(cmd.c_str()) == 0;
  }();
  if (!made) throw std::runtime_error("tests/bad_inputs/generate --large failed (python3 missing?)");
  return dir.path();
}

fs::path case_file(const Case& c) {
  const std::string f = c.file;
  if (f.rfind("large/", 0) == 0) return large_dir() / f.substr(6);
  return corpus_dir() / f;
}

std::string case_name(const testing::TestParamInfo<Case>& info) {
  std::string name = std::to_string(info.index) + "_" + info.param.file;
  for (const char* a : info.param.args)
    if (a[0] != '{' && a[0] != '-' && std::string(a).find('.') == std::string::npos) {
      name += std::string("_") + a;
      break;
    }
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name;
}

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.file;
  for (const char* a : c.args) *os << ' ' << a;
}

class BadInput : public testing::TestWithParam<Case> {};

TEST_P(BadInput, FailsWithOneLineNamingTheFileAndTheProblem) {
  const Case& c = GetParam();
  const fs::path in = case_file(c);
  ASSERT_TRUE(fs::exists(in)) << in << " is missing: run tests/bad_inputs/generate";
  TempDir work;
  const fs::path out = work / "out";
  std::vector<std::string> args;
  for (std::string a : c.args) {
    if (a == "{in}") a = in.string();
    if (const auto k = a.find("{out}"); k != std::string::npos) a.replace(k, 5, out.string());
    // A bare corpus file name in the args (e.g. a scan next to a bad job) is taken from the corpus.
    if (a.find('/') == std::string::npos && a.find('.') != std::string::npos && a[0] != '-' &&
        fs::exists(corpus_dir() / a))
      a = (corpus_dir() / a).string();
    args.push_back(a);
  }
  const CliResult r = run_cli(args);
  std::string cmd;
  for (const auto& a : args) cmd += " " + a;
  SCOPED_TRACE("cleanpath" + cmd);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n') << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "expected exactly one line:\n" << r.err;
  EXPECT_EQ(r.err.rfind("cleanpath: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(in.string()), std::string::npos) << "the error does not name " << in << ":\n" << r.err;
  EXPECT_NE(r.err.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in:\n" << r.err;
  for (const char* bad : {"runtime error", "AddressSanitizer", "LeakSanitizer", "internal error", "terminate"})
    EXPECT_EQ(r.err.find(bad), std::string::npos) << r.err;
  std::error_code ec;
  if (fs::exists(out, ec)) {
    std::vector<std::string> left;
    for (const auto& e : fs::directory_iterator(out)) left.push_back(e.path().filename().string());
    EXPECT_TRUE(left.empty()) << "left in the output directory: " << testing::PrintToString(left);
    fs::remove(out, ec);  // an empty directory is as good as none
  }
  EXPECT_EQ(work.entries(), (std::vector<std::string>{})) << "files beside the output directory";
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput, testing::ValuesIn(kTable), case_name);

// Every committed corpus file is exercised by at least one row (no file silently unused).
TEST(BadInputCorpus, EveryFileHasARow) {
  std::set<std::string> used;
  for (const Case& c : kTable) used.insert(c.file);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(corpus_dir())) {
    const std::string name = e.path().filename().string();
    if (name == "generate" || name == "README.md") continue;
    ++files;
    EXPECT_TRUE(used.count(name)) << name << " has no row in kTable";
  }
  EXPECT_GE(files, 40u);
}

}  // namespace
}  // namespace cleanpath::test
