// Times Pinocchio's RNEA, CRBA, ABA, forward kinematics and frame Jacobian on
// a URDF, on this machine, for a same-machine comparison with
// `cargo bench --bench dynamics`. Not part of the build or the tests.
//
// The model comes from scripts/pinocchio_export.py (Pinocchio's own URDF
// parse, written as text), because Pinocchio's header-only URDF parser does
// not compile against the pip package's headers.
//
// Build and run everything: scripts/pinocchio_bench.sh
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <fstream>
#include <string>

template <class F> double median_ns(F f) {
  using clock = std::chrono::steady_clock;
  const int batch = 2000, batches = 200;
  std::vector<double> t;
  for (int b = 0; b < batches; ++b) {
    auto t0 = clock::now();
    for (int i = 0; i < batch; ++i) f();
    t.push_back(std::chrono::duration<double, std::nano>(clock::now() - t0).count() / batch);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

static pinocchio::JointModel joint_of(const std::string& k, const Eigen::Vector3d& axis) {
  using namespace pinocchio;
  if (k == "JointModelRX") return JointModelRX();
  if (k == "JointModelRY") return JointModelRY();
  if (k == "JointModelRZ") return JointModelRZ();
  if (k == "JointModelPX") return JointModelPX();
  if (k == "JointModelPY") return JointModelPY();
  if (k == "JointModelPZ") return JointModelPZ();
  if (k == "JointModelRevoluteUnaligned") return JointModelRevoluteUnaligned(axis);
  if (k == "JointModelPrismaticUnaligned") return JointModelPrismaticUnaligned(axis);
  std::fprintf(stderr, "unsupported joint %s\n", k.c_str());
  std::exit(2);
}

int main(int argc, char** argv) {
  if (argc < 2) { std::fprintf(stderr, "usage: %s EXPORTED_MODEL\n", argv[0]); return 2; }
  std::ifstream in(argv[1]);
  int n;
  in >> n;
  pinocchio::Model model;
  for (int j = 0; j < n; ++j) {
    std::string kind;
    int parent;
    Eigen::Matrix3d r, ic;
    Eigen::Vector3d t, c, axis;
    double mass;
    in >> kind >> parent;
    for (int k = 0; k < 9; ++k) in >> r(k / 3, k % 3);
    for (int k = 0; k < 3; ++k) in >> t[k];
    in >> mass;
    for (int k = 0; k < 3; ++k) in >> c[k];
    for (int k = 0; k < 9; ++k) in >> ic(k / 3, k % 3);
    for (int k = 0; k < 3; ++k) in >> axis[k];
    auto id = model.addJoint(parent, joint_of(kind, axis), pinocchio::SE3(r, t), "j" + std::to_string(j));
    model.appendBodyToJoint(id, pinocchio::Inertia(mass, c, ic));
  }
  int fparent;
  Eigen::Matrix3d fr;
  Eigen::Vector3d ft;
  in >> fparent;
  for (int k = 0; k < 9; ++k) in >> fr(k / 3, k % 3);
  for (int k = 0; k < 3; ++k) in >> ft[k];
  auto fid = model.addFrame(pinocchio::Frame("end", fparent, pinocchio::SE3(fr, ft), pinocchio::OP_FRAME));
  pinocchio::Data data(model);
  Eigen::VectorXd q(model.nq), v(model.nv), a(model.nv);
  for (int i = 0; i < model.nq; ++i) q[i] = 0.3 + 0.1 * i;
  for (int i = 0; i < model.nv; ++i) { v[i] = 0.5 - 0.1 * i; a[i] = -0.2 + 0.07 * i; }
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  J.setZero();
  volatile double sink = 0;
  double rnea = median_ns([&] { sink = pinocchio::rnea(model, data, q, v, a)[0]; });
  double crba = median_ns([&] { sink = pinocchio::crba(model, data, q)(0, 0); });
  double aba = median_ns([&] { sink = pinocchio::aba(model, data, q, v, a)[0]; });
  double fk = median_ns([&] { pinocchio::forwardKinematics(model, data, q); sink = data.oMi[model.njoints - 1].translation()[0]; });
  double jac = median_ns([&] { pinocchio::computeFrameJacobian(model, data, q, fid, pinocchio::LOCAL_WORLD_ALIGNED, J); sink = J(0, 0); });
  std::printf("nv=%d  rnea %.0f ns  crba %.0f ns  aba %.0f ns  fk %.0f ns  frame_jacobian %.0f ns\n", model.nv, rnea, crba, aba, fk, jac);
  return 0;
}
