// Entry point of the bare-metal test image: runs the shared program (program.hpp) and prints its lines
// over semihosting. RETRO_IMAGE_SCALAR (double or float) is set per image by CMakeLists.txt.
#include <cstddef>

#include "footprint.hpp"
#include "program.hpp"
#include "semihosting.hpp"

#ifndef RETRO_IMAGE_SCALAR
#error "RETRO_IMAGE_SCALAR must be double or float"
#endif

extern "C" std::size_t retro_stack_high_water_bytes();
extern "C" int retro_image_main();

namespace {
// The program's large objects live in .bss, never on the 64 KiB stack.
retro::embedded::ProgramState<RETRO_IMAGE_SCALAR> g_state;
}  // namespace

extern "C" int retro_image_main() {
  retro::embedded::Report report(&retro::embedded::semihosting_write);
  report.comment("retro embedded image (Cortex-M7, qemu mps2-an500), scalar " RETRO_IMAGE_SCALAR_NAME);
  const int status = retro::embedded::run_program<RETRO_IMAGE_SCALAR>(report, g_state);
  report.comment_integer("sizeof_program_state_bytes", static_cast<long>(sizeof(g_state)));
  using retro::embedded::kSolverBytes;
  using S = RETRO_IMAGE_SCALAR;
  report.comment_integer("ddp_bytes_torque_form_T10", static_cast<long>(kSolverBytes<S, 14, 7, 10>));
  report.comment_integer("ddp_bytes_torque_form_T20", static_cast<long>(kSolverBytes<S, 14, 7, 20>));
  report.comment_integer("ddp_bytes_paper_form_T10", static_cast<long>(kSolverBytes<S, 13, 7, 10>));
  report.comment_integer("ddp_bytes_paper_form_T20", static_cast<long>(kSolverBytes<S, 13, 7, 20>));
  report.comment_integer("adjust_bytes_T10", static_cast<long>(retro::embedded::kAdjustBytes<S, 10>));
  report.comment_integer("adjust_bytes_T20", static_cast<long>(retro::embedded::kAdjustBytes<S, 20>));
  report.comment_integer("controller_horizon", retro::embedded::kControllerHorizon);
  report.comment_integer("planner_bytes_used", static_cast<long>(sizeof(g_state.planner)));
  report.comment_integer("controller_bytes_used", static_cast<long>(sizeof(g_state.controller)));
  using retro::embedded::kControllerBytes;
  using retro::embedded::kPlannerBytes;
  using retro::embedded::kTickStackTBytes;
  report.comment_integer("planner_bytes_T10", static_cast<long>(kPlannerBytes<S, 10>));
  report.comment_integer("planner_bytes_T20", static_cast<long>(kPlannerBytes<S, 20>));
  report.comment_integer("controller_bytes_T10", static_cast<long>(kControllerBytes<S, 10>));
  report.comment_integer("controller_bytes_T20", static_cast<long>(kControllerBytes<S, 20>));
  report.comment_integer("tick_stack_T_bytes_T10", static_cast<long>(kTickStackTBytes<S, 10>));
  report.comment_integer("tick_stack_T_bytes_T20", static_cast<long>(kTickStackTBytes<S, 20>));
  report.comment_integer("stack_high_water_bytes", static_cast<long>(retro_stack_high_water_bytes()));
  return status;
}
