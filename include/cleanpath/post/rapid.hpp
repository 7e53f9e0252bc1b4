#pragma once
// Paper section 3 runs the cleaning on an ABB IRB 6700 programmed in RAPID (from RobotStudio); it
// shows no program, so the layout below is ours. ABB RAPID (.mod) writer: one MODULE with tooldata, wobjdata, speeddata per distinct speed,
// zonedata, CONST robtargets and one PROC per routine (region) plus `main`, which calls them in
// order and asks the operator to turn the part (or index the turntable) between regions.
//
// Laser switching is never a bare SetDO after a fly-by point: a switch on a move that starts at a
// fine point is a SetDO at that point (the robot stands still there); a switch on a move that
// starts at a fly-by point is a TriggIO \Start (distance 0 from the start of the move) + TriggL.
// Dwell (step mode) is a fine point, laser on, WaitTime \InPos. The first target of a routine (the
// approach point on the tool axis, laser off) is reached by a joint move (MoveJ) at
// Program::travel_speed_mm_s, from home or from the previous routine's retract; the rest are linear.
// The last target of every routine is a fine point and the laser is off after it.
//
// Cell moves: `main` starts with MoveAbsJ to the home jointtarget, goes home again before a routine
// with Routine::home_before (a manual turn, a change of arm configuration) and at the end. Manual
// turns are absolute prompts ("Turn the part to 90.00 deg (its 0 deg mark at the fixture's 0 deg
// mark)"), asked before every routine when there are several, so a restart asks for the right one.
//
// Turntable (Program::turntable.present): ActUnit at the start, DeactUnit at the end; the work
// object is coordinated with the unit (wobjdata [FALSE, FALSE, "<unit>", uframe 0, oframe = the
// part on the table]); every robtarget and jointtarget carries the table angle in eax_a (deg). In
// indexed mode the angle changes between routines (the table turns during the joint move to the
// next approach, or during the move home); in coordinated mode along the path.
//
// Laser off on every stop: RAPID keeps outputs on a stop, so the writer adds a system module
// <name>_laser.sys with PROC <name>_laser_off (SetDO laser 0) and a SYS.cfg fragment <name>_SYS.cfg
// that loads it (CAB_TASK_MODULES, from HOME:/<name>/) and registers it as an event routine on the
// STOP, QSTOP, RESET and POWER_ON shelves (CAB_EXEC_HOOKS). The main module's header says how to
// install them. After a stop the laser stays off until the program switches it on again.
// Program::laser_ready: WaitDI <signal>, 1 before the first routine.
//
// Numbers: positions with 3 decimals (mm), quaternions with 9 decimals, normalised, q1 >= 0 and
// renormalised after rounding (the printed digits are unit within 1e-8). The controller stores
// `num` in single precision (~7 significant digits), i.e. ~1e-4 mm and ~1e-7 in a quaternion
// component: still unit within the controller's own 1e-6 tolerance.
//
// Limits: one external axis (eax_a); confdata is copied from ProgramTarget::conf, the writer does
// not check it against the joints. Past RapidParams::max_module_lines the program is split:
// the main module keeps the data and `main`, further modules `<name>_<k>` hold robtargets and the
// PROCs (a routine too long for one module becomes parts `<routine>_p<k>` called in order from
// PROC <routine> in the main module). All modules are loaded into the same task (T_ROB1).
#include <cstddef>
#include <vector>

#include "cleanpath/post/program.hpp"

namespace cleanpath {

struct RapidParams {
  std::size_t max_module_lines = 5000;  ///< a module never has more lines than this
};

/// Throws Error for a program RAPID cannot represent (bad identifier, non-finite number, empty
/// routine, identifier longer than 32 characters).
std::vector<PostFile> write_rapid(const Program& program, const RapidParams& params = {});

}  // namespace cleanpath
