#pragma once
// KUKA KRL writer: <name>.src (DEF <name>() with BAS(#INITMOV,0), BASE_DATA/TOOL_DATA from the
// program, then one local DEF per routine) and <name>.dat (DEFDAT with one DECL E6POS per target).
//
// Motions are LIN to E6POS targets in the base (work object) frame: X, Y, Z in mm, A/B/C the
// Z-Y'-X'' Euler angles in degrees (R = Rz(A) Ry(B) Rx(C)); $VEL.CP in m/s before every change of
// speed; fly-by with C_DIS and $APO.CDIS = Program::zone_mm. The laser is $OUT[laser_output]
// switched only by TRIGGER WHEN DISTANCE=0 (start of the move) or DISTANCE=1 (end of a move to an
// exact stop, for a dwell or the end of a routine), never by a bare $OUT in the advance run.
//
// Numbers: X/Y/Z with 4 decimals (mm), A/B/C with 7 (degrees); the controller's REAL is single
// precision (~7 significant digits), so it keeps ~1e-5 degrees of that.
//
// Cell moves: PTP XHOME (the controller's home in $config.dat) at the start, before a routine with
// Routine::home_before and at the end; the first target of each routine (the approach point) by
// PTP, the rest LIN. Manual turns: a HALT with the absolute angle ("turn the part to 90.00 deg
// (mark at 0 deg)") before every routine when there are several.
// Turntable (indexed): the table is the external axis E1 (deg) of every E6POS; $BASE is set per
// routine to the part at that routine's angle (BASE_DATA[k]). A coordinated turntable needs the
// controller's external-kinematics base (EK, MACHINE_DEF) set up for the table: not written
// (an Error); RAPID is.
// Laser off on every stop: KRL keeps outputs on a stop; the header names the line to add to the
// submit interpreter (sps.sub) that drops the output whenever the robot interpreter is not active.
// Program::laser_ready_input: WAIT FOR $IN[n] before the first routine.
//
// Limits: S and T are not written (LIN ignores them; the PTP to each routine's approach point
// takes the controller's nearest configuration: check it in T1 once). BASE_DATA[k] are relative to
// $WORLD taken as the robot base ($ROBROOT at the origin). TOOL_DATA[1] is overwritten with the
// program's tool.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "cleanpath/post/program.hpp"

namespace cleanpath {

/// Throws Error for a program KRL cannot represent (non-finite number, empty routine, identifier
/// longer than 24 characters).
std::vector<PostFile> write_krl(const Program& program);

/// KUKA A, B, C (degrees) of a rotation: R = Rz(A) Ry(B) Rx(C), B in [-90, 90]. At B = +-90 (gimbal
/// lock) C = 0 and A carries the whole rotation about the vertical.
Eigen::Vector3d krl_abc_deg(const Eigen::Quaterniond& q);

}  // namespace cleanpath
