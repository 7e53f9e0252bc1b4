#pragma once
// The viewer assets compiled into cleanpath: viewer_assets.cpp is generated at build time by
// viewer/build.mjs (see CMakeLists.txt) from viewer/src — the page shell and one minified bundle of
// the viewer with three.js.
#include <string_view>

namespace cleanpath::report::detail {

/// viewer/src/shell.html: the page with @CLEANPATH_TITLE@, @CLEANPATH_VERSION@, @CLEANPATH_PLAN@,
/// @CLEANPATH_TARGETS@, @CLEANPATH_CLOUD@ and @CLEANPATH_BUNDLE@ to fill in.
std::string_view viewer_shell();
/// The minified viewer bundle (no "</script" inside).
std::string_view viewer_bundle();

}  // namespace cleanpath::report::detail
