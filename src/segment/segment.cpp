// PLACEHOLDER until the segmentation lands.
#include "cleanpath/segment/segment.hpp"
#include "cleanpath/core/error.hpp"
namespace cleanpath {
Layering parse_layering(const std::string&) { fail("segment not built yet"); }
std::string layering_name(Layering) { return "?"; }
Labelling parse_labelling(const std::string&) { fail("segment not built yet"); }
std::string labelling_name(Labelling) { return "?"; }
void validate(const SegmentParams&) { fail("segment not built yet"); }
Slices segment(const PointCloud&, const SegmentParams&) { fail("segment not built yet"); }
}  // namespace cleanpath
