// Pinocchio's C++ API timed exactly like crates/bumper-dynamics/examples/dyn_timing.rs (median of
// 7 batches of N calls, the same state), printing {"pinocchio": version, "median_ns": {...}}.
// Built and run by tools/bench/cpp_side_by_side.sh against the `pin` wheel's headers/libraries.
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/utils/version.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

using namespace pinocchio;

template <class F> double median_ns(int n, F f) {
  volatile double sink = 0;
  for (int i = 0; i < n / 10 + 1; ++i) sink = sink + f();
  std::vector<double> runs;
  for (int r = 0; r < 7; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) sink = sink + f();
    auto t1 = std::chrono::steady_clock::now();
    runs.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / n);
  }
  std::sort(runs.begin(), runs.end());
  return runs[3];
}

int main(int argc, char** argv) {
  const std::string urdf = argv[1];
  const int n = argc > 2 ? std::stoi(argv[2]) : 20000;
  Model model;
  pinocchio::urdf::buildModel(urdf, JointModelFreeFlyer(), model);
  Data data(model);
  const int nv = model.nv;
  // The state of dyn_timing.rs: q = integrate(neutral, dq) with dq_k = ((37k mod 11) - 5) * 0.1 in
  // bumper's velocity order. Pinocchio's joint order is the same depth-first order (the golden
  // tests rely on it), so the same formulas give the same state.
  Eigen::VectorXd dq(nv), v(nv), a(nv);
  for (int k = 0; k < nv; ++k) {
    dq[k] = ((k * 37 % 11) - 5.0) * 0.1;
    v[k] = ((k * 13 % 7) - 3.0) * 0.2;
    a[k] = ((k * 5 % 9) - 4.0) * 0.3;
  }
  Eigen::VectorXd q = integrate(model, neutral(model), dq);
  const char* frames[5] = {"LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT", "j2s6s200_link_4"};
  std::vector<FrameIndex> fids;
  for (auto f : frames) fids.push_back(model.getFrameId(f));
  std::vector<Data::Matrix6x> jac(5, Data::Matrix6x::Zero(6, nv));
  std::vector<std::pair<std::string, double>> out;
  out.push_back({"crba", median_ns(n, [&] { crba(model, data, q, Convention::WORLD); return data.M(0, 0); })});
  out.push_back({"rnea", median_ns(n, [&] { return rnea(model, data, q, v, a)[0]; })});
  out.push_back({"nonlinear_effects", median_ns(n, [&] { return nonLinearEffects(model, data, q, v)[0]; })});
  out.push_back({"gravity", median_ns(n, [&] { return computeGeneralizedGravity(model, data, q)[0]; })});
  out.push_back({"coriolis_matrix", median_ns(n, [&] { return computeCoriolisMatrix(model, data, q, v)(0, 0); })});
  out.push_back({"jacobians", median_ns(n, [&] {
    computeJointJacobians(model, data, q);
    updateFramePlacements(model, data);
    for (int i = 0; i < 5; ++i) {
      jac[i].setZero();
      getFrameJacobian(model, data, fids[i], LOCAL_WORLD_ALIGNED, jac[i]);
    }
    return jac[4](0, 0);
  })});
  out.push_back({"joint_jacobians_only", median_ns(n, [&] { return computeJointJacobians(model, data, q)(0, 0); })});
  std::printf("{\"pinocchio\": \"%s\", \"median_ns\": {", printVersion().c_str());
  for (size_t i = 0; i < out.size(); ++i) std::printf("%s\"%s\": %.1f", i ? ", " : "", out[i].first.c_str(), out[i].second);
  std::printf("}}\n");
  return 0;
}
