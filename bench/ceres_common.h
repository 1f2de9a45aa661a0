// What the Ceres drivers of bench/ share: reading colinear's CSV tables
// and its TOML's numbers, the omega-phi-kappa matrix, and the point
// nearest a set of rays (tie points' starting values, as colinear takes
// them).
#pragma once
#include <ceres/ceres.h>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using Row = std::vector<std::string>;

// The rows of a CSV file without quotes; `#` lines skipped, the first
// other line the header.
static std::vector<Row> read_csv(const std::string& path, Row& header) {
  std::ifstream in(path);
  std::vector<Row> rows;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    Row r;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) r.push_back(f);
    if (!line.empty() && line.back() == ',') r.push_back("");
    if (first) { header = r; first = false; } else rows.push_back(r);
  }
  return rows;
}

static int col(const Row& h, const std::string& name) {
  for (size_t i = 0; i < h.size(); ++i) if (h[i] == name) return (int)i;
  return -1;
}

// The first `key = number` of a TOML file (no tables told apart).
static double toml_number(const std::string& path, const std::string& key, double fallback) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    auto p = line.find('=');
    if (p == std::string::npos) continue;
    std::string k = line.substr(0, p);
    k.erase(k.find_last_not_of(" \t") + 1);
    if (k == key) return std::stod(line.substr(p + 1));
  }
  return fallback;
}

// R = Rx(omega) Ry(phi) Rz(kappa), photo -> object (docs/conventions.md), row-major.
template <typename T>
static void opk_matrix(const T* a, T R[9]) {
  T so = sin(a[0]), co = cos(a[0]), sp = sin(a[1]), cp = cos(a[1]), sk = sin(a[2]), ck = cos(a[2]);
  R[0] = cp * ck;                 R[1] = -cp * sk;                R[2] = sp;
  R[3] = co * sk + so * sp * ck;  R[4] = co * ck - so * sp * sk;  R[5] = -so * cp;
  R[6] = so * sk - co * sp * ck;  R[7] = so * ck + co * sp * sk;  R[8] = co * cp;
}

// Adds the ray from `centre` along `d` (any length) to the normal
// equations A X = b of the point nearest all rays (A 3x3 row-major).
static void add_ray(double A[9], double b[3], const double centre[3], const double d_in[3]) {
  double n = std::sqrt(d_in[0] * d_in[0] + d_in[1] * d_in[1] + d_in[2] * d_in[2]);
  double d[3] = {d_in[0] / n, d_in[1] / n, d_in[2] / n};
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s) {
      double m = (r == s ? 1.0 : 0.0) - d[r] * d[s];
      A[3 * r + s] += m;
      b[r] += m * centre[s];
    }
}

// X = A⁻¹ b (Cramer).
static void solve3(const double a[9], const double b[3], double X[3]) {
  double det = a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6]);
  double inv[9] = {a[4] * a[8] - a[5] * a[7], a[2] * a[7] - a[1] * a[8], a[1] * a[5] - a[2] * a[4],
                   a[5] * a[6] - a[3] * a[8], a[0] * a[8] - a[2] * a[6], a[2] * a[3] - a[0] * a[5],
                   a[3] * a[7] - a[4] * a[6], a[1] * a[6] - a[0] * a[7], a[0] * a[4] - a[1] * a[3]};
  for (int r = 0; r < 3; ++r) X[r] = (inv[3 * r] * b[0] + inv[3 * r + 1] * b[1] + inv[3 * r + 2] * b[2]) / det;
}

// A 3-vector prior: residuals (X - x) / s per axis.
struct Prior {
  Prior(const double* v, const double* s) { for (int k = 0; k < 3; ++k) { x[k] = v[k]; w[k] = 1.0 / s[k]; } }
  template <typename T>
  bool operator()(const T* X, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (X[k] - T(x[k])) * T(w[k]);
    return true;
  }
  double x[3], w[3];
};

// Solves with Ceres' `solver` (SPARSE_SCHUR, DENSE_SCHUR or
// ITERATIVE_SCHUR with SCHUR_JACOBI) on `threads`, at most 100 iterations,
// and prints what the bench scripts read: n observations, u unknowns,
// iterations, initial and final vᵀPv, σ0, the read and solve times.
static ceres::Solver::Summary solve_and_print(ceres::Problem& problem, const std::string& solver, int threads, int n,
                                              int u, double read_s) {
  ceres::Solver::Options opt;
  opt.linear_solver_type = solver == "DENSE_SCHUR"       ? ceres::DENSE_SCHUR
                           : solver == "ITERATIVE_SCHUR" ? ceres::ITERATIVE_SCHUR
                                                         : ceres::SPARSE_SCHUR;
  if (solver == "ITERATIVE_SCHUR") opt.preconditioner_type = ceres::SCHUR_JACOBI;
  opt.num_threads = threads;
  opt.max_num_iterations = 100;
  ceres::Solver::Summary sum;
  auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(opt, &problem, &sum);
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int r = n - u;
  std::printf(
      "solver %s threads %d\nobservations %d unknowns %d redundancy %d\niterations %d\ninitial vtpv %.9e\nfinal vtpv "
      "%.9e\nsigma0 %.6f\nread %.4f\nwall %.4f\ntermination %s\n",
      solver.c_str(), threads, n, u, r, (int)sum.iterations.size() - 1, 2 * sum.initial_cost, 2 * sum.final_cost,
      std::sqrt(2 * sum.final_cost / r), read_s, wall, ceres::TerminationTypeToString(sum.termination_type));
  return sum;
}
