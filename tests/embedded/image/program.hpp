#pragma once
// The test program: fixed inputs through firmware_core, every result printed bit-exactly (report.hpp).
// The same source runs as the bare-metal image (image_main.cpp, under qemu-system-arm) and on the host
// (tests/embedded/host_main.cpp); the ctest test `embedded_qemu_matches_host` compares the two outputs.
//
// Everything lives in static storage or on the stack; nothing allocates (the image has no heap at all).
#include <cmath>
#include <cstddef>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "report.hpp"
#include "retro/adjust/adjustment.hpp"
#include "retro/adjust/belief_shift.hpp"
#include "retro/adjust/commit.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/adjust/paper_form.hpp"
#include "retro/adjust/sensitivity_form.hpp"
#include "retro/belief/ball_tracker.hpp"
#include "retro/belief/belief_trajectory.hpp"
#include "retro/belief/kl_divergence.hpp"
#include "retro/adjust/ddp_adapter.hpp"
#include "retro/adjust/panda_coupling.hpp"
#include "retro/control/catching_controller.hpp"
#include "retro/control/ddp_catch_planner.hpp"
#include "retro/ddp/lq_problem.hpp"
#include "retro/ddp/panda_torque_problem.hpp"
#include "retro/ddp/solver.hpp"
#include "retro/model/arm_data.hpp"
#include "retro/model/arm_model.hpp"
#include "retro/model/derivatives.hpp"
#include "retro/model/dynamics.hpp"
#include "retro/model/friction.hpp"
#include "retro/model/kinematics.hpp"
#include "retro/model/panda.hpp"

namespace retro::embedded {

// Section "eigen": a fixed-size Cholesky solve, the dense kernel under every solver in the core.
template <typename S>
void run_eigen_section(Report& r) noexcept {
  Eigen::Matrix<S, 7, 7> b;
  Eigen::Matrix<S, 7, 1> rhs;
  for (int i = 0; i < 7; ++i) {
    rhs(i) = S(0.25) * S(i) - S(0.6);
    for (int j = 0; j < 7; ++j) b(i, j) = S(0.1) * S(i + 1) - S(0.05) * S(j * j) + S(0.3) * S((i * j) % 3);
  }
  const Eigen::Matrix<S, 7, 7> a = b.transpose() * b + S(7) * Eigen::Matrix<S, 7, 7>::Identity();
  const Eigen::Matrix<S, 7, 1> x = a.llt().solve(rhs);
  r.matrix("eigen.llt_solve", x);
}

// Section "libm": the C library functions the core uses. glibc and newlib are different
// implementations; both are within 1 ulp, not necessarily the same ulp (see docs/embedded.md).
template <typename S>
void run_libm_section(Report& r) noexcept {
  using std::atan2, std::cos, std::exp, std::log, std::sin, std::sqrt;
  r.value("libm.sqrt", 0, sqrt(S(2)));
  r.value("libm.sin", 0, sin(S(0.7)));
  r.value("libm.cos", 0, cos(S(1.3)));
  r.value("libm.exp", 0, exp(S(-0.4)));
  r.value("libm.log", 0, log(S(2.5)));
  r.value("libm.atan2", 0, atan2(S(0.3), S(-0.8)));
}

inline constexpr int kBeliefHorizon = 10;  // belief trajectory steps of the image
inline constexpr int kLqHorizon = 10;      // generic DDP solver on a small box-constrained LQ problem
// Panda DDP, reference problem 1 (torque form, dt 10 ms). T = 10: every iteration runs the ABA
// derivatives (dual numbers) at each knot, the dominant cost under QEMU's TCG (docs/embedded.md).
inline constexpr int kPandaHorizon = 10;
// The catching controller's planner horizon (DdpCatchPlanner<S, T>). The firmware default is 50
// (about 1 MB of planner alone, docs/controller.md); 20 fits a 1 MiB part with the rest of this program
// and the 64 KiB stack (react() keeps a Plan<T> on the stack; worst static path 49 KiB at T = 20). docs/embedded.md has the
// largest T that fits.
inline constexpr int kControllerHorizon = 20;
inline constexpr int kControllerTicks = 80;  // 1 kHz ticks of the fixed throw (idle -> ... -> adjusting)

template <typename S>
using ImagePlanner = control::DdpCatchPlanner<S, kControllerHorizon>;
template <typename S>
using ImageController = control::CatchingController<ImagePlanner<S>, model::ArmModel<S>, model::ArmData<S>>;

// Everything large of the program, in one object the caller puts in static storage (the image's .bss).
template <typename S>
struct ProgramState {
  model::ArmModel<S> arm = model::make_panda<S>();
  model::ArmData<S> arm_data{};
  belief::BallTracker<S> tracker{};
  belief::BeliefTrajectory<S, kBeliefHorizon> belief{};
  ddp::LqProblem<S, 4, 2, kLqHorizon> lq{};
  ddp::Solver<ddp::LqProblem<S, 4, 2, kLqHorizon>, kLqHorizon> lq_solver{};
  adjust::Nominal<S, 4, 2, kLqHorizon> nominal{};
  std::array<belief::Gaussian3<S>, kLqHorizon + 1> prior{};
  std::array<belief::Gaussian3<S>, kLqHorizon + 1> posterior{};
  std::array<S, kLqHorizon + 1> kl{};
  adjust::PaperWorkspace<S, 4, 2, kLqHorizon> paper_ws{};
  adjust::Adjustment<S, 4, 2, kLqHorizon> paper{};
  adjust::SensitivityCache<S, 4, 2, kLqHorizon> sensitivity_cache{};
  adjust::SensitivityWorkspace<S, 4, 2, kLqHorizon> sensitivity_ws{};
  adjust::Adjustment<S, 4, 2, kLqHorizon> sensitivity{};
  // Panda DDP (reference problem 1) and the DDP-to-RETRO adapter on its plan.
  ddp::PandaTorqueProblem<S> panda{};
  ddp::Solver<ddp::PandaTorqueProblem<S>, kPandaHorizon> panda_solver{};
  typename ddp::PandaTorqueProblem<S>::Data panda_data{};
  adjust::DdpAdapterScratch<ddp::PandaTorqueProblem<S>> panda_scratch{};
  adjust::Nominal<S, 14, 7, kPandaHorizon> panda_nominal{};
  std::array<belief::Gaussian3<S>, kPandaHorizon + 1> panda_prior{};
  std::array<belief::Gaussian3<S>, kPandaHorizon + 1> panda_posterior{};
  adjust::SensitivityCache<S, 14, 7, kPandaHorizon> panda_cache{};
  adjust::SensitivityWorkspace<S, 14, 7, kPandaHorizon> panda_sens_ws{};
  adjust::Adjustment<S, 14, 7, kPandaHorizon> panda_adjustment{};
  // The catching controller with its DDP planner (the planner refers to `arm`, declared above).
  ImagePlanner<S> planner{arm};
  model::ArmData<S> controller_arm_data{};
  ImageController<S> controller{planner, arm, controller_arm_data};
  control::TickInput<S> tick_in{};
  control::TickOutput<S> tick_out{};
};

// Section "belief": eight camera observations of a throw (fixed, with fixed pseudo-noise) through the
// EKF tracker (4 to initialise, then fused one by one), the predicted belief trajectory, and the KL
// divergence between two of its steps.
template <typename S>
void run_belief_section(Report& r, ProgramState<S>& st) noexcept {
  st.tracker.reset();
  // Inputs are formed in S itself, so the float build has no double arithmetic anywhere.
  const S noise[8][3] = {{S(0.001), S(-0.002), S(0.0005)},  {S(-0.0015), S(0.001), S(0.002)},
                         {S(0.002), S(0.0005), S(-0.001)},   {S(-0.0005), S(-0.001), S(0.0015)},
                         {S(0.0012), S(0.002), S(-0.0008)},  {S(-0.002), S(-0.0006), S(0.001)},
                         {S(0.0004), S(0.0015), S(-0.002)},  {S(-0.001), S(0.0008), S(0.0003)}};
  for (int i = 0; i < 8; ++i) {
    const S t = S(0.01) * static_cast<S>(i + 1);  // s, 100 Hz camera
    const auto n = static_cast<std::size_t>(i);
    belief::Observation<S> obs;
    obs.t_s = t;
    obs.position_m = Vec3<S>(S(3) - S(6) * t + noise[n][0], S(0.4) - S(0.5) * t + noise[n][1],
                             S(1.2) + S(4) * t - S(4.905) * t * t + noise[n][2]);
    obs.valid = true;
    r.integer("belief.update_status", static_cast<long>(st.tracker.update(obs)));
  }
  r.integer("belief.track_state", static_cast<long>(st.tracker.state()));
  r.matrix("belief.x", st.tracker.data.x);
  r.matrix("belief.P", st.tracker.data.P);
  const auto status = belief::predict_belief(st.tracker.model, st.tracker.data, st.tracker.data.t_s, S(0.02), st.belief);
  r.integer("belief.predict_status", static_cast<long>(status));
  r.matrix("belief.final_mean", st.belief[kBeliefHorizon].mean);
  r.matrix("belief.final_covariance", st.belief[kBeliefHorizon].covariance);
  belief::KlStatus kl_status = belief::KlStatus::ok;
  const S kl = belief::kl_divergence(st.belief[5], st.belief[kBeliefHorizon], kl_status);
  r.integer("belief.kl_status", static_cast<long>(kl_status));
  r.value("belief.kl", 0, kl);
}

// Section "ddp_lq": the generic control-limited DDP solver on a planar double integrator (dt 0.1 s,
// |u| <= 1, so the box is active at the start), from a fixed initial state.
template <typename S>
void run_ddp_lq_section(Report& r, ProgramState<S>& st) noexcept {
  auto& p = st.lq;
  const S dt = S(0.1);
  for (int t = 0; t < kLqHorizon; ++t) {
    const auto i = static_cast<std::size_t>(t);
    p.A[i].setIdentity();
    p.A[i](0, 2) = dt;
    p.A[i](1, 3) = dt;
    p.B[i].setZero();
    p.B[i](0, 0) = S(0.5) * dt * dt;
    p.B[i](1, 1) = S(0.5) * dt * dt;
    p.B[i](2, 0) = dt;
    p.B[i](3, 1) = dt;
    p.c[i].setZero();
    p.Q[i] = Vec<S, 4>(S(1), S(1), S(0.1), S(0.1)).asDiagonal();
    p.R[i] = S(0.05) * Mat<S, 2, 2>::Identity();
    p.S_ux[i].setZero();
    p.q[i].setZero();
    p.r[i].setZero();
    p.u_lower[i].setConstant(S(-1));
    p.u_upper[i].setConstant(S(1));
  }
  p.Q[kLqHorizon] = S(20) * Mat<S, 4, 4>::Identity();
  p.q[kLqHorizon].setZero();
  auto& solver = st.lq_solver;
  ddp::cold_start(solver.solution, Vec<S, 2>::Zero());
  const auto status = solver.solve(p, Vec<S, 4>(S(1), S(-0.5), S(0), S(0.3)));
  const auto& sol = solver.solution;
  r.integer("ddp_lq.status", static_cast<long>(status));
  r.integer("ddp_lq.iterations", sol.iterations);
  r.value("ddp_lq.cost", 0, sol.cost);
  r.matrix("ddp_lq.u_bar0", sol.u_bar[0]);
  r.matrix("ddp_lq.u_bar_last", sol.u_bar[kLqHorizon - 1]);
  r.matrix("ddp_lq.K0", sol.K[0]);
  r.matrix("ddp_lq.x_bar_T", sol.x_bar[kLqHorizon]);
  r.matrix("ddp_lq.V_xx0", sol.V_xx[0]);
}

// Section "model": the Panda model at a fixed state: FK, the TCP Jacobian, RNEA, gravity, CRBA, ABA,
// friction and the ABA derivatives.
template <typename S>
void run_model_section(Report& r, ProgramState<S>& st) noexcept {
  using model::JointVec;
  const JointVec<S> q = (JointVec<S>() << S(0.1), S(-0.6), S(0.25), S(-2.1), S(0.15), S(1.7), S(0.8)).finished();
  const JointVec<S> qd = (JointVec<S>() << S(0.3), S(-0.2), S(0.5), S(0.1), S(-0.4), S(0.6), S(-0.25)).finished();
  const JointVec<S> qdd = (JointVec<S>() << S(1), S(-0.5), S(0.7), S(0.2), S(-1.1), S(0.4), S(0.9)).finished();
  const JointVec<S> tau = (JointVec<S>() << S(2), S(-15), S(1.5), S(8), S(0.4), S(1.1), S(-0.2)).finished();
  auto& m = st.arm;
  auto& d = st.arm_data;
  r.integer("model.fk_status", static_cast<long>(model::forward_kinematics(m, d, q)));
  r.matrix("model.tcp_position", d.tcp_position);
  r.matrix("model.tcp_rotation", d.tcp_rotation);
  Mat<S, 6, model::kJoints> jac;
  r.integer("model.jacobian_status", static_cast<long>(model::tcp_jacobian(m, d, q, jac)));
  r.matrix("model.tcp_jacobian", jac);
  JointVec<S> out;
  r.integer("model.rnea_status", static_cast<long>(model::rnea(m, d, q, qd, qdd, out)));
  r.matrix("model.rnea", out);
  r.integer("model.gravity_status", static_cast<long>(model::gravity_torque(m, d, q, out)));
  r.matrix("model.gravity", out);
  Mat<S, model::kJoints, model::kJoints> mass;
  r.integer("model.crba_status", static_cast<long>(model::crba(m, d, q, mass)));
  r.matrix("model.crba", mass);
  r.integer("model.aba_status", static_cast<long>(model::aba(m, d, q, qd, tau, out)));
  r.matrix("model.aba", out);
  r.integer("model.friction_status", static_cast<long>(model::friction_torque(m, qd, out)));
  r.matrix("model.friction", out);
  Mat<S, model::kJoints, model::kJoints> dq, dqd, dtau;
  r.integer("model.aba_derivatives_status", static_cast<long>(model::aba_derivatives(m, d, q, qd, tau, dq, dqd, dtau)));
  r.matrix("model.daba_dq", dq);
  r.matrix("model.daba_dqd", dqd);
  r.matrix("model.daba_dtau", dtau);
}

// Section "adjust": one RETRO adjustment of the LQ plan (section ddp_lq) for a belief shift of its target.
// The nominal is that DDP solution; the task point is the planar position h(x) = (p_x, p_y, 0) with
// weights matching the cost (W = diag(1, 1, 0), terminal 20). Prior and posterior are fixed Gaussians.
// Both forms: the paper form (KL trigger, first-exit desirability, HJB law) and the sensitivity form;
// then the paper adjustment is committed.
template <typename S>
void run_adjust_section(Report& r, ProgramState<S>& st) noexcept {
  constexpr int T = kLqHorizon;
  const auto& sol = st.lq_solver.solution;
  auto& n = st.nominal;
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    n.x_bar[i] = sol.x_bar[i];
    n.task_point[i] = Vec3<S>(sol.x_bar[i](0), sol.x_bar[i](1), S(0));
    n.task_jacobian[i].setZero();
    n.task_jacobian[i](0, 0) = S(1);
    n.task_jacobian[i](1, 1) = S(1);
    n.target_weight[i] = Vec3<S>(S(1), S(1), S(0)).asDiagonal();
    if (t == T) n.target_weight[i] = Vec3<S>(S(20), S(20), S(0)).asDiagonal();
    const S s_t = static_cast<S>(t) / static_cast<S>(T);
    st.prior[i].mean = Vec3<S>(S(0.1) * s_t, S(-0.05), S(0));
    st.prior[i].covariance = S(0.01) * Mat3<S>::Identity();
    st.posterior[i].mean = st.prior[i].mean + Vec3<S>(S(0.02), S(-0.01) * s_t, S(0.005));
    st.posterior[i].covariance = S(0.012) * Mat3<S>::Identity();
    st.posterior[i].covariance(0, 1) = st.posterior[i].covariance(1, 0) = S(0.001);
    if (t == T) continue;
    n.u_bar[i] = sol.u_bar[i];
    n.f_x[i] = sol.f_x[i];
    n.f_u[i] = sol.f_u[i];
    n.K[i] = sol.K[i];
    n.Q_uu[i] = sol.Q_uu[i];
    n.l_uu[i] = st.lq.R[i];
    for (int j = 0; j < 2; ++j) n.u_free[i](j) = ((sol.clamped[i] >> j) & 1u) != 0u ? S(0) : S(1);
  }
  n.t0_s = S(0);
  n.dt_s = S(0.1);
  const auto shift = adjust::detect_shift<S, T>(st.prior, st.posterior, S(0.05), st.kl);
  r.integer("adjust.shift_status", static_cast<long>(shift.status));
  r.integer("adjust.shift_triggered", shift.triggered ? 1 : 0);
  r.value("adjust.max_kl", 0, shift.max_kl);
  const adjust::PaperSettings<S> settings{};
  r.integer("adjust.paper_status",
            static_cast<long>(adjust::paper_adjust(n, st.prior, st.posterior, settings, st.paper_ws, st.paper)));
  r.matrix("adjust.paper_du0", st.paper.delta_u[0]);
  r.matrix("adjust.paper_du_last", st.paper.delta_u[T - 1]);
  r.matrix("adjust.paper_dx_T", st.paper.delta_x[T]);
  r.integer("adjust.prepare_status", static_cast<long>(adjust::prepare_sensitivity(n, st.sensitivity_cache)));
  r.integer("adjust.sensitivity_status",
            static_cast<long>(adjust::sensitivity_adjust(n, st.sensitivity_cache, st.prior, st.posterior,
                                                         st.sensitivity_ws, st.sensitivity)));
  r.matrix("adjust.sensitivity_du0", st.sensitivity.delta_u[0]);
  r.matrix("adjust.sensitivity_dx_T", st.sensitivity.delta_x[T]);
  r.integer("adjust.commit_status", static_cast<long>(adjust::commit_adjustment<S, 4, 2, T>(n, st.prior, st.posterior, st.paper)));
  r.matrix("adjust.committed_u0", n.u_bar[0]);
}

// Section "ddp_panda": reference problem 1 of docs/ddp.md (tests/ddp/panda_fixtures.hpp): the torque form,
// p* = (0.6, 0, 0.5), x0 = (q_home, 0), u_ref = g(q_home), dt = 10 ms, here at T = kPandaHorizon, cold
// started at u_ref, with the solver's default settings.
template <typename S>
void run_ddp_panda_section(Report& r, ProgramState<S>& st) noexcept {
  constexpr int T = kPandaHorizon;
  auto& p = st.panda;
  p.model = st.arm;
  p.dt = S(0.01);
  const model::JointVec<S> q0 = model::panda_home<S>();
  p.cost.q_ref = q0;
  p.cost.qd_ref.setZero();
  r.integer("ddp_panda.gravity_status", static_cast<long>(model::gravity_torque(p.model, st.arm_data, q0, p.cost.u_ref)));
  r.integer("ddp_panda.valid", p.valid() ? 1 : 0);
  auto& solver = st.panda_solver;
  ddp::cold_start(solver.solution, p.cost.u_ref);
  const auto status = solver.solve(p, ddp::PandaTorqueProblem<S>::initial_state(q0, model::JointVec<S>::Zero()));
  const auto& sol = solver.solution;
  r.integer("ddp_panda.status", static_cast<long>(status));
  r.integer("ddp_panda.iterations", sol.iterations);
  r.value("ddp_panda.cost", 0, sol.cost);
  r.matrix("ddp_panda.u_bar0", sol.u_bar[0]);
  r.matrix("ddp_panda.u_bar_last", sol.u_bar[T - 1]);
  r.matrix("ddp_panda.x_bar_T", sol.x_bar[T]);
  r.matrix("ddp_panda.K0_row0", sol.K[0].row(0));
  (void)model::forward_kinematics(p.model, st.panda_data.arm, model::JointVec<S>(sol.x_bar[T].template head<7>()));
  r.matrix("ddp_panda.tcp_T", st.panda_data.arm.tcp_position);
}

// Section "panda_adjust": the DDP-to-RETRO adapter on the Panda plan (nominal_from_ddp, the torque form's
// target coupling), then the sensitivity form for a belief shift of the target (prior at p*, the
// posterior 2 cm off), as the planner does it.
template <typename S>
void run_panda_adjust_section(Report& r, ProgramState<S>& st) noexcept {
  constexpr int T = kPandaHorizon;
  auto& n = st.panda_nominal;
  const auto& p = st.panda;
  r.integer("panda_adjust.adapter_status",
            static_cast<long>(adjust::nominal_from_ddp<ddp::PandaTorqueProblem<S>, T>(
                p, st.panda_data, st.panda_scratch, st.panda_solver.solution, S(0), p.dt, n)));
  r.integer("panda_adjust.coupling_status", static_cast<long>(adjust::set_target_coupling<S, T>(p, st.panda_data, n)));
  r.matrix("panda_adjust.l_uu0_diag", n.l_uu[0].diagonal());
  r.matrix("panda_adjust.task_point_T", n.task_point[T]);
  for (int t = 0; t <= T; ++t) {
    const auto i = static_cast<std::size_t>(t);
    const S s_t = static_cast<S>(t) / static_cast<S>(T);
    st.panda_prior[i].mean = p.cost.target;
    st.panda_prior[i].covariance = S(1e-4) * Mat3<S>::Identity();
    st.panda_posterior[i].mean = p.cost.target + Vec3<S>(S(0.02), S(-0.01) * s_t, S(0.01));
    st.panda_posterior[i].covariance = S(1.2e-4) * Mat3<S>::Identity();
  }
  r.integer("panda_adjust.prepare_status", static_cast<long>(adjust::prepare_sensitivity(n, st.panda_cache)));
  r.integer("panda_adjust.sensitivity_status",
            static_cast<long>(adjust::sensitivity_adjust(n, st.panda_cache, st.panda_prior, st.panda_posterior,
                                                         st.panda_sens_ws, st.panda_adjustment)));
  r.matrix("panda_adjust.du0", st.panda_adjustment.delta_u[0]);
  r.matrix("panda_adjust.du_last", st.panda_adjustment.delta_u[T - 1]);
  r.matrix("panda_adjust.dx_T", st.panda_adjustment.delta_x[T]);
}

// Section "controller": the catching controller (DdpCatchPlanner<S, kControllerHorizon>, RETRO
// sensitivity form, torque interface) through kControllerTicks 1 kHz ticks of a fixed throw. The arm is
// held at q_home (measured state constant, stamps advancing); a camera frame every 5 ticks (200 Hz) of a
// drag-free ballistic ball from (3, 0.4, 1.3), closed form in S with a fixed pseudo-noise pattern. The
// settings shorten the planning lead (plan_max_ticks 10) so that the run passes idle -> tracking ->
// planning -> executing (-> adjusting) within the tick budget.
template <typename S>
void run_controller_section(Report& r, ProgramState<S>& st) noexcept {
  control::ControllerSettings<S> cs;
  cs.plan_max_ticks = 10;
  const control::InterceptSettings<S> is{};
  belief::BallTrackerModel<S> tm;
  tm.settings.measurement_sigma_m = S(0.002);
  auto& c = st.controller;
  r.integer("controller.configure", c.configure(cs, is, tm) ? 1 : 0);
  const S noise[5][3] = {{S(0.0008), S(-0.0005), S(0.0003)},
                         {S(-0.0004), S(0.0007), S(-0.0006)},
                         {S(0.0002), S(-0.0009), S(0.0005)},
                         {S(-0.0007), S(0.0001), S(0.0008)},
                         {S(0.0005), S(0.0004), S(-0.0002)}};
  // Ball: released at t = 0 from p0 with v0, p(t) = p0 + v0 t + g t^2 / 2 (aimed to pass near (0.5, 0.1, 0.5)).
  const Vec3<S> p0(S(3), S(0.4), S(1.3));
  const Vec3<S> v0(S(-3.125), S(-0.375), S(3.0));
  auto& in = st.tick_in;
  auto& out = st.tick_out;
  for (int tick = 0; tick < kControllerTicks; ++tick) {
    const S t = S(0.001) * static_cast<S>(tick);
    in.now_s = t;
    in.q = cs.q_home;
    in.qd.setZero();
    in.joint_stamp_s = t;
    in.observation_count = 0;
    if (tick % 5 == 0) {
      const auto k = static_cast<std::size_t>((tick / 5) % 5);
      auto& o = in.observations[0];
      o.t_s = t;
      o.position_m = p0 + t * v0 + Vec3<S>(noise[k][0], noise[k][1], noise[k][2]);
      o.position_m.z() -= S(4.905) * t * t;
      o.valid = true;
      in.observation_count = 1;
    }
    c.tick(in, out);
    r.integer("controller.state", static_cast<long>(out.state));
    r.matrix("controller.command", out.value);
  }
  r.integer("controller.final_state", static_cast<long>(c.state()));
  r.integer("controller.fault", static_cast<long>(c.fault()));
  const auto& stats = c.stats();
  r.integer("controller.stats_fused", static_cast<long>(stats.fused));
  r.integer("controller.stats_plans", static_cast<long>(stats.plans));
  r.integer("controller.stats_adjustments", static_cast<long>(stats.adjustments));
  r.integer("controller.stats_kl_triggers", static_cast<long>(stats.kl_triggers));
  r.integer("controller.stats_planner_iterations", static_cast<long>(stats.planner_iterations));
  r.integer("controller.has_intercept", c.has_intercept() ? 1 : 0);
  r.value("controller.intercept_time", 0, c.intercept().time_s);
  r.matrix("controller.intercept_point", c.intercept().point_m);
  r.value("controller.last_max_kl", 0, c.last_max_kl());
  const auto& sol = st.planner.solution();
  r.integer("controller.solver_status", static_cast<long>(st.planner.last_solver_status()));
  r.integer("controller.solver_iterations", sol.iterations);
  r.value("controller.plan_cost", 0, sol.cost);
  r.integer("controller.adjust_status", static_cast<long>(st.planner.last_adjust_status()));
  const auto& plan = c.plan();
  r.integer("controller.plan_valid", plan.valid ? 1 : 0);
  r.value("controller.plan_t0", 0, plan.t0_s);
  r.value("controller.plan_dt", 0, plan.dt_s);
  r.matrix("controller.plan_u0", plan.u[0]);
  r.matrix("controller.plan_u_last", plan.u[kControllerHorizon - 1]);
  r.matrix("controller.plan_x_T", plan.x[kControllerHorizon]);
}

// Runs every section; returns 0 (a failing firmware status is printed and compared, not fatal here).
template <typename S>
int run_program(Report& r, ProgramState<S>& st) noexcept {
  run_eigen_section<S>(r);
  run_libm_section<S>(r);
  run_model_section<S>(r, st);
  run_belief_section<S>(r, st);
  run_ddp_lq_section<S>(r, st);
  run_adjust_section<S>(r, st);
  run_ddp_panda_section<S>(r, st);
  run_panda_adjust_section<S>(r, st);
  run_controller_section<S>(r, st);
  r.integer("end.lines", r.lines() + 1);
  return 0;
}

}  // namespace retro::embedded
