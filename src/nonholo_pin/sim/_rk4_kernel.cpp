// The compiled RK4 step of ConstrainedPlant for a constant constraint Jacobian (sim/compiled_step.py loads
// it; hatch_build.py compiles it at install time, header-only against Pinocchio, Eigen and pybind11, so the
// module links no Pinocchio library and does not depend on the installed pin's version).
//
// Why compiled: ConstrainedPlant._rk4_constant spends most of its time in Python's small calls between
// Pinocchio's (DESIGN.md section 8); this is its arithmetic in one call. The model is rebuilt here from the
// Python model's joints, placements, inertias, armature and gravity, so nothing of Pinocchio's C++ objects
// crosses the module boundary.
//
// Stage solve: D a + h = B tau + J^T lambda, J a + gamma = 0, gamma = k_b J v (constant J: no drift), by the
// tree-structured Cholesky factor of D (pinocchio::cholesky, O(nv) solves) and the Schur complement
// J D^-1 J^T (DESIGN.md section 6). The planar root's stage rates k = Jr(delta)^-1 v use
// pinocchio::dIntegrate, as ConstrainedPlant.rk4_step_reference does.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pybind11/pybind11.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <stdexcept>
#include <string>
#include <vector>

#ifndef NONHOLO_PIN_KERNEL_SOURCE
#define NONHOLO_PIN_KERNEL_SOURCE "unknown"
#endif

namespace py = pybind11;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using VecRef = Eigen::Ref<const VectorXd>;

namespace {

pinocchio::JointIndex add_joint(pinocchio::Model& model, const std::string& type, int parent,
                                const pinocchio::SE3& M, const Eigen::Vector3d& axis, const std::string& name) {
  using namespace pinocchio;
  if (type == "planar") return model.addJoint(parent, JointModelPlanar(), M, name);
  if (type == "rx") return model.addJoint(parent, JointModelRX(), M, name);
  if (type == "ry") return model.addJoint(parent, JointModelRY(), M, name);
  if (type == "rz") return model.addJoint(parent, JointModelRZ(), M, name);
  if (type == "rubx") return model.addJoint(parent, JointModelRUBX(), M, name);
  if (type == "ruby") return model.addJoint(parent, JointModelRUBY(), M, name);
  if (type == "rubz") return model.addJoint(parent, JointModelRUBZ(), M, name);
  if (type == "px") return model.addJoint(parent, JointModelPX(), M, name);
  if (type == "py") return model.addJoint(parent, JointModelPY(), M, name);
  if (type == "pz") return model.addJoint(parent, JointModelPZ(), M, name);
  if (type == "revolute_unaligned") return model.addJoint(parent, JointModelRevoluteUnaligned(axis), M, name);
  if (type == "prismatic_unaligned") return model.addJoint(parent, JointModelPrismaticUnaligned(axis), M, name);
  throw std::invalid_argument("joint type '" + type + "' is not in the compiled step");
}

}  // namespace

struct ConstantJacobianRk4 {
  pinocchio::Model model;
  pinocchio::Data data;
  MatrixXd B, J, kbJ, DiJt, S, Jr;
  // work vectors, allocated once: a step allocates only the four arrays it returns
  VectorXd f, r, lam, jr, acc[4], qi, d, vp, vi, delta;
  Eigen::LLT<MatrixXd> llt_S;
  bool lie;

  // joints in model order after the universe: type (add_joint's names), parent, placement (4x4), axis
  // (unaligned joints), and the joint's inertia (mass kg, lever m, rotational inertia kg m^2 about the COM)
  ConstantJacobianRk4(const std::vector<std::string>& types, const std::vector<int>& parents,
                      const std::vector<Eigen::Matrix4d>& placements, const std::vector<Eigen::Vector3d>& axes,
                      const std::vector<double>& masses, const std::vector<Eigen::Vector3d>& levers,
                      const std::vector<Eigen::Matrix3d>& inertias, const VectorXd& armature,
                      const Eigen::Vector3d& gravity, const MatrixXd& B_, const MatrixXd& J_, double kb, bool lie_)
      : B(B_), J(J_), lie(lie_) {
    for (size_t i = 0; i < types.size(); ++i) {
      const pinocchio::SE3 M(Eigen::Matrix3d(placements[i].topLeftCorner<3, 3>()),
                             Eigen::Vector3d(placements[i].topRightCorner<3, 1>()));
      const auto id = add_joint(model, types[i], parents[i], M, axes[i], "j" + std::to_string(i + 1));
      model.appendBodyToJoint(id, pinocchio::Inertia(masses[i], levers[i], inertias[i]), pinocchio::SE3::Identity());
    }
    if (lie && (types.empty() || types[0] != "planar"))
      throw std::invalid_argument("a Lie-group root must be the planar joint 1");
    if (armature.size() != model.nv || B.rows() != model.nv || J.cols() != model.nv)
      throw std::invalid_argument("armature, B and J must have nv = " + std::to_string(model.nv) + " rows/columns");
    model.armature = armature;
    model.gravity.linear(gravity);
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
  py::class_<ConstantJacobianRk4>(m, "ConstantJacobianRk4")
      .def(py::init<const std::vector<std::string>&, const std::vector<int>&, const std::vector<Eigen::Matrix4d>&,
                    const std::vector<Eigen::Vector3d>&, const std::vector<double>&,
                    const std::vector<Eigen::Vector3d>&, const std::vector<Eigen::Matrix3d>&, const VectorXd&,
                    const Eigen::Vector3d&, const MatrixXd&, const MatrixXd&, double, bool>())
      .def_property_readonly("nq", [](const ConstantJacobianRk4& s) { return s.model.nq; })
      .def_property_readonly("nv", [](const ConstantJacobianRk4& s) { return s.model.nv; })
      .def("step", &ConstantJacobianRk4::step, py::arg("q"), py::arg("v"), py::arg("tau"), py::arg("dt"));
}
