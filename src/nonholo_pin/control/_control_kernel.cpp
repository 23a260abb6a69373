// The compiled control step of MotionForceController for constant structure (control/compiled_control.py
// loads it; hatch_build.py compiles it at install time, header-only against Pinocchio, Eigen and pybind11).
//
// Why compiled: MotionForceController.python_step spends most of its time in Python's small calls around
// its one RNEA (docs/performance.md); this is its arithmetic in one call, on a planar root (body-frame
// velocity) without a force objective, for two structures:
//   constant: nu = P v, v' = R nu', [tau; lambda] = K w, with the unicycle's heading or x-aligned chained
//     form (n = 3) and any free joints;
//   steered: one steering joint (the tricycle) or two held by a linkage (the Ackermann car), R_b, E and the
//     force split's square matrices as sums over the steering basis b(q, phi) = f_a(q) g_c(phi) (model/steering.py;
//     SteeringSnapshot: one product b @ stack refills them), the projection nu = (R^T W R)^-1 R^T W v, and the
//     car's chained form (n = 4) on phi, the steering joint's angle or the linked joints' bicycle angle.
// The reference and the free joints' target stay Python callables: their values at t come in as arguments.
//
// The adaptive law's step (control/adaptive.py, constant structure only): set_adaptive(E) and step_adaptive add,
// to the same arithmetic, integral action's terms on the virtual law (its states and gains come in as
// arguments) and the Slotine-Li regressor's two calls: w += Y_SL E dtheta, and the update's gradient
// g = E^T Y_SL^T s is appended to the output. set_update(gamma, leak, y0) appends the update's rate after it,
// -rho Gamma g - leak dtheta (- the composite term), and rho (the gain schedule: max(rho, 1 / (1 + (max|y| / y0)^2))
// on a committed step); set_composite adds the composite energy term, whose state (the leaky energy balance and
// the dissipated power's estimate) the kernel holds, advanced on committed steps only (commit_t finite) and by
// composite() where the Python step computes tau. The Euler step and the projection stay in Python.
//
// The step returns None, and the caller takes its Python step, wherever the Python step would refuse or
// branch (a non-finite state, a state beyond a chained form's bounds, a torque beyond its bound, a solve near
// its refusal threshold): the Python step then raises its own error or computes the saturated step. So the
// compiled step never decides anything the Python one does not.
#include "model/_rebuilt_model.hpp"
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <Eigen/LU>
#include <cmath>

namespace {

constexpr double kPi = 3.141592653589793;

// Python's (a + pi) % (2 pi) - pi (nonholo_pin.model.chained.wrap_angle on a float), to the bit: Python's
// float % takes the sign of the divisor
double wrap_angle(double a) {
  const double w = 2.0 * kPi;
  double r = std::fmod(a + kPi, w);
  if (r != 0.0) {
    if (r < 0.0) r += w;
  } else {
    r = std::copysign(0.0, w);
  }
  return r - kPi;
}

}  // namespace

using RowMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

struct ControlKernel {
  enum Transform { kHeading = 0, kXAligned = 1, kCar = 2 };

  pinocchio::Model model;
  pinocchio::Data data;
  MatrixXd P, R, K;  // (k, nv), (nv, k), (r + m, nv)
  int transform;
  double max_heading;
  double ox, oy, oth;                  // the vehicle frame in the root link's frame (Vehicle.pose_floats)
  double k1, sigma;                    // virtual law (cascade.virtual_control_floats)
  std::vector<double> cw;              // CascadeGains.weights(sigma), n - 1 entries
  VectorXd kz;                         // (k,) backstepping gains, 1/s
  double kq;                           // free joints' position gain, 1/s
  std::vector<int> free_idx;           // each free joint's first q index
  std::vector<char> free_angle;        // whether it is a continuous joint (cos, sin in q)
  VectorXd bounds;                     // (r,) |tau_i| <= bounds_i (inf: none)
  bool has_bounds;
  bool framed = false;
  double fx0 = 0.0, fy0 = 0.0, fth0 = 0.0, fc = 1.0, fs = 0.0;  // the reference frame (Frame.to_local)
  VectorXd hold, zeros;                // the free joints' held target, (nf,)
  VectorXd nu, nu_dot, a;
  int r, m, k, nf, n;
  // steered structure (empty stack: constant): SteeringSnapshot's stack (p, total) and its layout, the basis
  // (SteeringExpansion.products of the J functions f: 0 one, 1 cos / 2 sin of steering joint idx, 3 / 4 the
  // linkage's dh/d dL, dh/d dR, and the map functions g: 0 one, 1 tan phi, 2 / 3 the linked joints' rates
  // g_L, g_R), the steering joints, the linkage (L, W, its joints among them), the car's wheelbase and the
  // yaw-rate column of its base map
  bool steered = false;
  MatrixXd stack;
  VectorXd buf, ybuf;
  int a_cols = 0, off_rtw = 0, off_ft = 0, off_t = 0, n_map = 3;
  double wheelbase = 1.0, max_steering = 0.0;
  Eigen::Vector3d m1 = Eigen::Vector3d::Zero();
  std::vector<int> fkind, fidx, gkind, pa, pc, sq, sv;
  std::vector<double> ssign, fv, gv, dang;
  VectorXd bv;
  bool linked = false;
  int jl = 0, jr = 1;
  double lL = 0.0, la = 0.0, lW = 0.0;
  Eigen::PartialPivLU<MatrixXd> lu;
  MatrixXd GR;
  // the adaptive step (set_adaptive): the parameters' embedding E (10 (njoints - 1), p), two more Data for the
  // regressor calls, and per step the estimate's change dtheta (p,) and the integral terms
  bool adaptive = false;
  MatrixXd E;
  pinocchio::Data data1, data2;
  VectorXd dtheta, nu_r, nu_rd, ysl_s;
  MatrixXd Ysl;
  bool integral = false;
  double ki = 0.0, xi1 = 0.0, eta = 0.0, dcw0 = 0.0, dcw1 = 0.0, cI = 0.0;
  // the update (set_update): gamma (p,), the leak (1/s), the schedule's y0 (m; 0: none), per step rho and the
  // committed step's t (NaN: an RK4 stage or a repeated t, nothing advances)
  bool update = false;
  VectorXd gamma;
  double leak = 0.0, y0 = 0.0, rho = 1.0, commit_t = std::nan("");
  // the composite energy term (set_composite; AdaptiveController._composite_term): pi0 (10 (njoints - 1),), B^T
  // (r, nv), its rate (1/s), window (s), normaliser and the dissipated power's weight; its state
  bool comp = false;
  VectorXd pi0, Fc, Kc, Kprev, qprev, tauprev, qdiff, Fa, gc;
  MatrixXd BT;
  double c_rate = 0.0, c_window = 1.0, c_nu = 0.0, c_gd = 0.0, c_dr = 0.0;
  double Wc = 0.0, Tc = 0.0, d_hat = 0.0, d_rate = 0.0, t_prev = std::nan("");
  pinocchio::Data data3;

  ControlKernel(const nonholo_pin::ModelDescription& desc, const MatrixXd& P_, const MatrixXd& R_,
                     const MatrixXd& K_, int r_, int transform_, double max_heading_, double ox_, double oy_,
                     double oth_, double k1_, double sigma_, const std::vector<double>& cw_, const VectorXd& kz_,
                     double kq_, const std::vector<int>& free_idx_, const std::vector<bool>& free_angle_,
                     const VectorXd& bounds_)
      : model(nonholo_pin::build_model(desc)), P(P_), R(R_), K(K_), transform(transform_),
        max_heading(max_heading_), ox(ox_), oy(oy_), oth(oth_), k1(k1_), sigma(sigma_), cw(cw_), kz(kz_),
        kq(kq_), free_idx(free_idx_), free_angle(free_angle_.begin(), free_angle_.end()), bounds(bounds_),
        has_bounds(bounds_.size() > 0), r(r_) {
    if (desc.types.empty() || desc.types[0] != "planar")
      throw std::invalid_argument("the compiled control step needs the planar root as joint 1");
    if (transform != kHeading && transform != kXAligned && transform != kCar)
      throw std::invalid_argument("transform must be 0 (heading), 1 (x-aligned) or 2 (car)");
    n = transform == kCar ? 4 : 3;
    if (static_cast<int>(cw.size()) != n - 1)
      throw std::invalid_argument("the chained form has n = " + std::to_string(n) + ": n - 1 weights");
    k = static_cast<int>(kz.size());
    nf = static_cast<int>(free_idx.size());
    m = static_cast<int>(K.rows()) - r;
    const int nv = model.nv;
    if (transform != kCar &&
        (P.rows() != k || P.cols() != nv || R.rows() != nv || R.cols() != k || K.cols() != nv || m < 0))
      throw std::invalid_argument("P (k, nv), R (nv, k), K (r + m, nv) with nv = " + std::to_string(nv));
    if (k != 2 + nf || free_angle.size() != free_idx.size() || (has_bounds && bounds.size() != r))
      throw std::invalid_argument("kz (k,), bounds (r,) with k = 2 + nf");
    for (int i = 0; i < nf; ++i)
      if (free_idx[i] < 0 || free_idx[i] + (free_angle[i] ? 2 : 1) > model.nq)
        throw std::invalid_argument("a free joint's q index is outside q");
    data = pinocchio::Data(model);
    hold = zeros = VectorXd::Zero(nf);
    nu.resize(k);
    nu_dot.resize(k);
    a.resize(nv);
  }

  // the steered structure (transform kCar): SteeringSnapshot._stack (p, total) whose product with b is
  // [A (nv, k + 1 + e) | R^T W (k, nv) | F^T (nv, nv) | B^T R_b (r, k)], each row-major, e = n_map + ns nv;
  // m constraint rows; the basis as above
  void set_steered(const MatrixXd& stack_, int m_, const std::vector<int>& fkind_, const std::vector<int>& fidx_,
                   const std::vector<int>& gkind_, const std::vector<int>& pa_, const std::vector<int>& pc_,
                   const std::vector<int>& sq_, const std::vector<int>& sv_, const std::vector<double>& ssign_,
                   int n_map_, bool linked_, double L_link, double W_link, int jl_, int jr_, double L,
                   double max_steering_, const Eigen::Vector3d& m1_) {
    const int nv = model.nv, ns = static_cast<int>(sq_.size());
    if (transform != kCar || k != 2)
      throw std::invalid_argument("the steered structure goes with the car's chained form, without free joints");
    if (ns < 1 || sv_.size() != sq_.size() || ssign_.size() != sq_.size() || fidx_.size() != fkind_.size() ||
        pa_.size() != pc_.size() || n_map_ != (linked_ ? 5 : 3))
      throw std::invalid_argument("the steering basis: one sign per joint, one index per function, n_map 3 (5 linked)");
    for (int j = 0; j < ns; ++j)
      if (sq_[j] < 0 || sq_[j] >= model.nq || sv_[j] < 0 || sv_[j] >= nv)
        throw std::invalid_argument("a steering joint's index is outside q, v");
    for (size_t a = 0; a < fkind_.size(); ++a)
      if (fkind_[a] < 0 || fkind_[a] > 4 || ((fkind_[a] == 1 || fkind_[a] == 2) && (fidx_[a] < 0 || fidx_[a] >= ns)) ||
          (fkind_[a] >= 3 && !linked_))
        throw std::invalid_argument("a J function is unknown, or names a joint or linkage that is not there");
    for (int c : gkind_)
      if (c < 0 || c > 3 || (c >= 2 && !linked_))
        throw std::invalid_argument("a map function is unknown, or names a linkage that is not there");
    for (size_t i = 0; i < pa_.size(); ++i)
      if (pa_[i] < 0 || pa_[i] >= static_cast<int>(fkind_.size()) || pc_[i] < 0 ||
          pc_[i] >= static_cast<int>(gkind_.size()))
        throw std::invalid_argument("a basis product names a function that is not there");
    if (linked_ && (jl_ < 0 || jl_ >= ns || jr_ < 0 || jr_ >= ns))
      throw std::invalid_argument("the linkage's joints are not among the steering joints");
    const int p = static_cast<int>(pa_.size());
    a_cols = k + 1 + n_map_ + ns * nv;
    off_rtw = nv * a_cols, off_ft = off_rtw + k * nv, off_t = off_ft + nv * nv;
    if (stack_.rows() != p || stack_.cols() != off_t + r * k || k + m_ != nv)
      throw std::invalid_argument("the steering stack must be (" + std::to_string(p) + ", " +
                                  std::to_string(off_t + r * k) + ") with k + m = nv");
    steered = true;
    stack = stack_.transpose();  // (total, p): buf = stack b, one product as SteeringSnapshot.update
    m = m_, wheelbase = L, max_steering = max_steering_, m1 = m1_, n_map = n_map_;
    fkind = fkind_, fidx = fidx_, gkind = gkind_, pa = pa_, pc = pc_, sq = sq_, sv = sv_, ssign = ssign_;
    linked = linked_, lL = L_link, lW = W_link, la = 0.5 * W_link, jl = jl_, jr = jr_;
    fv.assign(fkind.size(), 0.0), gv.assign(gkind.size(), 0.0), dang.assign(ns, 0.0);
    bv.resize(p);
    buf.resize(stack.rows());
    ybuf = VectorXd::Zero(a_cols);
    GR.resize(k, k + 1);
    lu = Eigen::PartialPivLU<MatrixXd>(nv);
  }

  // the adaptive step's embedding of its p parameters in the regressor's columns (module comment)
  void set_adaptive(const MatrixXd& E_) {
    if (steered || E_.rows() != 10 * (model.njoints - 1))
      throw std::invalid_argument("the adaptive step needs the constant structure and E (10 (njoints - 1), p)");
    adaptive = true;
    E = E_;
    data1 = pinocchio::Data(model);
    data2 = pinocchio::Data(model);
    dtheta = VectorXd::Zero(E.cols());
    nu_r.resize(k);
    nu_rd.resize(k);
  }

  void set_update(const VectorXd& gamma_, double leak_, double y0_) {
    if (!adaptive || gamma_.size() != E.cols()) throw std::invalid_argument("set_update needs set_adaptive, gamma (p,)");
    update = true, gamma = gamma_, leak = leak_, y0 = y0_;
  }

  void set_composite(const VectorXd& pi0_, const MatrixXd& BT_, double rate, double window, double nu, double gd,
                     double dr) {
    if (!update || pi0_.size() != E.rows() || BT_.rows() != r || BT_.cols() != model.nv)
      throw std::invalid_argument("set_composite needs set_update, pi0 (10 (njoints - 1),), B^T (r, nv)");
    comp = true, pi0 = pi0_, BT = BT_, c_rate = rate, c_window = window, c_nu = nu, c_gd = gd, c_dr = dr;
    data3 = pinocchio::Data(model);
    Fc = VectorXd::Zero(E.rows());
    qprev = VectorXd::Zero(model.nq), Kprev = VectorXd::Zero(E.rows()), tauprev = VectorXd::Zero(r);
    Wc = Tc = d_hat = d_rate = 0.0, t_prev = std::nan("");
  }

  // the composite term's rate into gc (p,): Gamma Fa c e / n2, n2 = nu + Fa Gamma Fa + gd T^2, e = F pi0 + Fa dtheta
  // + T d_hat - W, and d_hat's, -dr gd T e / n2; advances the leaky balance from the last call (the actuators' work
  // of its held tau) and d_hat
  void composite(double t, VecRef q, VecRef v, const double* tau) {
    pinocchio::computeKineticEnergyRegressor(model, data3, q, v);
    pinocchio::computePotentialEnergyRegressor(model, data3, q);
    Kc = (data3.kineticEnergyRegressor + data3.potentialEnergyRegressor).transpose();
    if (t_prev == t_prev && t > t_prev) {
      const double h = t - t_prev, a = std::exp(-h / c_window);
      Fc = a * Fc + (Kc - Kprev);
      qdiff.resize(model.nv);
      pinocchio::difference(model, qprev, q, qdiff);
      Wc = a * Wc + tauprev.dot(BT * qdiff);
      Tc = a * Tc + h;
      d_hat = std::max(0.0, d_hat + h * d_rate);
    }
    t_prev = t, qprev = q, Kprev = Kc, tauprev = Eigen::Map<const VectorXd>(tau, r);
    Fa.noalias() = E.transpose() * Fc;
    const double e = Fc.dot(pi0) + Fa.dot(dtheta) + Tc * d_hat - Wc;
    gc = gamma.cwiseProduct(Fa);
    const double n2 = c_nu + Fa.dot(gc) + c_gd * Tc * Tc;
    d_rate = -c_dr * c_gd * Tc * e / n2;
    gc *= c_rate * e / n2;
  }

  // AckermannLinkage.rates: (g_L, g_R) at phi
  void linkage_rates(double phi, double& gL, double& gR) const {
    const double sp = std::sin(phi), cp = std::cos(phi), L2 = lL * lL, ls = L2 * sp * sp;
    gL = L2 / (std::pow(lL * cp - la * sp, 2.0) + ls), gR = L2 / (std::pow(lL * cp + la * sp, 2.0) + ls);
  }

  // AckermannLinkage.rate_slopes: (g_L', g_R') at phi
  void linkage_slopes(double phi, double& dgL, double& dgR) const {
    const double sp = std::sin(phi), cp = std::cos(phi), L2 = lL * lL, ls = L2 * sp * sp;
    const double rl = std::pow(lL * cp - la * sp, 2.0) + ls, rr = std::pow(lL * cp + la * sp, 2.0) + ls;
    const double c2 = std::cos(2.0 * phi), s2 = std::sin(2.0 * phi);
    const double drl = -2.0 * la * lL * c2 + la * la * s2, drr = 2.0 * la * lL * c2 + la * la * s2;
    dgL = -L2 * drl / (rl * rl), dgR = -L2 * drr / (rr * rr);
  }

  // phi of the state: the steering joint's angle, or the linked joints' bicycle angle
  // (AckermannLinkage.bicycle_angle_floats); the joints' angles are left in dang
  double steering_angle(VecRef q) {
    for (size_t j = 0; j < sq.size(); ++j) dang[j] = ssign[j] * q[sq[j]];
    if (!linked) return dang[0];
    const double dL = dang[jl], dR = dang[jr];
    const double sL = std::sin(dL), cL = std::cos(dL), sR = std::sin(dR), cR = std::cos(dR);
    return std::atan(0.5 * (lL * sL / (lL * cL + la * sL) + lL * sR / (lL * cR - la * sR)));
  }

  // b = f_a(q) g_c(phi) over the products (SteeringExpansion.basis), into bv; dang from steering_angle, the linked
  // joints' then on the linkage at phi (Ackermann.kinematic_configuration: the law's model)
  void basis(double phi) {
    double hL = 0.0, hR = 0.0, gL = 0.0, gR = 0.0;
    if (linked) {  // AckermannLinkage.wheel_angles, .gradient and .rates
      const double sp = std::sin(phi), cp = std::cos(phi);
      dang[jl] = std::atan2(lL * sp, lL * cp - la * sp), dang[jr] = std::atan2(lL * sp, lL * cp + la * sp);
      const double dL = dang[jl], dR = dang[jr], cd = std::cos(dL - dR);
      hL = lL * cd - lW * std::cos(dL) * std::sin(dR);
      hR = -lL * cd - lW * std::sin(dL) * std::cos(dR);
      linkage_rates(phi, gL, gR);
    }
    for (size_t a = 0; a < fkind.size(); ++a) {
      const int kd = fkind[a];
      fv[a] = kd == 0 ? 1.0 : kd == 1 ? std::cos(dang[fidx[a]]) : kd == 2 ? std::sin(dang[fidx[a]]) : kd == 3 ? hL : hR;
    }
    for (size_t c = 0; c < gkind.size(); ++c) {
      const int kd = gkind[c];
      gv[c] = kd == 0 ? 1.0 : kd == 1 ? std::tan(phi) : kd == 2 ? gL : gR;
    }
    for (size_t i = 0; i < pa.size(); ++i) bv[i] = fv[pa[i]] * gv[pc[i]];
  }

  void set_frame(double x0, double y0, double th0, double c, double s) {
    framed = true;
    fx0 = x0, fy0 = y0, fth0 = th0, fc = c, fs = s;
  }

  void clear_frame() { framed = false; }

  void set_hold(VecRef q_d) {
    if (q_d.size() != nf) throw std::invalid_argument("the hold target needs nf = " + std::to_string(nf) + " entries");
    hold = q_d;
  }

  // [tau (r), lambda (m), x, y (n), u, u_c, z (k), x_d (n)] or None (module comment)
  py::object step(VecRef q, VecRef v, double u1d, double u2d, double u1d_dot, double u2d_dot, const double* xd,
                  const VectorXd* q_d, const VectorXd* qd_d, const VectorXd* qdd_d) {
    if (q.size() != model.nq || v.size() != model.nv)
      throw std::invalid_argument("q, v must have sizes nq = " + std::to_string(model.nq) + ", nv = " +
                                  std::to_string(model.nv));
    if (!q.allFinite() || !v.allFinite()) return py::none();
    // the vehicle state s in the reference's frame (PlanarRoot.pose_floats, Vehicle.pose_floats, _to_local)
    const double c0 = q[2], s0 = q[3];
    double sx = q[0] + c0 * ox - s0 * oy, sy = q[1] + s0 * ox + c0 * oy, th = std::atan2(s0, c0) + oth;
    if (framed) {
      const double dx = sx - fx0, dy = sy - fy0;
      sx = fc * dx + fs * dy;
      sy = -fs * dx + fc * dy;
      th -= fth0;
    }
    const double phi = steered ? steering_angle(q) : 0.0;
    if (transform != kHeading && std::abs(wrap_angle(th)) > max_heading) return py::none();
    if (transform == kCar && std::abs(phi) > max_steering) return py::none();
    if (steered) {  // SteeringSnapshot.update and .inputs
      basis(phi);
      buf.noalias() = stack * bv;
      const RowMap A(buf.data(), model.nv, a_cols), RtW(buf.data() + off_rtw, k, model.nv);
      GR.leftCols(k).noalias() = RtW * A.leftCols(k);
      GR.col(k).noalias() = RtW * v;
      // Cramer's rule, as SteeringExpansion.solve_projection (k = 2); near singular: the Python step
      const double g00 = GR(0, 0), g01 = GR(0, 1), g11 = GR(1, 1), r0 = GR(0, 2), r1 = GR(1, 2);
      const double det = g00 * g11 - g01 * g01;
      if (!(det > 1e-10 * g00 * g11)) return py::none();
      nu[0] = (g11 * r0 - g01 * r1) / det, nu[1] = (g00 * r1 - g01 * r0) / det;
    } else {
      nu.noalias() = P * v;
    }
    const double c = std::cos(th), sn = std::sin(th);
    double x[4], u1, u2;
    if (transform == kHeading) {
      const double x3 = sx * sn - sy * c;
      x[0] = th, x[1] = sx * c + sy * sn, x[2] = x3;
      u1 = nu[1], u2 = nu[0] - x3 * nu[1];
    } else if (transform == kXAligned) {
      x[0] = sx, x[1] = std::tan(th), x[2] = sy;
      u1 = nu[0] * c, u2 = nu[1] / (c * c);
    } else {  // CarXAligned.chained_floats (Python's c**3 is pow)
      const double L = wheelbase, tp = std::tan(phi), cp = std::cos(phi), c3 = std::pow(c, 3.0);
      x[0] = sx, x[1] = tp / (L * c3), x[2] = std::tan(th), x[3] = sy;
      u1 = nu[0] * c;
      u2 = nu[1] / (L * cp * cp * c3) + 3.0 * nu[0] * tp * tp * sn / (L * L * std::pow(c, 4.0));
    }
    double y[4];
    for (int i = 0; i < n; ++i) y[i] = x[i] - xd[i];
    if (transform == kHeading) y[0] = wrap_angle(y[0]);
    // the cascaded virtual law (virtual_control_floats)
    const double du1 = u1 - u1d;
    double S = 0.0, S_dot = cw[0] * (u2 - u2d);
    for (size_t j = 0; j < cw.size(); ++j) {
      S += cw[j] * y[j + 1];
      if (j) S_dot += cw[j] * (u1d * y[j] + du1 * x[j]);
    }
    const double ad = std::abs(u1d);
    double uc1 = u1d - k1 * y[0], uc2 = u2d - ad * S;
    double ucd1 = u1d_dot - k1 * du1, ucd2 = u2d_dot - sigma * u1d_dot * S - ad * S_dot;
    if (integral) {  // AdaptiveController._step: Sigma1 a PI on zeta1, Sigma2 one more chained integrator
      const double x3d = xd[2];
      const double zeta1 = transform == kHeading && std::abs(x3d) > 1e-2 ? y[0] + y[1] / x3d : y[0];
      uc1 += -ki * y[0] - k1 * ki * xi1;
      ucd1 += -ki * du1 - k1 * ki * zeta1;
      const double SI = dcw0 * y[1] + dcw1 * y[2] + cI * eta;
      const double SI_dot = dcw0 * (u2 - u2d) + dcw1 * (u1d * y[1] + x[1] * du1) + cI * (u1d * y[2]);
      uc2 += -ad * SI;
      ucd2 += -sigma * u1d_dot * SI - ad * SI_dot;
    }
    const double z1 = u1 - uc1, z2 = u2 - uc2;
    const double e1 = ucd1 - kz[0] * z1, e2 = ucd2 - kz[1] * z2;
    // nu' = Omega1 u' + Omega1' u (the transforms' nu_dot_floats)
    if (transform == kHeading) {
      const double x2 = sx * c + sy * sn, x3 = sx * sn - sy * c;
      nu_dot[0] = x3 * e1 + e2 + x2 * u1 * u1, nu_dot[1] = e1;
    } else if (transform == kXAligned) {
      const double c2 = c * c, omega = u2 * c2;
      nu_dot[0] = e1 / c + sn / c2 * omega * u1, nu_dot[1] = e2 * c2 - 2.0 * c * sn * omega * u2;
    } else {
      const double L = wheelbase, sp = std::sin(phi), cp = std::cos(phi), c2 = c * c, c3 = std::pow(c, 3.0);
      const double o21 = -3.0 * sp * sp * sn / (L * c2), o22 = L * cp * cp * c3;
      const double phi_dot = o21 * u1 + o22 * u2, th_dot = u1 / c * sp / (cp * L);
      const double d21 = (-3.0 * sp * sp / L * (c2 + 2.0 * sn * sn) / c3 * th_dot -
                          6.0 * sp * cp * sn / (L * c2) * phi_dot);
      const double d22 = -3.0 * L * cp * cp * c2 * sn * th_dot - 2.0 * L * c3 * cp * sp * phi_dot;
      nu_dot[0] = e1 / c + sn / c2 * th_dot * u1, nu_dot[1] = o21 * e1 + o22 * e2 + d21 * u1 + d22 * u2;
    }
    const int rm = r + m;
    const int p = adaptive ? static_cast<int>(E.cols()) : 0;
    py::array_t<double> out(rm + 3 * n + 3 * k + p + (update ? p + 1 : 0));
    double* o = out.mutable_data();
    double* ox_ = o + rm;  // x, y, u, u_c, z, x_d
    double *oy_ = ox_ + n, *ou = oy_ + n, *ouc = ou + k, *oz = ouc + k, *oxd = oz + k;
    // the free joints' law: u_c,f = q_d' - Kq (q_f - q_d), z_f = q_f' - u_c,f, nu'_f = q_d'' - Kq (q_f' - q_d') - Kz z_f
    const VectorXd& qd = q_d ? *q_d : hold;
    const VectorXd& qdd = qd_d ? *qd_d : zeros;
    const VectorXd& qddd = qdd_d ? *qdd_d : zeros;
    for (int f = 0; f < nf; ++f) {
      const int i = free_idx[f];
      const double qf = free_angle[f] ? std::atan2(q[i + 1], q[i]) : q[i], qfd = nu[2 + f];
      const double ucf = qdd[f] - kq * (qf - qd[f]), zf = qfd - ucf;
      nu_dot[2 + f] = (qddd[f] - kq * (qfd - qdd[f])) - kz[2 + f] * zf;
      ou[2 + f] = qfd, ouc[2 + f] = ucf, oz[2 + f] = zf;
      if (adaptive) nu_r[2 + f] = ucf, nu_rd[2 + f] = qddd[f] - kq * (qfd - qdd[f]);
    }
    if (steered) {  // SteeringSnapshot.body_acceleration: A (nu', 0, map_dot, d_j' v)
      const RowMap A(buf.data(), model.nv, a_cols);
      const double cp = std::cos(phi);
      const int nv = model.nv;
      ybuf.head(k) = nu_dot;
      ybuf.segment<3>(k + 1) = m1 * (nu[0] * nu[1] / (wheelbase * cp * cp));
      if (linked) {  // Ackermann.map_dot: the linked joints' g' phi'^2
        double dgL, dgR;
        linkage_slopes(phi, dgL, dgR);
        const double w2 = nu[1] * nu[1];
        ybuf[k + 4] = ssign[jl] * dgL * w2, ybuf[k + 5] = ssign[jr] * dgR * w2;
      }
      for (size_t j = 0; j < sq.size(); ++j)
        ybuf.segment(k + 1 + n_map + static_cast<Eigen::Index>(j) * nv, nv) = (ssign[j] * v[sv[j]]) * v;
      a.noalias() = A * ybuf;
    } else {
      a.noalias() = R * nu_dot;
    }
    pinocchio::rnea(model, data, q, v, a);
    if (adaptive) {  // Slotine-Li: nu_r = Omega1 u_c, nu_r' = Omega1 u_c' + Omega1'(u) u_c; v on the manifold
      if (transform == kHeading) {
        const double x2 = sx * c + sy * sn, x3 = sx * sn - sy * c;
        nu_r[0] = x3 * uc1 + uc2, nu_r[1] = uc1;
        nu_rd[0] = x3 * ucd1 + ucd2 + x2 * u1 * uc1, nu_rd[1] = ucd1;
      } else {
        const double c2 = c * c, om = u2 * c2;
        nu_r[0] = uc1 / c, nu_r[1] = uc2 * c2;
        nu_rd[0] = ucd1 / c + sn / c2 * om * uc1, nu_rd[1] = ucd2 * c2 - 2.0 * c * sn * om * uc2;
      }
      const VectorXd v_r = R * nu_r, sv = R * (nu - nu_r);
      VectorXd a_star = R * nu_rd;
      // the planar root's bracket (joint 1, rows 0-2), half of it, with the manifold's v = s + v_r
      const double vx = sv[0] + v_r[0], vy = sv[1] + v_r[1], om = sv[2] + v_r[2];
      a_star[0] += 0.5 * (vy * v_r[2] - om * v_r[1]);
      a_star[1] += 0.5 * (om * v_r[0] - vx * v_r[2]);
      const VectorXd vp = R * ((nu + nu_r) * (1.0 / std::sqrt(8.0))), vm = sv * 0.5;
      pinocchio::computeJointTorqueRegressor(model, data1, q, vp, a_star);
      pinocchio::computeJointTorqueRegressor(model, data2, q, vm, a_star);
      Ysl.noalias() = 2.0 * data1.jointTorqueRegressor - data2.jointTorqueRegressor;
      data.tau.noalias() += Ysl * (E * dtheta);
      ysl_s.noalias() = Ysl.transpose() * sv;
      Eigen::Map<VectorXd>(o + rm + 3 * n + 3 * k, p).noalias() = E.transpose() * ysl_s;
    }
    if (steered) {  // SteeredAllocation.solve_with: F x = w with F = (F^T)^T, tau = B^T R_b x[:k], lambda = x[k:]
      const int nv = model.nv;
      lu.compute(RowMap(buf.data() + off_ft, nv, nv).transpose());
      const Eigen::ArrayXd piv = lu.matrixLU().diagonal().array().abs();
      if (!(piv.minCoeff() >= 1e-10 * piv.maxCoeff())) return py::none();  // solve_general refuses below 1e-12
      const VectorXd xs = lu.solve(data.tau);
      Eigen::Map<VectorXd>(o, r).noalias() = RowMap(buf.data() + off_t, r, k) * xs.head(k);
      Eigen::Map<VectorXd>(o + r, m) = xs.tail(m);
    } else {
      Eigen::Map<VectorXd>(o, rm).noalias() = K * data.tau;
    }
    if (has_bounds)
      for (int i = 0; i < r; ++i)
        if (std::abs(o[i]) > bounds[i]) return py::none();
    for (int i = 0; i < n; ++i) ox_[i] = x[i], oy_[i] = y[i], oxd[i] = xd[i];
    ou[0] = u1, ou[1] = u2, ouc[0] = uc1, ouc[1] = uc2, oz[0] = z1, oz[1] = z2;
    if (update) {  // AdaptiveController._step's update on a committed step: rho first, then the rate
      const bool committed = commit_t == commit_t;
      if (committed && y0 > 0.0) {
        const double ey = std::max(std::abs(y[0]), std::max(std::abs(y[1]), std::abs(y[2]))) / y0;
        const double r_new = 1.0 / (1.0 + ey * ey);
        if (r_new > rho) rho = r_new;
      }
      const Eigen::Map<const VectorXd> g(o + rm + 3 * n + 3 * k, p);
      Eigen::Map<VectorXd> pend(o + rm + 3 * n + 3 * k + p, p);
      pend = (-rho) * gamma.cwiseProduct(g);
      if (leak != 0.0) pend -= leak * dtheta;
      if (comp && committed) {
        composite(commit_t, q, v, o);
        pend -= gc;
      }
      o[rm + 3 * n + 3 * k + 2 * p] = rho;
    }
    return std::move(out);
  }
};

PYBIND11_MODULE(_control_kernel, m) {
  m.doc() = "The compiled control step of MotionForceController "
            "(nonholo_pin.control.compiled_control).";
  m.attr("source_sha256") = NONHOLO_PIN_KERNEL_SOURCE;
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  py::class_<ControlKernel>(m, "ControlKernel")
      .def(py::init([](const py::tuple& description, const MatrixXd& P, const MatrixXd& R, const MatrixXd& K, int r,
                       int transform, double max_heading, double ox, double oy, double oth, double k1, double sigma,
                       const std::vector<double>& cw, const VectorXd& kz, double kq, const std::vector<int>& free_idx,
                       const std::vector<bool>& free_angle, const VectorXd& bounds) {
             return ControlKernel(nonholo_pin::from_tuple(description), P, R, K, r, transform, max_heading, ox,
                                       oy, oth, k1, sigma, cw, kz, kq, free_idx, free_angle, bounds);
           }))
      .def_property_readonly("nq", [](const ControlKernel& s) { return s.model.nq; })
      .def_property_readonly("nv", [](const ControlKernel& s) { return s.model.nv; })
      .def("set_frame", &ControlKernel::set_frame)
      .def("clear_frame", &ControlKernel::clear_frame)
      .def("set_hold", &ControlKernel::set_hold)
      .def("set_steered", &ControlKernel::set_steered)
      .def("set_adaptive", &ControlKernel::set_adaptive)
      .def("set_update", &ControlKernel::set_update)
      .def("set_composite", &ControlKernel::set_composite)
      // the composite term's rate (p,) where the Python step computes tau (a saturated step); advances its state
      .def("composite",
           [](ControlKernel& s, double t, VecRef q, VecRef v, VecRef tau, VecRef dtheta) {
             if (!s.comp || tau.size() != s.r || dtheta.size() != s.E.cols() || q.size() != s.model.nq ||
                 v.size() != s.model.nv)
               throw std::invalid_argument("composite needs set_composite, q (nq,), v (nv,), tau (r,), dtheta (p,)");
             s.dtheta = dtheta;
             s.composite(t, q, v, tau.data());
             return VectorXd(s.gc);
           })
      .def("composite_state",
           [](const ControlKernel& s) {
             return py::make_tuple(s.Fc, s.Wc, s.Tc, s.d_hat, s.d_rate, s.t_prev, s.qprev, s.Kprev, s.tauprev);
           })
      .def("set_composite_state",
           [](ControlKernel& s, const VectorXd& F, double W, double T, double d_hat, double d_rate, double t_prev,
              const VectorXd& qprev, const VectorXd& Kprev, const VectorXd& tauprev) {
             if (!s.comp || F.size() != s.Fc.size() || qprev.size() != s.model.nq || Kprev.size() != s.Fc.size() ||
                 tauprev.size() != s.r)
               throw std::invalid_argument("set_composite_state needs set_composite and the sizes of its state");
             s.Fc = F, s.Wc = W, s.Tc = T, s.d_hat = d_hat, s.d_rate = d_rate, s.t_prev = t_prev;
             s.qprev = qprev, s.Kprev = Kprev, s.tauprev = tauprev;
           })
      .def("set_integral",
           [](ControlKernel& s, double ki, double dcw0, double dcw1, double cI) {
             s.integral = true, s.ki = ki, s.dcw0 = dcw0, s.dcw1 = dcw1, s.cI = cI;
           })
      // the adaptive step: dtheta (p,) = theta_hat - theta_0 and the integral states, then as step / step_target
      .def("step_adaptive",
           [](ControlKernel& s, VecRef q, VecRef v, double u1d, double u2d, double u1d_dot, double u2d_dot,
              VecRef dtheta, double xi1, double eta, double rho, double commit_t, double xd1, double xd2,
              double xd3) {
             if (s.adaptive) {
               if (dtheta.size() != s.E.cols()) throw std::invalid_argument("dtheta needs p entries");
               s.dtheta = dtheta;
             }
             s.xi1 = xi1, s.eta = eta, s.rho = rho, s.commit_t = commit_t;
             const double xd[4] = {xd1, xd2, xd3, 0.0};
             return s.step(q, v, u1d, u2d, u1d_dot, u2d_dot, xd, nullptr, nullptr, nullptr);
           })
      .def("step_adaptive_target",
           [](ControlKernel& s, VecRef q, VecRef v, double u1d, double u2d, double u1d_dot, double u2d_dot,
              VecRef dtheta, double xi1, double eta, double rho, double commit_t, const VectorXd& q_d,
              const VectorXd& qd_d, const VectorXd& qdd_d, double xd1, double xd2, double xd3) {
             if (q_d.size() != s.nf || qd_d.size() != s.nf || qdd_d.size() != s.nf)
               throw std::invalid_argument("the joint target's q_d, q_d', q_d'' need nf entries each");
             if (s.adaptive) {
               if (dtheta.size() != s.E.cols()) throw std::invalid_argument("dtheta needs p entries");
               s.dtheta = dtheta;
             }
             s.xi1 = xi1, s.eta = eta, s.rho = rho, s.commit_t = commit_t;
             const double xd[4] = {xd1, xd2, xd3, 0.0};
             return s.step(q, v, u1d, u2d, u1d_dot, u2d_dot, xd, &q_d, &qd_d, &qdd_d);
           })
      // x_d last: 3 or 4 of them (the fourth defaults to 0 for n = 3)
      .def("step",
           [](ControlKernel& s, VecRef q, VecRef v, double u1d, double u2d, double u1d_dot, double u2d_dot,
              double xd1, double xd2, double xd3, double xd4) {
             const double xd[4] = {xd1, xd2, xd3, xd4};
             return s.step(q, v, u1d, u2d, u1d_dot, u2d_dot, xd, nullptr, nullptr, nullptr);
           },
           py::arg("q"), py::arg("v"), py::arg("u1d"), py::arg("u2d"), py::arg("u1d_dot"), py::arg("u2d_dot"),
           py::arg("xd1"), py::arg("xd2"), py::arg("xd3"), py::arg("xd4") = 0.0)
      .def("step_target",
           [](ControlKernel& s, VecRef q, VecRef v, double u1d, double u2d, double u1d_dot, double u2d_dot,
              const VectorXd& q_d, const VectorXd& qd_d, const VectorXd& qdd_d, double xd1, double xd2, double xd3,
              double xd4) {
             if (q_d.size() != s.nf || qd_d.size() != s.nf || qdd_d.size() != s.nf)
               throw std::invalid_argument("the joint target's q_d, q_d', q_d'' need nf = " + std::to_string(s.nf) +
                                           " entries each");
             const double xd[4] = {xd1, xd2, xd3, xd4};
             return s.step(q, v, u1d, u2d, u1d_dot, u2d_dot, xd, &q_d, &qd_d, &qdd_d);
           },
           py::arg("q"), py::arg("v"), py::arg("u1d"), py::arg("u2d"), py::arg("u1d_dot"), py::arg("u2d_dot"),
           py::arg("q_d"), py::arg("qd_d"), py::arg("qdd_d"), py::arg("xd1"), py::arg("xd2"), py::arg("xd3"),
           py::arg("xd4") = 0.0);
}
