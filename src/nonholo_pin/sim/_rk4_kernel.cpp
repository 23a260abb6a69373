// The compiled RK4 step of ConstrainedPlant for a constant constraint Jacobian (sim/compiled_step.py loads
// it; hatch_build.py compiles it at install time, header-only against Pinocchio, Eigen and pybind11, so the
// module links no Pinocchio library and does not depend on the installed pin's version).
//
// Why compiled: ConstrainedPlant._rk4_constant spends most of its time in Python's small calls between
// Pinocchio's (docs/performance.md); this is its arithmetic in one call. The model is rebuilt here from the
// Python model's description (model/_rebuilt_model.hpp).
//
// Stage solve: D a + h = B tau + J^T lambda, J a + gamma = 0, gamma = k_b J v (constant J: no drift), by the
// tree-structured Cholesky factor of D (pinocchio::cholesky, O(nv) solves) and the Schur complement
// J D^-1 J^T (docs/simulation.md). The planar root's stage rates k = Jr(delta)^-1 v use
// pinocchio::dIntegrate, as ConstrainedPlant.rk4_step_reference does.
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

  ConstantJacobianRk4(const nonholo_pin::ModelDescription& desc, const MatrixXd& B_, const MatrixXd& J_, double kb,
                      bool lie_)
      : model(nonholo_pin::build_model(desc)), B(B_), J(J_), lie(lie_) {
    if (lie && (desc.types.empty() || desc.types[0] != "planar"))
      throw std::invalid_argument("a Lie-group root must be the planar joint 1");
    if (B.rows() != model.nv || J.cols() != model.nv)
      throw std::invalid_argument("B and J must have nv = " + std::to_string(model.nv) + " rows/columns");
    data = pinocchio::Data(model);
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

  // acc[s] at (q, v) under the generalized force f; the multipliers are left in lam
  template <typename Q, typename V>
  void accel(const Q& q, const V& v, int s) {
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
    jr.noalias() += kbJ * v;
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
  m.doc() = "The compiled constant-J RK4 step of ConstrainedPlant (nonholo_pin.sim.compiled_step).";
  m.attr("source_sha256") = NONHOLO_PIN_KERNEL_SOURCE;
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  py::class_<ConstantJacobianRk4>(m, "ConstantJacobianRk4")
      .def(py::init([](const py::tuple& description, const MatrixXd& B, const MatrixXd& J, double kb, bool lie) {
             return ConstantJacobianRk4(nonholo_pin::from_tuple(description), B, J, kb, lie);
           }),
           py::arg("description"), py::arg("B"), py::arg("J"), py::arg("baumgarte"), py::arg("lie"))
      .def_property_readonly("nq", [](const ConstantJacobianRk4& s) { return s.model.nq; })
      .def_property_readonly("nv", [](const ConstantJacobianRk4& s) { return s.model.nv; })
      .def("step", &ConstantJacobianRk4::step, py::arg("q"), py::arg("v"), py::arg("tau"), py::arg("dt"));
}
