// One refinement step's Ceres solve and one evaluation of the alignment cost, for 16 / 128 /
// 512 point-to-plane pairs (alignment_cost_*.txt). From the repository root:
//   g++ -O2 -std=c++17 -I core/include -I core/src/registration -I/usr/include/eigen3 \
//     docs/benchmarks/registration/inc-cpu-1224b/alignment_cost_bench.cc core/src/registration/alignment_cost.cc \
//     -lceres -lglog -o /tmp/alignment_cost_bench   (dd94cf3's alignment_cost.cc also needs -lpcl_sample_consensus)
#include <chrono>
#include <cstdio>
#include <random>
#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include "alignment_cost.h"
using namespace adpro::internal;
int main() {
  std::mt19937 rng(1); std::normal_distribution<double> g(0,1);
  for (int n : {16, 128, 512}) {
    std::vector<AlignmentPair> pairs(n);
    for (auto& p : pairs) { p.source = Eigen::Vector3d(g(rng),g(rng),g(rng))*0.05; p.target = p.source + Eigen::Vector3d(g(rng),g(rng),g(rng))*0.002; p.plane = true; p.normal = Eigen::Vector3d(g(rng),g(rng),g(rng)).normalized(); p.sqrt_weight = 1; }
    int reps = 2000; int iters = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) {
      double q[4] = {0.01, 0.0, 0.0, 1.0}; double t[3] = {0.001, 0, 0};
      ceres::Problem problem;
      problem.AddParameterBlock(q, 4, new ceres::EigenQuaternionManifold);
      problem.AddParameterBlock(t, 3);
      problem.AddResidualBlock(new AlignmentCost(pairs), nullptr, q, t);
      ceres::Solver::Options o; o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY; o.max_num_iterations = 5; o.num_threads = 1; o.logging_type = ceres::SILENT;
      ceres::Solver::Summary s; ceres::Solve(o, &problem, &s); iters += s.iterations.size();
    }
    double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / reps;
    // evaluate cost alone
    AlignmentCost cost(pairs); std::vector<double> res(n*3), jq(n*3*4), jt(n*3*3); double q[4] = {0.01,0,0,1}, t[3]={0.001,0,0};
    const double* params[2] = {q, t}; double* jac[2] = {jq.data(), jt.data()};
    t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) cost.Evaluate(params, res.data(), jac);
    double ev = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / reps;
    std::printf("n %d: solve %.1f us (%.1f iterations), one Evaluate with jacobians %.2f us\n", n, us, iters / double(reps), ev);
  }
}
