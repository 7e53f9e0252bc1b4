find_package(GTest REQUIRED)
include(GoogleTest)

# Shared test helpers (paths to ../shared, temp dirs, running the CLI).
add_library(cleanpath_test_support STATIC support/test_support.cpp)
target_include_directories(cleanpath_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(cleanpath_test_support PUBLIC cleanpath GTest::gtest ZLIB::ZLIB cleanpath_warnings)
target_compile_definitions(cleanpath_test_support PUBLIC
  CLEANPATH_SHARED_DIR="${CLEANPATH_SHARED_DIR}"
  CLEANPATH_CLI="$<TARGET_FILE:cleanpath_cli>"
  CLEANPATH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CLEANPATH_VERSION_TEST="${PROJECT_VERSION}")
if(CLEANPATH_PCH)
  target_precompile_headers(cleanpath_test_support PRIVATE <gtest/gtest.h> <algorithm> <cmath> <string>
    <vector> <Eigen/Core> <Eigen/Geometry> <fmt/format.h> <nlohmann/json.hpp>)
endif()

# One GoogleTest executable per tests/<stage>/test_*.cpp, mirroring the stages; one ctest test per
# gtest test, except the files listed here (run whole, see below).
set(CLEANPATH_ONE_PROCESS_TESTS plan_test_plan robot_test_cell robot_test_placement)
file(GLOB_RECURSE CLEANPATH_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cpp")
list(FILTER CLEANPATH_TEST_SOURCES EXCLUDE REGEX "/support/")  # the helper library, not a test
foreach(src IN LISTS CLEANPATH_TEST_SOURCES)
  get_filename_component(stage "${src}" DIRECTORY)
  get_filename_component(stage "${stage}" NAME)
  get_filename_component(name "${src}" NAME_WE)
  set(target "${stage}_${name}")
  add_executable(${target} "${src}")
  target_link_libraries(${target} PRIVATE cleanpath_test_support GTest::gtest_main cleanpath_warnings)
  target_include_directories(${target} PRIVATE "${PROJECT_SOURCE_DIR}/src")
  add_dependencies(${target} cleanpath_cli)
  if(CLEANPATH_PCH)
    target_precompile_headers(${target} REUSE_FROM cleanpath_test_support)
  endif()
  if(target IN_LIST CLEANPATH_ONE_PROCESS_TESTS)
    # One ctest test for the whole file: its tests share one expensive fixture (a function-local
    # static), which one process per test would rebuild each time (12 x 18 s under ASan).
    add_test(NAME "${stage}.${name}" COMMAND ${target})
    set_tests_properties("${stage}.${name}" PROPERTIES ENVIRONMENT "CLEANPATH_SHARED_DIR=${CLEANPATH_SHARED_DIR}")
  else()
    gtest_discover_tests(${target} TEST_PREFIX "${stage}." DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "CLEANPATH_SHARED_DIR=${CLEANPATH_SHARED_DIR}")
  endif()
endforeach()

# Tests that are not one gtest file each (the report's browser test).
add_subdirectory(report)
