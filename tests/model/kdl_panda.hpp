#pragma once
// The Panda as an Orocos KDL chain, built from the SAME public parameter table (retro::model::panda::*) but
// with KDL's own conventions and algorithms: the independent reference of the model tests and benchmarks.
//
// KDL segments are "joint at the root, then f_tip"; modified DH puts RotX(alpha) TransX(a) BEFORE the
// joint rotation. So each link is two segments: a fixed one with Frame::DH_Craig1989(a, alpha, d, 0)
// (TransZ(d) commutes with RotZ(q)), then the revolute RotZ segment with f_tip = identity, whose tip frame
// is therefore the link's DH frame. KDL's RigidBodyInertia(m, oc, Ic) takes "the vector from the reference
// point to the cog and the rotational inertia in the cog" (/usr/include/kdl/rigidbodyinertia.hpp), in the
// segment's tip frame: exactly the Gaz et al. form (CoM in the link frame, inertia about the CoM). The
// flange, the hand (with its inertia in the hand frame) and the payload (in the TCP frame) are three more
// fixed segments, so KDL never sees our composite link-7 body.
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <kdl/rotationalinertia.hpp>
#include <kdl/segment.hpp>

#include <numbers>

#include "retro/model/panda.hpp"

namespace retro::test {

inline KDL::RigidBodyInertia kdl_inertia(const double* row) {
  // row: mass, CoM xyz, Ixx Iyy Izz Ixy Ixz Iyz
  return KDL::RigidBodyInertia(row[0], KDL::Vector(row[1], row[2], row[3]),
                               KDL::RotationalInertia(row[4], row[5], row[6], row[7], row[8], row[9]));
}

// payload: mass (kg) and CoM (m, TCP frame), inertia about the CoM (TCP axes) Ixx Iyy Izz Ixy Ixz Iyz.
struct KdlPayload {
  double mass = 0.1;
  double com[3] = {0, 0, 0};
  double inertia[6] = {0, 0, 0, 0, 0, 0};
};

inline KDL::Chain make_kdl_panda(const KdlPayload& payload = KdlPayload{}) {
  namespace p = retro::model::panda;
  KDL::Chain chain;
  for (int i = 0; i < retro::model::kJoints; ++i) {
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None),
                                  KDL::Frame::DH_Craig1989(p::kDh[i][0], p::kDh[i][2], p::kDh[i][1], 0.0)));
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame::Identity(), kdl_inertia(p::kInertial[i])));
  }
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), KDL::Frame(KDL::Vector(0, 0, p::kFlangeD))));
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), KDL::Frame(KDL::Rotation::RotZ(p::kHandYaw)),
                                kdl_inertia(p::kHand)));
  const double prow[10] = {payload.mass,       payload.com[0],     payload.com[1],     payload.com[2],
                           payload.inertia[0], payload.inertia[1], payload.inertia[2], payload.inertia[3],
                           payload.inertia[4], payload.inertia[5]};
  chain.addSegment(
      KDL::Segment(KDL::Joint(KDL::Joint::None), KDL::Frame(KDL::Vector(0, 0, p::kTcpOffset)), kdl_inertia(prow)));
  return chain;
}

// KDL segment count up to and including the tip of our frame k (0 base, 1..7 links, 8 hand, 9 TCP).
inline int kdl_segment_count_for_frame(int frame) {
  if (frame <= 0) return 0;
  if (frame <= retro::model::kJoints) return 2 * frame;
  return 2 * retro::model::kJoints + (frame == retro::model::kHandFrame ? 2 : 3);
}

template <int N>
inline KDL::JntArray to_kdl(const Eigen::Matrix<double, N, 1>& v) {
  KDL::JntArray a(N);
  for (int i = 0; i < N; ++i) a(static_cast<unsigned int>(i)) = v(i);
  return a;
}

}  // namespace retro::test
