// Ceres on a BAL file, for bench/bal.sh: the reprojection error of Ceres'
// own bundle_adjuster example (angle-axis, t, f, k1, k2; looking down -z),
// automatic derivatives, Ceres' default stopping rules, 100 iterations.
// Usage: ceres_bal FILE [SPARSE_SCHUR|DENSE_SCHUR|ITERATIVE_SCHUR] [threads]
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

struct Reprojection {
  Reprojection(double u, double v) : u(u), v(v) {}
  template <typename T>
  bool operator()(const T* const cam, const T* const X, T* r) const {
    T p[3];
    ceres::AngleAxisRotatePoint(cam, X, p);
    p[0] += cam[3]; p[1] += cam[4]; p[2] += cam[5];
    T xp = -p[0] / p[2], yp = -p[1] / p[2];
    T r2 = xp * xp + yp * yp;
    T d = T(1.0) + r2 * (cam[7] + cam[8] * r2);
    r[0] = cam[6] * d * xp - T(u);
    r[1] = cam[6] * d * yp - T(v);
    return true;
  }
  double u, v;
};

int main(int argc, char** argv) {
  if (argc < 2) { std::cerr << "usage: ceres_bal FILE [solver] [threads]\n"; return 2; }
  std::ifstream in(argv[1]);
  int nc, np, no;
  if (!(in >> nc >> np >> no)) { std::cerr << "bad header\n"; return 2; }
  std::vector<int> ci(no), pi(no);
  std::vector<double> uv(2 * no), cams(9 * nc), pts(3 * np);
  for (int i = 0; i < no; ++i) in >> ci[i] >> pi[i] >> uv[2 * i] >> uv[2 * i + 1];
  for (auto& c : cams) in >> c;
  for (auto& p : pts) in >> p;
  ceres::Problem problem;
  for (int i = 0; i < no; ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<Reprojection, 2, 9, 3>(new Reprojection(uv[2 * i], uv[2 * i + 1]));
    problem.AddResidualBlock(cost, nullptr, &cams[9 * ci[i]], &pts[3 * pi[i]]);
  }
  ceres::Solver::Options o;
  std::string s = argc > 2 ? argv[2] : "SPARSE_SCHUR";
  o.linear_solver_type = s == "DENSE_SCHUR" ? ceres::DENSE_SCHUR : s == "ITERATIVE_SCHUR" ? ceres::ITERATIVE_SCHUR : ceres::SPARSE_SCHUR;
  if (s == "ITERATIVE_SCHUR") o.preconditioner_type = ceres::SCHUR_JACOBI;
  o.num_threads = argc > 3 ? std::stoi(argv[3]) : 2;
  o.max_num_iterations = 100;
  o.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary sum;
  auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(o, &problem, &sum);
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("solver %s threads %d\niterations %d\ninitial cost %.9e\nfinal cost %.9e\nwall %.4f\ntermination %s\n", s.c_str(), o.num_threads,
              (int)sum.iterations.size() - 1, sum.initial_cost, sum.final_cost, wall, ceres::TerminationTypeToString(sum.termination_type));
  return 0;
}
