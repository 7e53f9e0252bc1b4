// PLACEHOLDER until the synth helper lands the simulator.
#include "cleanpath/cloud/synth.hpp"
#include "cleanpath/core/error.hpp"
namespace cleanpath {
RadomeShapeKind parse_shape(const std::string&) { fail("synth not built yet"); }
std::string shape_name(RadomeShapeKind) { return "?"; }
void RadomeShape::validate() const { fail("synth not built yet"); }
double RadomeShape::radius_at(double) const { fail("synth not built yet"); }
Eigen::Vector3d RadomeShape::normal_at(const Eigen::Vector3d&) const { fail("synth not built yet"); }
double RadomeShape::distance_to_surface(const Eigen::Vector3d&) const { fail("synth not built yet"); }
Eigen::Vector3d RadomeShape::closest_point(const Eigen::Vector3d&) const { fail("synth not built yet"); }
double RadomeShape::area_mm2() const { fail("synth not built yet"); }
SynthResult synth_radome(const SynthParams&) { fail("synth not built yet"); }
std::string truth_to_json(const SynthTruth&, const SynthParams&) { fail("synth not built yet"); }
SynthTruth read_truth(const std::filesystem::path& p) { fail(p, "synth not built yet"); }
}
