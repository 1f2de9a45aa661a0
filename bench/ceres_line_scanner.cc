// Ceres on a colinear line scanner project (as `colinear generate
// line-scanner` writes it), for bench/line_scanner.sh: the same
// least-squares problem as `colinear adjust` (docs/line-scanner.md) —
// each line observation (x, y = its CCD line's y) through the pose
// interpolated at its time (centre: Lagrange through the four fixes
// around it; attitude: SLERP between the two that hold it), GNSS priors
// on the fixes' centres, IMU priors on their attitudes (the rotation
// vector Log(R Rimuᵀ), weighted by the angles' sigmas turned onto the
// object axes), weighted control as priors, fixed control held constant,
// tie and check points started from the point nearest their rays.
// Each fix is a centre block and a unit-quaternion block
// (QuaternionManifold). Automatic derivatives, Ceres' default stopping
// rules.
// Usage: ceres_line_scanner DIR/STEM [SPARSE_SCHUR|DENSE_SCHUR|ITERATIVE_SCHUR] [threads]
// Reads STEM.toml (c, photo_sigma, the lines' y, the strips' trajectory
// files), the trajectories, STEM.points.csv and STEM.observations.csv.
// The bench's projects have their fixes at the trajectory records
// (fix_spacing = the records' spacing), which it checks: a fix starts at
// its record, and the record is its prior.
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "ceres_common.h"

static const double kPi = 3.14159265358979323846;

// The quoted value of `key = "..."` on a TOML line, or "".
static std::string quoted(const std::string& line, const std::string& key) {
  auto p = line.find(key + " = \"");
  if (p == std::string::npos) return "";
  p += key.size() + 4;
  return line.substr(p, line.find('"', p) - p);
}

// The number after `key = ` on a TOML line (inline tables too).
static double number_after(const std::string& line, const std::string& key) {
  auto p = line.find(" " + key + " = ");
  if (p == std::string::npos) return NAN;
  return std::stod(line.substr(p + key.size() + 4));
}

struct Strip {
  std::string id, trajectory;
  double spacing = 0;
  std::vector<double> time;
  std::vector<double> centre;   // 3 per fix
  std::vector<double> quat;     // 4 per fix (w, x, y, z), object <- sensor
  std::vector<double> imu;      // 4 per fix: the record's attitude
  std::vector<double> gnss_s;   // 3 per fix
  std::vector<double> imu_w;    // 9 per fix: the IMU residual's weight (row-major)
};

// The pose at t: the Lagrange window's start and weights, the SLERP
// interval a and its tau.
struct Interp {
  int start, a;
  double w[4], tau;
};

static Interp interpolation(const Strip& s, double t) {
  int n = (int)s.time.size();
  int i = (int)(std::upper_bound(s.time.begin(), s.time.end(), t) - s.time.begin());
  Interp r;
  r.a = std::min(std::max(i - 1, 0), n - 2);
  r.start = std::min(std::max(r.a - 1, 0), n - 4);
  for (int k = 0; k < 4; ++k) {
    double l = 1.0;
    for (int j = 0; j < 4; ++j)
      if (j != k) l *= (t - s.time[r.start + j]) / (s.time[r.start + k] - s.time[r.start + j]);
    r.w[k] = l;
  }
  r.tau = (t - s.time[r.a]) / (s.time[r.a + 1] - s.time[r.a]);
  return r;
}

// q(t) = Exp(tau Log(qb qa⁻¹)) qa.
template <typename T>
static void slerp(const T* qa, const T* qb, double tau, T* q) {
  T qa_inv[4] = {qa[0], -qa[1], -qa[2], -qa[3]}, rel[4], w[3], step[4];
  ceres::QuaternionProduct(qb, qa_inv, rel);
  ceres::QuaternionToAngleAxis(rel, w);
  for (auto& e : w) e *= T(tau);
  ceres::AngleAxisToQuaternion(w, step);
  ceres::QuaternionProduct(step, qa, q);
}

struct LineObservation {
  LineObservation(const Interp& i, double x, double y, double c, double w) : in(i), x(x), y(y), c(c), w(w) {}
  template <typename T>
  bool operator()(const T* c0, const T* c1, const T* c2, const T* c3, const T* qa, const T* qb, const T* X,
                  T* r) const {
    const T* cs[4] = {c0, c1, c2, c3};
    T d[3];
    for (int k = 0; k < 3; ++k) {
      T centre = T(0);
      for (int j = 0; j < 4; ++j) centre += T(in.w[j]) * cs[j][k];
      d[k] = X[k] - centre;
    }
    T q[4], q_inv[4], p[3];
    slerp(qa, qb, in.tau, q);
    q_inv[0] = q[0]; q_inv[1] = -q[1]; q_inv[2] = -q[2]; q_inv[3] = -q[3];
    ceres::UnitQuaternionRotatePoint(q_inv, d, p);  // p = Rᵀ (X - X0(t))
    r[0] = (-T(c) * p[0] / p[2] - T(x)) * T(w);
    r[1] = (-T(c) * p[1] / p[2] - T(y)) * T(w);
    return true;
  }
  Interp in;
  double x, y, c, w;
};

// IMU prior: W Log(R(q) Rimuᵀ).
struct AttitudePrior {
  AttitudePrior(const double* q_imu, const double* w) {
    for (int k = 0; k < 4; ++k) q[k] = q_imu[k];
    for (int k = 0; k < 9; ++k) W[k] = w[k];
  }
  template <typename T>
  bool operator()(const T* qf, T* r) const {
    T qi[4] = {T(q[0]), T(-q[1]), T(-q[2]), T(-q[3])}, rel[4], d[3];
    ceres::QuaternionProduct(qf, qi, rel);
    ceres::QuaternionToAngleAxis(rel, d);
    for (int i = 0; i < 3; ++i) r[i] = T(W[3 * i]) * d[0] + T(W[3 * i + 1]) * d[1] + T(W[3 * i + 2]) * d[2];
    return true;
  }
  double q[4], W[9];
};

// W with Wᵀ W = Σ⁻¹, Σ = M diag(σ²) Mᵀ, M's columns the axes omega, phi
// and kappa turn about (e_x, Rx e_y, Rx Ry e_z): W = L⁻¹, Σ = L Lᵀ.
static void imu_weight(const double* a, const double* s, double* W) {
  double so = std::sin(a[0]), co = std::cos(a[0]), sp = std::sin(a[1]), cp = std::cos(a[1]);
  double M[9] = {1, 0, sp, 0, co, -so * cp, 0, so, co * cp};
  double S[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      S[3 * i + j] = 0;
      for (int k = 0; k < 3; ++k) S[3 * i + j] += M[3 * i + k] * s[k] * s[k] * M[3 * j + k];
    }
  double L[9] = {0};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j <= i; ++j) {
      double v = S[3 * i + j];
      for (int k = 0; k < j; ++k) v -= L[3 * i + k] * L[3 * j + k];
      L[3 * i + j] = i == j ? std::sqrt(v) : v / L[3 * j + j];
    }
  // Lower-triangular inverse.
  for (int k = 0; k < 9; ++k) W[k] = 0;
  for (int i = 0; i < 3; ++i) {
    W[3 * i + i] = 1.0 / L[3 * i + i];
    for (int j = 0; j < i; ++j) {
      double v = 0;
      for (int k = j; k < i; ++k) v -= L[3 * i + k] * W[3 * k + j];
      W[3 * i + j] = v / L[3 * i + i];
    }
  }
}

int main(int argc, char** argv) {
  if (argc < 2) { std::cerr << "usage: ceres_line_scanner DIR/STEM [solver] [threads]\n"; return 2; }
  std::string stem = argv[1];
  std::string dir = stem.substr(0, stem.find_last_of('/') + 1);
  std::string solver = argc > 2 ? argv[2] : "SPARSE_SCHUR";
  int threads = argc > 3 ? std::stoi(argv[3]) : 2;
  auto t_read = std::chrono::steady_clock::now();
  const std::string toml = stem + ".toml";
  double c = toml_number(toml, "c", 0), sigma = toml_number(toml, "photo_sigma", 1);
  std::map<std::string, double> line_y;
  std::vector<Strip> strips;
  bool degrees = false;
  {
    std::ifstream in(toml);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("angle_unit", 0) == 0) degrees = quoted(line, "angle_unit") == "deg";
      if (line.rfind("rotation", 0) == 0 && quoted(line, "rotation") != "opk") {
        std::cerr << "the bench reads opk trajectories only\n";
        return 2;
      }
      std::string name = quoted(line, "name");
      if (!name.empty()) line_y[name] = number_after(line, "y");
      if (line == "[[strip]]") strips.emplace_back();
      if (strips.empty()) continue;
      if (line.rfind("id", 0) == 0) strips.back().id = quoted(line, "id");
      if (line.rfind("trajectory", 0) == 0) strips.back().trajectory = quoted(line, "trajectory");
      if (line.rfind("fix_spacing", 0) == 0) strips.back().spacing = std::stod(line.substr(line.find('=') + 1));
    }
  }
  const double unit = degrees ? kPi / 180.0 : 1.0;
  std::unordered_map<std::string, int> strip_of;
  for (size_t si = 0; si < strips.size(); ++si) {
    Strip& s = strips[si];
    strip_of[s.id] = (int)si;
    Row h;
    auto rows = read_csv(dir + s.trajectory, h);
    int ct = col(h, "time"), cx = col(h, "X0"), ca = col(h, "omega"), cs = col(h, "sX0"), csa = col(h, "somega");
    if (ct < 0 || cx < 0 || ca < 0 || cs < 0 || csa < 0) {
      std::cerr << s.trajectory << ": the bench needs time, X0.., omega.., sX0.. and somega.. columns\n";
      return 2;
    }
    for (auto& r : rows) {
      s.time.push_back(std::stod(r[ct]));
      double a[3], sa[3], R[9], q[4], W[9];
      for (int k = 0; k < 3; ++k) {
        s.centre.push_back(std::stod(r[cx + k]));
        s.gnss_s.push_back(std::stod(r[cs + k]));
        a[k] = std::stod(r[ca + k]) * unit;
        sa[k] = std::stod(r[csa + k]) * unit;
      }
      opk_matrix(a, R);
      ceres::RotationMatrixToQuaternion(ceres::RowMajorAdapter3x3<const double>(R), q);
      imu_weight(a, sa, W);
      for (int k = 0; k < 4; ++k) { s.quat.push_back(q[k]); s.imu.push_back(q[k]); }
      for (int k = 0; k < 9; ++k) s.imu_w.push_back(W[k]);
    }
    size_t n = s.time.size();
    double span = s.time.back() - s.time.front();
    if (n < 4 || std::abs(span / (n - 1) - s.spacing) > 1e-9 * (1 + s.spacing)) {
      std::cerr << "strip " << s.id << ": the bench needs 4 records or more, one per fix (fix_spacing = the records' spacing)\n";
      return 2;
    }
  }

  Row hq, ho;
  auto points = read_csv(stem + ".points.csv", hq);
  auto obs = read_csv(stem + ".observations.csv", ho);
  int qid = col(hq, "id"), qX = col(hq, "X"), qrole = col(hq, "role"), qs = col(hq, "sX");
  int os_ = col(ho, "strip"), ol = col(ho, "line"), oq = col(ho, "point"), ot = col(ho, "time"), ox = col(ho, "x"),
      osg = col(ho, "sigma");
  if (ot < 0) { std::cerr << "the bench reads observations with times\n"; return 2; }
  std::unordered_map<std::string, int> point_of;
  std::vector<double> X(3 * points.size()), Xknown(3 * points.size()), S(3 * points.size());
  std::vector<int> role(points.size());  // 0 control, 1 check, 2 tie
  std::vector<bool> weighted(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    point_of[points[i][qid]] = (int)i;
    const std::string r = points[i][qrole];
    role[i] = r == "check" ? 1 : r == "tie" ? 2 : 0;
    if (!points[i][qX].empty()) for (int k = 0; k < 3; ++k) X[3 * i + k] = Xknown[3 * i + k] = std::stod(points[i][qX + k]);
    weighted[i] = qs >= 0 && !points[i][qs].empty();
    if (weighted[i]) for (int k = 0; k < 3; ++k) S[3 * i + k] = std::stod(points[i][qs + k]);
  }
  struct Obs { int strip, point; Interp in; double x, y, w; };
  std::vector<Obs> o(obs.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    o[i].strip = strip_of.at(obs[i][os_]);
    o[i].point = point_of.at(obs[i][oq]);
    o[i].in = interpolation(strips[o[i].strip], std::stod(obs[i][ot]));
    o[i].x = std::stod(obs[i][ox]);
    o[i].y = line_y.at(obs[i][ol]);
    o[i].w = 1.0 / (osg >= 0 && !obs[i][osg].empty() ? std::stod(obs[i][osg]) : sigma);
  }
  // Tie and check points start from the point nearest their rays.
  std::vector<double> A(9 * points.size(), 0.0), b(3 * points.size(), 0.0);
  for (auto& e : o) {
    if (role[e.point] == 0) continue;
    const Strip& s = strips[e.strip];
    double centre[3] = {0, 0, 0}, q[4], v[3] = {e.x, e.y, -c}, d[3];
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 3; ++k) centre[k] += e.in.w[j] * s.centre[3 * (e.in.start + j) + k];
    slerp(&s.quat[4 * e.in.a], &s.quat[4 * (e.in.a + 1)], e.in.tau, q);
    ceres::UnitQuaternionRotatePoint(q, v, d);
    add_ray(&A[9 * e.point], &b[3 * e.point], centre, d);
  }
  for (size_t q = 0; q < points.size(); ++q)
    if (role[q] != 0) solve3(&A[9 * q], &b[3 * q], &X[3 * q]);
  double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_read).count();

  ceres::Problem problem;
  int n = 0, u = 0;
  for (auto& s : strips) {
    for (size_t k = 0; k < s.time.size(); ++k) {
      problem.AddParameterBlock(&s.centre[3 * k], 3);
      problem.AddParameterBlock(&s.quat[4 * k], 4, new ceres::QuaternionManifold());
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Prior, 3, 3>(new Prior(&s.centre[3 * k], &s.gnss_s[3 * k])),
                               nullptr, &s.centre[3 * k]);
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<AttitudePrior, 3, 4>(new AttitudePrior(&s.imu[4 * k], &s.imu_w[9 * k])), nullptr,
          &s.quat[4 * k]);
      n += 6;
      u += 6;
    }
  }
  for (auto& e : o) {
    Strip& s = strips[e.strip];
    auto* cost = new ceres::AutoDiffCostFunction<LineObservation, 2, 3, 3, 3, 3, 4, 4, 3>(
        new LineObservation(e.in, e.x, e.y, c, e.w));
    double* cs = &s.centre[3 * e.in.start];
    problem.AddResidualBlock(cost, nullptr, cs, cs + 3, cs + 6, cs + 9, &s.quat[4 * e.in.a], &s.quat[4 * (e.in.a + 1)],
                             &X[3 * e.point]);
    n += 2;
  }
  for (size_t q = 0; q < points.size(); ++q) {
    if (!problem.HasParameterBlock(&X[3 * q])) continue;
    if (role[q] == 0 && !weighted[q]) { problem.SetParameterBlockConstant(&X[3 * q]); continue; }
    u += 3;
    if (role[q] == 0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Prior, 3, 3>(new Prior(&Xknown[3 * q], &S[3 * q])), nullptr,
                               &X[3 * q]);
      n += 3;
    }
  }
  solve_and_print(problem, solver, threads, n, u, read_s);
  return 0;
}
