#pragma once
// Internal to segment/: the OpenCV headers this stage uses (core, imgproc; PNGs are core/png's), included
// with the deprecated-enum warnings of OpenCV 4.6's own inline code silenced (the library's
// include directory is not a SYSTEM one, and -Werror would otherwise reject the headers).

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-enum-enum-conversion"
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#pragma GCC diagnostic pop
