#pragma once
// The Franka Emika Panda with its public parameters (modified DH, Gaz et al. 2019 inertials and friction,
// the datasheet limits) plus the hand and a configurable TCP payload.
//
//   auto model = retro::model::make_panda<double>();                // 0.1 kg point mass at the TCP
//   auto bare  = retro::model::make_panda<double>(retro::model::Payload<double>{0.0, {}, {}});
//
// The raw tables below are constexpr; make_panda() itself is an ordinary inline function because Eigen's
// fixed-size types have no constexpr constructors. It does not allocate.
//
// Collision spheres (model.link_spheres, documented choice): 16 spheres placed by hand from the DH
// geometry and the published outer dimensions of the links (housings about 0.08 m radius at the joints,
// 0.06-0.07 m along the arm, the hand a 0.2 m bar across its y axis). They are a coarse, conservative
// cover of the arm for ball-arm clearance checks, not a tight fit; the catching cup at the TCP has none.
#include <array>
#include <numbers>

#include "retro/model/arm_model.hpp"

namespace retro::model {

namespace panda {
// Modified DH rows (a m, d m, alpha rad); theta offsets are all zero.
inline constexpr double kDh[kJoints][3] = {
    {0.0, 0.333, 0.0},
    {0.0, 0.0, -std::numbers::pi / 2},
    {0.0, 0.316, std::numbers::pi / 2},
    {0.0825, 0.0, std::numbers::pi / 2},
    {-0.0825, 0.384, -std::numbers::pi / 2},
    {0.0, 0.0, std::numbers::pi / 2},
    {0.088, 0.0, std::numbers::pi / 2},
};
inline constexpr double kFlangeD = 0.107;   // m, flange along z of link 7
inline constexpr double kHandYaw = -std::numbers::pi / 4;  // rad, hand frame about the flange z
inline constexpr double kTcpOffset = 0.1034;  // m, TCP along the hand z

// Gaz et al. (RA-L 2019): mass kg; CoM m (link frame); inertia about the CoM kg m^2: Ixx Iyy Izz Ixy Ixz Iyz.
inline constexpr double kInertial[kJoints][10] = {
    {4.970684, 0.003875, 0.002081, -0.04762, 0.70337, 0.70661, 0.009117, -1.39e-4, 6.772e-3, 0.019169},
    {0.646926, -0.003141, -0.02872, 0.003495, 0.007962, 0.02811, 0.025995, -3.925e-3, 1.0254e-2, 7.04e-4},
    {3.228604, 0.027518, 0.039252, -0.066502, 0.037242, 0.036155, 0.01083, -4.761e-3, -1.1396e-2, -1.2805e-2},
    {3.587895, -0.05317, 0.104419, 0.027454, 0.025853, 0.019552, 0.028323, 7.796e-3, -1.332e-3, 8.641e-3},
    {1.225946, -0.011953, 0.041065, -0.038437, 0.035549, 0.029474, 0.008627, -2.117e-3, -4.037e-3, 2.29e-4},
    {1.666555, 0.060149, -0.014117, -0.010517, 0.001964, 0.004354, 0.005433, 1.09e-4, -1.158e-3, 3.41e-4},
    {0.735522, 0.010517, -0.004252, 0.061597, 0.012516, 0.010027, 0.004815, -4.28e-4, -1.196e-3, -7.41e-4},
};
inline constexpr double kHand[10] = {0.73, -0.01, 0.0, 0.03, 0.001, 0.0025, 0.0017, 0.0, 0.0, 0.0};

inline constexpr double kQMin[kJoints] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
inline constexpr double kQMax[kJoints] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
inline constexpr double kQdMax[kJoints] = {2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100};
inline constexpr double kQddMax[kJoints] = {15, 7.5, 10, 12.5, 15, 20, 20};
inline constexpr double kJerkMax[kJoints] = {7500, 3750, 5000, 6250, 7500, 10000, 10000};
inline constexpr double kTauMax[kJoints] = {87, 87, 87, 87, 12, 12, 12};
inline constexpr double kDtauMax = 1000;  // N m / s, every joint

inline constexpr double kFriction[kJoints][3] = {
    {0.54615, 5.1181, 0.039533}, {0.87224, 9.0657, 0.025882}, {0.64068, 10.136, -0.04607},
    {1.2794, 5.5903, 0.036194},  {0.83904, 8.3469, 0.026226}, {0.30301, 17.133, -0.021047},
    {0.56489, 10.336, 0.0035526},
};

// Collision spheres: frame index, centre (m, in that frame), radius (m).
struct SphereRow {
  int link;
  double x, y, z, r;
};
inline constexpr SphereRow kSpheres[kLinkSpheres] = {
    {0, 0.0, 0.0, 0.06, 0.09},     // base
    {1, 0.0, 0.0, -0.19, 0.08},    // link 1 column
    {1, 0.0, 0.0, -0.06, 0.08},    // link 1 top
    {2, 0.0, 0.0, 0.0, 0.08},      // shoulder (joint 2 housing)
    {2, 0.0, -0.13, 0.0, 0.07},    // upper arm, lower half
    {3, 0.0, 0.0, -0.10, 0.07},    // upper arm, upper half
    {3, 0.0825, 0.0, -0.02, 0.07}, // elbow, link 3 side
    {4, 0.0, 0.0, 0.0, 0.08},      // elbow (joint 4 housing)
    {4, -0.0825, 0.12, 0.0, 0.065},// forearm start
    {5, 0.0, 0.0, -0.24, 0.06},    // forearm
    {5, 0.0, 0.06, -0.11, 0.055},  // forearm, wrist side
    {6, 0.0, 0.0, 0.0, 0.07},      // wrist (joint 6 housing)
    {7, 0.0, 0.0, 0.06, 0.06},     // link 7 up to the flange
    {8, 0.0, 0.0, 0.035, 0.05},    // hand centre
    {8, 0.0, 0.06, 0.035, 0.045},  // hand, +y side
    {8, 0.0, -0.06, 0.035, 0.045}, // hand, -y side
};

// Home pose q = (0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4) rad.
inline constexpr double kHome[kJoints] = {0.0, -std::numbers::pi / 4, 0.0, -3 * std::numbers::pi / 4, 0.0,
                                          std::numbers::pi / 2, std::numbers::pi / 4};

template <typename S>
inline Inertial<S> inertial_from_row(const double* r) noexcept {
  Inertial<S> in;
  in.mass = S(r[0]);
  in.com = Vec3<S>(S(r[1]), S(r[2]), S(r[3]));
  in.inertia_com << S(r[4]), S(r[7]), S(r[8]),  //
      S(r[7]), S(r[5]), S(r[9]),                //
      S(r[8]), S(r[9]), S(r[6]);
  return in;
}
}  // namespace panda

template <typename S>
inline JointVec<S> panda_home() noexcept {
  JointVec<S> q;
  for (int i = 0; i < kJoints; ++i) q(i) = S(panda::kHome[i]);
  return q;
}

template <typename S>
inline ArmModel<S> make_panda(const Payload<S>& payload = Payload<S>{}) noexcept {
  ArmModel<S> m;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    m.dh[k].a = S(panda::kDh[i][0]);
    m.dh[k].d = S(panda::kDh[i][1]);
    m.dh[k].alpha = S(panda::kDh[i][2]);
    m.dh[k].theta_offset = S(0);
    m.link_inertial[k] = panda::inertial_from_row<S>(panda::kInertial[i]);
    m.q_min(i) = S(panda::kQMin[i]);
    m.q_max(i) = S(panda::kQMax[i]);
    m.qd_max(i) = S(panda::kQdMax[i]);
    m.qdd_max(i) = S(panda::kQddMax[i]);
    m.jerk_max(i) = S(panda::kJerkMax[i]);
    m.tau_max(i) = S(panda::kTauMax[i]);
    m.dtau_max(i) = S(panda::kDtauMax);
    m.friction.p1(i) = S(panda::kFriction[i][0]);
    m.friction.p2(i) = S(panda::kFriction[i][1]);
    m.friction.p3(i) = S(panda::kFriction[i][2]);
  }
  m.hand_inertial = panda::inertial_from_row<S>(panda::kHand);
  m.payload = payload;
  m.flange_in_link7.rotation = Mat3<S>::Identity();
  m.flange_in_link7.translation = Vec3<S>(S(0), S(0), S(panda::kFlangeD));
  // Hand: the flange rotated by -pi/4 about z. cos(-pi/4) = sqrt(2)/2, sin(-pi/4) = -sqrt(2)/2.
  const S c = S(std::numbers::sqrt2 / 2);
  m.hand_in_link7.rotation << c, c, S(0), -c, c, S(0), S(0), S(0), S(1);
  m.hand_in_link7.translation = m.flange_in_link7.translation;
  m.tcp_in_hand.rotation = Mat3<S>::Identity();
  m.tcp_in_hand.translation = Vec3<S>(S(0), S(0), S(panda::kTcpOffset));
  m.gravity = Vec3<S>(S(0), S(0), S(-9.81));
  m.tcp_speed_max = S(1.7);
  m.tcp_acceleration_max = S(13);
  m.tcp_jerk_max = S(6500);
  m.tcp_angular_speed_max = S(2.5);
  m.tcp_angular_acceleration_max = S(25);
  m.tcp_angular_jerk_max = S(12500);
  for (int k = 0; k < kLinkSpheres; ++k) {
    const auto& r = panda::kSpheres[k];
    auto& s = m.link_spheres[static_cast<std::size_t>(k)];
    s.link = r.link;
    s.center = Vec3<S>(S(r.x), S(r.y), S(r.z));
    s.radius = S(r.r);
  }
  update_derived(m);
  return m;
}

}  // namespace retro::model
