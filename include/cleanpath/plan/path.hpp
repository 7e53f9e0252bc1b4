#pragma once
// The planned tool path (paper 2.3): an ordered list of tool targets in the PART frame (align/
// frame.hpp), each a full tool pose plus what the laser does there. Produced by plan/plan.hpp,
// consumed by robot/ (reachability, regions), post/ (programs) and verify/ (coverage, safety gate).
//
// Tool frame convention (paper eq. 18, Fig. 10): the tool point Q = u + L n is where the laser head
// is, u the aim point on the surface, n the outward unit surface normal, L the focal distance. The
// tool z axis is -n (the beam, from the head towards the surface, hits it at right angles); tool x
// is along the direction of travel (kept continuous: no 180 degree roll flips); y = z x x. The
// robot's TCP (tool.tcp_mm) is the laser's FOCAL POINT, so a robot target is the focal point
// Q + L z = u with the same orientation.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace cleanpath {

enum class TargetKind { clean, transition, approach, retract };
/// "clean" | "transition" | "approach" | "retract".
std::string target_kind_name(TargetKind k);

struct Target {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< tool point Q (mm, part frame)
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< tool frame in the part frame
  Eigen::Vector3d focus = Eigen::Vector3d::Zero();  ///< focal point Q + L * tool z (mm, part frame)
  TargetKind kind = TargetKind::clean;
  int layer = -1;    ///< layer index (transitions: the layer they leave)
  int region = 0;    ///< angular region (robot/regions), 0 when there is one
  int slice = -1;    ///< the slice whose cleaning point this is, else -1 (samples between points)
  double speed_mm_s = 0;  ///< TCP speed on the move that ENDS at this target
  bool laser = false;     ///< laser on during the move that ends here
  bool fine = false;      ///< stop exactly here (step mode dwell, laser switching, path ends)
  double dwell_s = 0;     ///< step mode: time spent at this target with the laser on
  bool touch_up = false;  ///< part of the touch-up pass (plan/touch_up.hpp)

  Eigen::Vector3d tool_axis() const { return orientation * Eigen::Vector3d::UnitZ(); }
};

struct Path {
  std::vector<Target> targets;
};

}  // namespace cleanpath
