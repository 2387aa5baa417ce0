#pragma once
// Memory footprint of the DDP solver for the Panda problem sizes, measured with sizeof on the target.
//
// sizeof(Workspace<P, T>) + sizeof(Solution<P, T>) is the solver's whole memory (workspace.hpp). It
// depends only on NX, NU, the problem's Data and T, so a stand-in problem with the shipped dimensions
// (torque form NX 14, NU 7; paper form NX 13, NU 7) and the arm model's workspace as its Data measures
// it without instantiating a solve. The image prints the figures as '#' lines (not compared with the
// host: they are target facts), and docs/embedded.md extrapolates them to the largest horizon that fits.
#include <cstddef>

#include "retro/adjust/adjustment.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/adjust/paper_form.hpp"
#include "retro/adjust/sensitivity_form.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/control/catching_controller.hpp"
#include "retro/control/ddp_catch_planner.hpp"
#include "retro/control/plan.hpp"
#include "retro/ddp/problem.hpp"
#include "retro/ddp/solution.hpp"
#include "retro/ddp/workspace.hpp"
#include "retro/model/arm_data.hpp"

namespace retro::embedded {

template <typename S, int NX_, int NU_>
struct FootprintProblem {
  using Scalar = S;
  static constexpr int NX = NX_;
  static constexpr int NU = NU_;
  struct Data {
    model::ArmData<S> arm{};
  };
  // Declarations only: enough for the Problem concept, never called.
  S running(Data&, const Vec<S, NX>&, const Vec<S, NU>&, int, Vec<S, NX>&) const noexcept;
  S running_derivatives(Data&, const Vec<S, NX>&, const Vec<S, NU>&, int, ddp::RunningDerivatives<S, NX, NU>&) const noexcept;
  S terminal(Data&, const Vec<S, NX>&) const noexcept;
  S terminal_derivatives(Data&, const Vec<S, NX>&, Vec<S, NX>&, Mat<S, NX, NX>&) const noexcept;
  void control_bounds(int, Vec<S, NU>&, Vec<S, NU>&) const noexcept;
};

template <typename S, int NX, int NU, int T>
inline constexpr std::size_t kSolverBytes =
    sizeof(ddp::Workspace<FootprintProblem<S, NX, NU>, T>) + sizeof(ddp::Solution<FootprintProblem<S, NX, NU>, T>);

// What RETRO adds per plan (NX 14, NU 7): the nominal, the paper-form workspace, two adjustments (paper
// and sensitivity), the sensitivity cache and workspace, and the prior and posterior belief trajectories.
template <typename S, int T>
inline constexpr std::size_t kAdjustBytes =
    sizeof(adjust::Nominal<S, 14, 7, T>) + sizeof(adjust::PaperWorkspace<S, 14, 7, T>) +
    2 * sizeof(adjust::Adjustment<S, 14, 7, T>) + sizeof(adjust::SensitivityCache<S, 14, 7, T>) +
    sizeof(adjust::SensitivityWorkspace<S, 14, 7, T>) + 2 * sizeof(belief::BeliefTrajectory<S, T>);

// The catching controller at planner horizon T: the DdpCatchPlanner (catch problem NX 14, NU 7: DDP
// workspace and solution, the RETRO nominal, caches, workspaces, adjustment, two belief trajectories) and
// the CatchingController (plan, tracker, two belief trajectories, event log, settings).
template <typename S, int T>
inline constexpr std::size_t kPlannerBytes = sizeof(control::DdpCatchPlanner<S, T>);
template <typename S, int T>
inline constexpr std::size_t kControllerBytes =
    sizeof(control::CatchingController<control::DdpCatchPlanner<S, T>, model::ArmModel<S>, model::ArmData<S>>);
// What the controller's tick keeps on the stack and grows with T: react() holds a candidate Plan and a
// posterior belief trajectory, start_first_plan() a belief trajectory.
template <typename S, int T>
inline constexpr std::size_t kTickStackTBytes =
    sizeof(control::Plan<S, 14, 7, T>) + sizeof(belief::BeliefTrajectory<S, T>);

}  // namespace retro::embedded
