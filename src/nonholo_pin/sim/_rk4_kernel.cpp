// The compiled RK4 step of ConstrainedPlant for a constant constraint Jacobian, or for steered wheels whose J
// is a sum over the steering basis (sim/compiled_step.py loads it; hatch_build.py compiles it at install time,
// header-only against Pinocchio, Eigen and pybind11, so the module links no Pinocchio library and does not
// depend on the installed pin's version).
//
// Why compiled: ConstrainedPlant._rk4_constant spends most of its time in Python's small calls between
// Pinocchio's (docs/performance.md); this is its arithmetic in one call. The model is rebuilt here from the
// Python model's description (model/_rebuilt_model.hpp).
//
// Stage solve: D a + h = B tau + J^T lambda, J a + gamma = 0, gamma = k_b J v (constant J: no drift), by the
// tree-structured Cholesky factor of D (pinocchio::cholesky, O(nv) solves) and the Schur complement
// J D^-1 J^T (docs/simulation.md). The planar root's stage rates k = Jr(delta)^-1 v use
// pinocchio::dIntegrate, as ConstrainedPlant.rk4_step_reference does.
//
// Steered (set_steered): at each stage J = sum_a f_a(q) J_a (RollingConstraints.jacobian_terms: 1, cos and
// sin of each steering joint's angle, the linkage row's dh/d dL and dh/d dR) and gamma = the drift
// sum_j d_j' (cos d_j J_(sin j) - sin d_j J_(cos j)) v + the linkage row's h_LL dL'^2 + 2 h_LR dL' dR' + h_RR dR'^2,
// + k_b J v + k_p h on the linkage row (SteeringExpansion.drift, ConstrainedPlant._kkt). The Schur complement's
// Cholesky factor is refused below the pivot ratio of nonholo_pin.linalg.solve_spd (1e-6).
#include "model/_rebuilt_model.hpp"
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <Eigen/Cholesky>
#include <Eigen/LU>

struct ConstantJacobianRk4 {
  pinocchio::Model model;
  pinocchio::Data data;
  MatrixXd B, J, kbJ, DiJt, S, Jr;
  // work vectors, allocated once: a step allocates only the four arrays it returns
  VectorXd f, r, lam, jr, acc[4], qi, d, vp, vi, delta;
  Eigen::LLT<MatrixXd> llt_S;
  bool lie;
  // steered structure (empty: constant J): the J terms transposed (m nv, p_J), what each f_a is (kind: 0 one,
  // 1 cos of joint idx, 2 sin of joint idx, 3 dh/d dL, 4 dh/d dR), the steering joints, the drift's (J_cos j;
  // J_sin j) rows, the linkage (its row, L, W, its joints' positions among the steering joints)
  bool steered = false;
  MatrixXd Jt_stack, Jrot;
  std::vector<int> fkind, fidx, sq, sv;
  std::vector<double> ssign;
  VectorXd fv, jflat, gam, hrot;
  std::vector<double> dang, drate;
  bool linked = false;
  int lrow = 0, jl = 0, jr_ = 1;
  double lL = 0.0, lW = 0.0, kb = 0.0, kp = 0.0;

  ConstantJacobianRk4(const nonholo_pin::ModelDescription& desc, const MatrixXd& B_, const MatrixXd& J_, double kb,
                      bool lie_)
      : model(nonholo_pin::build_model(desc)), B(B_), J(J_), lie(lie_) {
    if (lie && (desc.types.empty() || desc.types[0] != "planar"))
      throw std::invalid_argument("a Lie-group root must be the planar joint 1");
    if (B.rows() != model.nv || J.cols() != model.nv)
      throw std::invalid_argument("B and J must have nv = " + std::to_string(model.nv) + " rows/columns");
    data = pinocchio::Data(model);
    this->kb = kb;
    kbJ = kb * J;
    const int nv = model.nv;
    Jr.resize(nv, nv);
    DiJt.resize(nv, J.rows());
    S.resize(J.rows(), J.rows());
    for (auto& x : {&f, &r, &d, &vp, &vi, &delta}) x->resize(nv);
    for (auto& x : acc) x.resize(nv);
    qi.resize(model.nq);
    lam.resize(J.rows());
    jr.resize(J.rows());
  }

  // the steered structure (module comment); m rows, J_terms (p_J, m nv) row-major per term
  void set_steered(const MatrixXd& J_terms, int m, const std::vector<int>& kinds, const std::vector<int>& idx,
                   const std::vector<int>& steer_q, const std::vector<int>& steer_v,
                   const std::vector<double>& steer_sign, const MatrixXd& J_rot, int link_row, double L, double W,
                   int j_left, int j_right, double kp_) {
    const int nv = model.nv, ns = static_cast<int>(steer_q.size());
    if (J_terms.cols() != m * nv || J_terms.rows() != static_cast<Eigen::Index>(kinds.size()) ||
        idx.size() != kinds.size() || steer_v.size() != steer_q.size() || steer_sign.size() != steer_q.size() ||
        J_rot.rows() != 2 * ns * m || J_rot.cols() != nv || B.rows() != nv || ns < 1)
      throw std::invalid_argument("the steered structure: J terms (p, m nv), J_rot (2 ns m, nv), one sign per joint");
    for (int i = 0; i < ns; ++i)
      if (steer_q[i] < 0 || steer_q[i] >= model.nq || steer_v[i] < 0 || steer_v[i] >= nv)
        throw std::invalid_argument("a steering joint's index is outside q, v");
    for (size_t a = 0; a < kinds.size(); ++a)
      if (kinds[a] < 0 || kinds[a] > 4 || ((kinds[a] == 1 || kinds[a] == 2) && (idx[a] < 0 || idx[a] >= ns)) ||
          (kinds[a] >= 3 && link_row < 0))
        throw std::invalid_argument("a J term's function is unknown, or names a joint or linkage that is not there");
    steered = true;
    Jt_stack = J_terms.transpose();
    Jrot = J_rot;
    fkind = kinds, fidx = idx, sq = steer_q, sv = steer_v, ssign = steer_sign;
    linked = link_row >= 0;
    lrow = link_row, lL = L, lW = W, jl = j_left, jr_ = j_right, kp = kp_;
    if (linked && (lrow >= m || jl < 0 || jl >= ns || jr_ < 0 || jr_ >= ns))
      throw std::invalid_argument("the linkage's row or joints are outside J");
    J.resize(m, nv);
    kbJ.resize(0, 0);
    DiJt.resize(nv, m);
    S.resize(m, m);
    lam.resize(m);
    jr.resize(m);
    fv.resize(kinds.size());
    gam.resize(m);
    dang.assign(ns, 0.0), drate.assign(ns, 0.0);
  }

  // J and gamma at (q, v) for the steered structure
  template <typename Q, typename V>
  void steered_terms(const Q& q, const V& v) {
    const int nv = model.nv, m = static_cast<int>(J.rows()), ns = static_cast<int>(sq.size());
    for (int j = 0; j < ns; ++j) dang[j] = ssign[j] * q[sq[j]], drate[j] = ssign[j] * v[sv[j]];
    double hL = 0.0, hR = 0.0;
    if (linked) {  // AckermannLinkage.gradient
      const double dL = dang[jl], dR = dang[jr_], cd = std::cos(dL - dR);
      hL = lL * cd - lW * std::cos(dL) * std::sin(dR);
      hR = -lL * cd - lW * std::sin(dL) * std::cos(dR);
    }
    for (size_t a = 0; a < fkind.size(); ++a) {
      const int kd = fkind[a];
      fv[a] = kd == 0 ? 1.0 : kd == 1 ? std::cos(dang[fidx[a]]) : kd == 2 ? std::sin(dang[fidx[a]]) : kd == 3 ? hL : hR;
    }
    jflat.noalias() = Jt_stack * fv;
    J = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jflat.data(), m, nv);
    hrot.noalias() = Jrot * v;
    gam.setZero();
    for (int j = 0; j < ns; ++j) {  // SteeringExpansion.drift
      const double rc = drate[j] * std::cos(dang[j]), rs = drate[j] * std::sin(dang[j]);
      gam += rc * hrot.segment((2 * j + 1) * m, m) - rs * hrot.segment(2 * j * m, m);
    }
    gam.noalias() += kb * (J * v);
    if (linked) {  // AckermannLinkage.drift and value: the row's drift, and Baumgarte's position term
      const double dL = dang[jl], dR = dang[jr_], rL = drate[jl], rR = drate[jr_];
      const double sd = std::sin(dL - dR), ss = lW * std::sin(dL) * std::sin(dR);
      const double hll = -lL * sd + ss, hlr = lL * sd - lW * std::cos(dL) * std::cos(dR), hrr = -lL * sd + ss;
      gam[lrow] = hll * rL * rL + 2.0 * hlr * rL * rR + hrr * rR * rR + kb * J.row(lrow).dot(v) +
                  kp * (lL * sd - ss);
    }
  }

  // acc[s] at (q, v) under the generalized force f; the multipliers are left in lam
  template <typename Q, typename V>
  void accel(const Q& q, const V& v, int s) {
    if (steered) steered_terms(q, v);
    pinocchio::crba(model, data, q);
    pinocchio::nonLinearEffects(model, data, q, v);
    pinocchio::cholesky::decompose(model, data);
    r = f - data.nle;
    pinocchio::cholesky::solve(model, data, r);
    DiJt = J.transpose();
    for (Eigen::Index i = 0; i < DiJt.cols(); ++i) {
      auto col = DiJt.col(i);
      pinocchio::cholesky::solve(model, data, col);
    }
    S.noalias() = J * DiJt;
    llt_S.compute(S);
    if (llt_S.info() != Eigen::Success)
      throw std::runtime_error("the Schur complement J D^-1 J^T is not positive definite (dependent rows?)");
    jr.noalias() = J * r;
    if (steered) {
      const Eigen::ArrayXd d = llt_S.matrixLLT().diagonal().array();
      if (!(d.minCoeff() >= 1e-6 * d.maxCoeff()))  // nonholo_pin.linalg.PIVOT_RATIO
        throw std::runtime_error("the constraint matrix J D^-1 J^T (dependent constraint rows) is singular to "
                                 "round-off (Cholesky pivot ratio " + std::to_string(d.minCoeff() / d.maxCoeff()) +
                                 ")");
      jr += gam;
    } else {
      jr.noalias() += kbJ * v;
    }
    lam = -llt_S.solve(jr);
    acc[s] = r;
    acc[s].noalias() += DiJt * lam;
  }

  template <typename Q>
  Eigen::Vector3d rate(const Q& q) {
    pinocchio::dIntegrate(model, q, d, Jr, pinocchio::ARG1);
    return Jr.topLeftCorner<3, 3>().partialPivLu().solve(vi.head<3>());
  }

  // (q+, v+, a_1, lambda_1) of one RK4 step of length dt (s) under tau held over it
  py::tuple step(VecRef q, VecRef v, VecRef tau, double dt) {
    if (q.size() != model.nq || v.size() != model.nv || tau.size() != B.cols())
      throw std::invalid_argument("q, v, tau must have sizes nq = " + std::to_string(model.nq) + ", nv = " +
                                  std::to_string(model.nv) + ", r = " + std::to_string(B.cols()));
    const double h = 0.5 * dt, cs[3] = {h, h, dt}, ws[3] = {2.0, 2.0, 1.0};
    f.noalias() = B * tau;
    accel(q, v, 0);
    VectorXd lam1 = lam;
    Eigen::Vector3d k = lie ? Eigen::Vector3d(v.head<3>()) : Eigen::Vector3d::Zero(), ksum = k;
    vp = v;
    for (int s = 0; s < 3; ++s) {
      const double c = cs[s];
      d = c * vp;
      if (lie) d.head<3>() = c * k;
      vi = v + c * acc[s];
      pinocchio::integrate(model, q, d, qi);
      accel(qi, vi, s + 1);
      if (lie) {
        k = rate(q);
        ksum += ws[s] * k;
      }
      vp = vi;
    }
    delta = dt * v + dt * dt / 6.0 * (acc[0] + acc[1] + acc[2]);
    if (lie) delta.head<3>() = dt / 6.0 * ksum;
    VectorXd v_new = v + dt / 6.0 * (acc[0] + 2.0 * acc[1] + 2.0 * acc[2] + acc[3]);
    VectorXd q_new(model.nq);
    pinocchio::integrate(model, q, delta, q_new);
    return py::make_tuple(std::move(q_new), std::move(v_new), VectorXd(acc[0]), std::move(lam1));
  }
};

PYBIND11_MODULE(_rk4_kernel, m) {
  m.doc() = "The compiled RK4 step of ConstrainedPlant, constant J or steered (nonholo_pin.sim.compiled_step).";
  m.attr("source_sha256") = NONHOLO_PIN_KERNEL_SOURCE;
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  py::class_<ConstantJacobianRk4>(m, "ConstantJacobianRk4")
      .def(py::init([](const py::tuple& description, const MatrixXd& B, const MatrixXd& J, double kb, bool lie) {
             return ConstantJacobianRk4(nonholo_pin::from_tuple(description), B, J, kb, lie);
           }),
           py::arg("description"), py::arg("B"), py::arg("J"), py::arg("baumgarte"), py::arg("lie"))
      .def_property_readonly("nq", [](const ConstantJacobianRk4& s) { return s.model.nq; })
      .def_property_readonly("nv", [](const ConstantJacobianRk4& s) { return s.model.nv; })
      .def("set_steered", &ConstantJacobianRk4::set_steered)
      .def("step", &ConstantJacobianRk4::step, py::arg("q"), py::arg("v"), py::arg("tau"), py::arg("dt"));
}
