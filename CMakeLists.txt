cmake_minimum_required(VERSION 3.25)
project(cleanpath VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CLEANPATH_WERROR "Treat warnings as errors" OFF)
option(CLEANPATH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CLEANPATH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CLEANPATH_BUILD_BENCH "Build the Google Benchmark programs" ON)
# libFuzzer targets in tests/fuzz (scripts/fuzz-smoke); implies CLEANPATH_SANITIZE, needs clang.
option(CLEANPATH_FUZZ "Build the libFuzzer targets (clang only)" OFF)
if(CLEANPATH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CLEANPATH_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++); this is ${CMAKE_CXX_COMPILER_ID}")
  endif()
  set(CLEANPATH_SANITIZE ON CACHE BOOL "" FORCE)
endif()
# The one setting through which tests find ../shared (real third-party scans, the paper).
set(CLEANPATH_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "Folder holding data/ with real third-party scans; tests that need it skip when it is absent")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(ZLIB REQUIRED)
find_package(CLI11 QUIET CONFIG)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
# OpenCV: only core/imgproc (Debian's per-module -dev packages ship no CMake config; the
# libopencv-dev meta package that does would pull in all of OpenCV). Not imgcodecs: it links 139
# shared libraries (GDAL, poppler, x265, ...) into every process; PNGs are core/png's, on zlib.
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(m core imgproc)
  find_library(OPENCV_${m}_LIBRARY opencv_${m} REQUIRED)
  list(APPEND OPENCV_LIBS ${OPENCV_${m}_LIBRARY})
endforeach()

add_library(cleanpath_warnings INTERFACE)
target_compile_options(cleanpath_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${CLEANPATH_WERROR}>:-Werror>)
if(CLEANPATH_SANITIZE)
  target_compile_options(cleanpath_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(cleanpath_warnings INTERFACE -fsanitize=address,undefined)
endif()

# The library: every stage, one folder each (see DEVELOPERS.md, house plan).
file(GLOB_RECURSE CLEANPATH_SOURCES CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/*.cpp")
add_library(cleanpath STATIC ${CLEANPATH_SOURCES})
target_include_directories(cleanpath PUBLIC "${PROJECT_SOURCE_DIR}/include"
  PRIVATE "${PROJECT_SOURCE_DIR}/src")
# Third-party headers as system includes: their own warnings (OpenCV's deprecated enum arithmetic
# under C++20) are not ours to fix and must not fail -Werror builds.
target_include_directories(cleanpath SYSTEM PRIVATE ${NANOFLANN_INCLUDE_DIR} ${OPENCV_INCLUDE_DIR})
target_link_libraries(cleanpath PUBLIC Eigen3::Eigen TBB::tbb fmt::fmt spdlog::spdlog
  nlohmann_json::nlohmann_json yaml-cpp PRIVATE ${OPENCV_LIBS} ZLIB::ZLIB cleanpath_warnings)
# Never fuse a*b + c into an FMA (where a target has one, e.g. the AVX-512 kernels): results must
# not depend on the CPU the program runs on (preprocess/simd.hpp).
target_compile_options(cleanpath PRIVATE -ffp-contract=off)
target_compile_definitions(cleanpath PUBLIC CLEANPATH_VERSION="${PROJECT_VERSION}"
  SPDLOG_FMT_EXTERNAL)
# Precompiled headers: Eigen, fmt, json and the standard library are most of every file's compile
# time (a fresh build is part of every CI run, twice: release and asan).
option(CLEANPATH_PCH "Precompiled headers for the library, the CLI and the tests" ON)
if(CLEANPATH_PCH)
  target_precompile_headers(cleanpath PRIVATE <algorithm> <cmath> <string> <vector> <Eigen/Core>
    <Eigen/Geometry> <fmt/format.h> <nlohmann/json.hpp> <tbb/parallel_for.h>)
endif()
if(CLEANPATH_FUZZ)
  # libFuzzer's coverage feedback (-fsanitize=fuzzer-no-link) only in what the fuzz targets reach:
  # its comparison hooks make numeric code several times slower, and the sanitizer suite runs in
  # this same build (the asan preset).
  file(GLOB CLEANPATH_FUZZED_SOURCES "${PROJECT_SOURCE_DIR}/src/cloud/*.cpp" "${PROJECT_SOURCE_DIR}/src/core/*.cpp"
       "${PROJECT_SOURCE_DIR}/src/job/config*.cpp" "${PROJECT_SOURCE_DIR}/src/robot/calibration*.cpp")
  # (not with the library's precompiled header, which is built without it: clang refuses the mix)
  set_source_files_properties(${CLEANPATH_FUZZED_SOURCES} PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link
    SKIP_PRECOMPILE_HEADERS ON)
endif()

# The report viewer (viewer/: three.js from npm, see viewer/build.mjs): `npm ci` once per lock file,
# then one minified bundle, generated as a C++ source compiled into the library (report/assets.hpp),
# so report.html needs nothing at run time. node_modules/ and the bundle are never committed.
find_program(NPM_PROGRAM npm)
find_program(NODE_PROGRAM node)
if(NOT NPM_PROGRAM OR NOT NODE_PROGRAM)
  message(FATAL_ERROR "node and npm are needed to build the report viewer: run scripts/install-deps")
endif()
set(CLEANPATH_VIEWER_DIR "${PROJECT_SOURCE_DIR}/viewer")
set(CLEANPATH_VIEWER_OUT "${PROJECT_BINARY_DIR}/viewer")
file(GLOB CLEANPATH_VIEWER_SOURCES CONFIGURE_DEPENDS "${CLEANPATH_VIEWER_DIR}/src/*")
add_custom_command(OUTPUT "${CLEANPATH_VIEWER_DIR}/node_modules/.package-lock.json"
  COMMAND "${NPM_PROGRAM}" ci --no-audit --no-fund --loglevel=error
  COMMAND "${CMAKE_COMMAND}" -E touch "${CLEANPATH_VIEWER_DIR}/node_modules/.package-lock.json"
  DEPENDS "${CLEANPATH_VIEWER_DIR}/package.json" "${CLEANPATH_VIEWER_DIR}/package-lock.json"
  WORKING_DIRECTORY "${CLEANPATH_VIEWER_DIR}" COMMENT "viewer: npm ci" VERBATIM)
add_custom_command(OUTPUT "${CLEANPATH_VIEWER_OUT}/viewer_assets.cpp" "${CLEANPATH_VIEWER_OUT}/viewer.js"
  COMMAND "${NODE_PROGRAM}" build.mjs --outdir "${CLEANPATH_VIEWER_OUT}"
  DEPENDS "${CLEANPATH_VIEWER_DIR}/node_modules/.package-lock.json" "${CLEANPATH_VIEWER_DIR}/build.mjs"
          ${CLEANPATH_VIEWER_SOURCES}
  WORKING_DIRECTORY "${CLEANPATH_VIEWER_DIR}" COMMENT "viewer: bundle" VERBATIM)
target_sources(cleanpath PRIVATE "${CLEANPATH_VIEWER_OUT}/viewer_assets.cpp")
# One long literal per asset (clang's -Woverlength-strings; every compiler we use takes it).
set_source_files_properties("${CLEANPATH_VIEWER_OUT}/viewer_assets.cpp" PROPERTIES COMPILE_OPTIONS
  "$<$<CXX_COMPILER_ID:Clang>:-Wno-overlength-strings>")

# The CLI: one file per subcommand, each registering itself.
file(GLOB CLEANPATH_APP_SOURCES CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/apps/cleanpath/*.cpp")
add_executable(cleanpath_cli ${CLEANPATH_APP_SOURCES})
set_target_properties(cleanpath_cli PROPERTIES OUTPUT_NAME cleanpath
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
target_include_directories(cleanpath_cli PRIVATE ${CLI11_INCLUDE_DIR})
target_link_libraries(cleanpath_cli PRIVATE cleanpath cleanpath_warnings)
if(CLEANPATH_PCH)
  target_precompile_headers(cleanpath_cli PRIVATE <CLI/CLI.hpp> <fmt/format.h> <Eigen/Core>)
endif()

if(CLEANPATH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CLEANPATH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(CLEANPATH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
