// Ceres on a colinear project of tables (as `colinear generate aerial`
// writes it), for bench/block.sh: the same least-squares problem as
// `colinear adjust` — the collinearity equations of every photo point
// (omega-phi-kappa, photo -> object rotation, weights 1/sigma), weighted
// control as priors, fixed control held constant, tie and check points
// intersected from the approximate orientations as colinear does, object
// coordinates reduced to the same local origin. Automatic derivatives,
// Ceres' default stopping rules.
// Usage: ceres_block DIR/STEM [SPARSE_SCHUR|DENSE_SCHUR|ITERATIVE_SCHUR] [threads] [covariance]
// STEM.photos.csv, STEM.points.csv, STEM.observations.csv; c, x0, y0 and
// photo_sigma are read from STEM.toml (one camera, held fixed).
#include <ceres/ceres.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include "ceres_common.h"

struct Collinearity {
  Collinearity(double x, double y, double c, double x0, double y0, double w) : x(x), y(y), c(c), x0(x0), y0(y0), w(w) {}
  template <typename T>
  bool operator()(const T* photo, const T* X, T* r) const {
    T R[9];
    opk_matrix(photo + 3, R);
    T d[3] = {X[0] - photo[0], X[1] - photo[1], X[2] - photo[2]};
    T nx = R[0] * d[0] + R[3] * d[1] + R[6] * d[2];
    T ny = R[1] * d[0] + R[4] * d[1] + R[7] * d[2];
    T dd = R[2] * d[0] + R[5] * d[1] + R[8] * d[2];
    r[0] = (T(x0) - T(c) * nx / dd - T(x)) * T(w);
    r[1] = (T(y0) - T(c) * ny / dd - T(y)) * T(w);
    return true;
  }
  double x, y, c, x0, y0, w;
};

int main(int argc, char** argv) {
  if (argc < 2) { std::cerr << "usage: ceres_block DIR/STEM [solver] [threads] [covariance]\n"; return 2; }
  std::string stem = argv[1];
  std::string solver = argc > 2 ? argv[2] : "SPARSE_SCHUR";
  int threads = argc > 3 ? std::stoi(argv[3]) : 2;
  bool covariance = argc > 4 && std::string(argv[4]) == "covariance";
  auto t_read = std::chrono::steady_clock::now();
  double c = toml_number(stem + ".toml", "c", 0), x0 = toml_number(stem + ".toml", "x0", 0),
         y0 = toml_number(stem + ".toml", "y0", 0), sigma = toml_number(stem + ".toml", "photo_sigma", 1);
  Row hp, hq, ho;
  auto photos = read_csv(stem + ".photos.csv", hp);
  auto points = read_csv(stem + ".points.csv", hq);
  auto obs = read_csv(stem + ".observations.csv", ho);
  int pid = col(hp, "id"), pX = col(hp, "X0"), qid = col(hq, "id"), qX = col(hq, "X"), qrole = col(hq, "role"), qs = col(hq, "sX");
  int op = col(ho, "photo"), oq = col(ho, "point"), ox = col(ho, "x"), oy = col(ho, "y"), os = col(ho, "sigma");
  // The local origin: the rounded centroid of the measured control and check points (as colinear).
  std::unordered_map<std::string, int> photo_of, point_of;
  std::vector<double> P(6 * photos.size()), X(3 * points.size());
  std::vector<int> role(points.size());  // 0 control, 1 check, 2 tie
  std::vector<bool> weighted(points.size()), has_xyz(points.size());
  std::vector<double> S(3 * points.size());
  for (size_t i = 0; i < photos.size(); ++i) {
    photo_of[photos[i][pid]] = (int)i;
    for (int k = 0; k < 6; ++k) P[6 * i + k] = std::stod(photos[i][pX + k]);
  }
  double o[3] = {0, 0, 0};
  int known = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    point_of[points[i][qid]] = (int)i;
    const std::string r = qrole >= 0 ? points[i][qrole] : "";
    role[i] = r == "check" ? 1 : r == "tie" ? 2 : 0;
    has_xyz[i] = !points[i][qX].empty();
    if (has_xyz[i]) for (int k = 0; k < 3; ++k) X[3 * i + k] = std::stod(points[i][qX + k]);
    weighted[i] = qs >= 0 && !points[i][qs].empty();
    if (weighted[i]) for (int k = 0; k < 3; ++k) S[3 * i + k] = std::stod(points[i][qs + k]);
    if (role[i] != 2 && has_xyz[i]) { for (int k = 0; k < 3; ++k) o[k] += X[3 * i + k]; ++known; }
  }
  for (int k = 0; k < 3; ++k) o[k] = known ? std::round(o[k] / known) : 0.0;
  for (size_t i = 0; i < photos.size(); ++i) for (int k = 0; k < 3; ++k) P[6 * i + k] -= o[k];
  std::vector<double> Xknown = X;
  for (size_t i = 0; i < points.size(); ++i) for (int k = 0; k < 3; ++k) { X[3 * i + k] -= o[k]; Xknown[3 * i + k] -= o[k]; }
  std::vector<int> oph(obs.size()), opt(obs.size());
  std::vector<double> oxy(2 * obs.size()), ow(obs.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    oph[i] = photo_of.at(obs[i][op]);
    opt[i] = point_of.at(obs[i][oq]);
    oxy[2 * i] = std::stod(obs[i][ox]);
    oxy[2 * i + 1] = std::stod(obs[i][oy]);
    ow[i] = 1.0 / (os >= 0 && !obs[i][os].empty() ? std::stod(obs[i][os]) : sigma);
  }
  // Tie and check points start from the least-squares point nearest their rays.
  std::vector<double> A(9 * points.size(), 0.0), b(3 * points.size(), 0.0);
  for (size_t i = 0; i < obs.size(); ++i) {
    int q = opt[i];
    if (role[q] == 0) continue;
    double R[9];
    opk_matrix(&P[6 * oph[i] + 3], R);
    double v[3] = {oxy[2 * i] - x0, oxy[2 * i + 1] - y0, -c}, d[3];
    for (int r = 0; r < 3; ++r) d[r] = R[3 * r] * v[0] + R[3 * r + 1] * v[1] + R[3 * r + 2] * v[2];
    add_ray(&A[9 * q], &b[3 * q], &P[6 * oph[i]], d);
  }
  for (size_t q = 0; q < points.size(); ++q)
    if (role[q] != 0) solve3(&A[9 * q], &b[3 * q], &X[3 * q]);
  double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_read).count();

  ceres::Problem problem;
  int n = 0, u = 6 * (int)photos.size();
  for (size_t i = 0; i < obs.size(); ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<Collinearity, 2, 6, 3>(
        new Collinearity(oxy[2 * i], oxy[2 * i + 1], c, x0, y0, ow[i]));
    problem.AddResidualBlock(cost, nullptr, &P[6 * oph[i]], &X[3 * opt[i]]);
    n += 2;
  }
  for (size_t q = 0; q < points.size(); ++q) {
    if (!problem.HasParameterBlock(&X[3 * q])) continue;
    if (role[q] == 0 && !weighted[q]) { problem.SetParameterBlockConstant(&X[3 * q]); continue; }
    u += 3;
    if (role[q] == 0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Prior, 3, 3>(new Prior(&Xknown[3 * q], &S[3 * q])), nullptr, &X[3 * q]);
      n += 3;
    }
  }
  ceres::Solver::Summary sum = solve_and_print(problem, solver, threads, n, u, read_s);
  if (covariance) {
    ceres::Covariance::Options co;
    co.num_threads = threads;
    co.algorithm_type = ceres::SPARSE_QR;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks;
    for (size_t i = 0; i < photos.size(); ++i) blocks.emplace_back(&P[6 * i], &P[6 * i]);
    for (size_t q = 0; q < points.size(); ++q)
      if (problem.HasParameterBlock(&X[3 * q]) && !problem.IsParameterBlockConstant(&X[3 * q])) blocks.emplace_back(&X[3 * q], &X[3 * q]);
    auto t1 = std::chrono::steady_clock::now();
    bool ok = cov.Compute(blocks, &problem);
    double cw = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    double c0[36];
    if (ok) cov.GetCovarianceBlock(&P[0], &P[0], c0);
    double s2 = 2 * sum.final_cost / (n - u);
    std::printf("covariance %s\ncovariance wall %.4f\nphoto 0 sX0 %.6f\n", ok ? "ok" : "failed", cw, ok ? std::sqrt(c0[0] * s2) : 0.0);
  }
  return 0;
}
