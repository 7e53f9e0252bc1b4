#pragma once
// Small pose helpers the robot stage's files share (internal).
#include <Eigen/Geometry>

#include "cleanpath/plan/path.hpp"

namespace cleanpath::robot_detail {

/// A rotation by `a` (radians) about z.
inline Eigen::Isometry3d rot_z(double a) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return t;
}

/// The TCP pose of a target: its focal point with its tool frame (part frame).
inline Eigen::Isometry3d pose_of(const Target& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = t.orientation.toRotationMatrix();
  p.translation() = t.focus;
  return p;
}

}  // namespace cleanpath::robot_detail
