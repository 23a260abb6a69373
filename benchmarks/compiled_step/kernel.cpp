// A compiled RK4 step of the constant-J constrained plant (ConstrainedPlant._rk4_constant's arithmetic in
// C++ with Pinocchio and Eigen), to measure what a compiled simulation step would cost when called from
// Python. A measurement, not part of the library: built by build.sh, compared by compare.py.
//
// Stage solve: D a + h = f + J^T lambda, J a + gamma = 0, gamma = k_b J v (constant J: no drift), by
// Pinocchio's sparse (tree-structured) Cholesky factor of D and the Schur complement J D^-1 J^T (DESIGN.md
// section 6). The planar root's
// stage rates use Jr(delta)^-1 from pinocchio::dIntegrate, as rk4_step_reference does.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pybind11/pybind11.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <Eigen/Cholesky>
#include <stdexcept>

namespace py = pybind11;
using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Rk4Step {
  pinocchio::Model model;
  pinocchio::Data data;
  MatrixXd J, kbJ, DiJt, S, Jr;
  VectorXd r, lam;
  Eigen::LLT<MatrixXd> llt_S;
  bool lie;

  // joints in model order after the universe: type ("planar", "rubz", "rz", "pz"), parent, placement (4x4),
  // and the joint's inertia (mass kg, lever m, rotational inertia kg m^2 about the COM); armature (nv,)
  Rk4Step(const std::vector<std::string>& types, const std::vector<int>& parents,
          const std::vector<Eigen::Matrix4d>& placements, const std::vector<double>& masses,
          const std::vector<Eigen::Vector3d>& levers, const std::vector<Eigen::Matrix3d>& inertias,
          const VectorXd& armature, const MatrixXd& J_, double kb)
      : J(J_), lie(!types.empty() && types[0] == "planar") {
    for (size_t i = 0; i < types.size(); ++i) {
      pinocchio::SE3 M(Eigen::Matrix3d(placements[i].topLeftCorner<3, 3>()),
                       Eigen::Vector3d(placements[i].topRightCorner<3, 1>()));
      const std::string name = "j" + std::to_string(i + 1);
      pinocchio::JointIndex id;
      if (types[i] == "planar") id = model.addJoint(parents[i], pinocchio::JointModelPlanar(), M, name);
      else if (types[i] == "rubz") id = model.addJoint(parents[i], pinocchio::JointModelRUBZ(), M, name);
      else if (types[i] == "rz") id = model.addJoint(parents[i], pinocchio::JointModelRZ(), M, name);
      else if (types[i] == "pz") id = model.addJoint(parents[i], pinocchio::JointModelPZ(), M, name);
      else throw std::invalid_argument("joint type " + types[i] + " is not in this measurement's kernel");
      model.appendBodyToJoint(id, pinocchio::Inertia(masses[i], levers[i], inertias[i]), pinocchio::SE3::Identity());
    }
    model.armature = armature;
    data = pinocchio::Data(model);
    kbJ = kb * J;
    Jr.resize(model.nv, model.nv);
  }

  // a at (q, v) under f; the multipliers are left in lam
  VectorXd accel(const VectorXd& q, const VectorXd& v, const VectorXd& f) {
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
    lam = -llt_S.solve(J * r + kbJ * v);
    return r + DiJt * lam;
  }

  Eigen::Vector3d rate(const VectorXd& q, const VectorXd& delta, const VectorXd& v) {
    pinocchio::dIntegrate(model, q, delta, Jr, pinocchio::ARG1);
    return Jr.topLeftCorner<3, 3>().partialPivLu().solve(v.head<3>());
  }

  // (q+, v+, a_1, lambda_1) of one RK4 step of length dt under the generalized force f held over it
  py::tuple step(const VectorXd& q, const VectorXd& v, const VectorXd& f, double dt) {
    const int nv = model.nv;
    const double h = 0.5 * dt, cs[3] = {h, h, dt}, ws[3] = {2.0, 2.0, 1.0};
    VectorXd acc[4], qi(model.nq), d(nv), vp = v;
    acc[0] = accel(q, v, f);
    VectorXd lam1 = lam;
    Eigen::Vector3d k = v.head<3>(), ksum = k;
    for (int s = 0; s < 3; ++s) {
      const double c = cs[s];
      d = c * vp;
      if (lie) d.head<3>() = c * k;
      VectorXd vi = v + c * acc[s];
      pinocchio::integrate(model, q, d, qi);
      acc[s + 1] = accel(qi, vi, f);
      if (lie) {
        k = rate(q, d, vi);
        ksum += ws[s] * k;
      }
      vp = vi;
    }
    VectorXd delta = dt * v + dt * dt / 6.0 * (acc[0] + acc[1] + acc[2]);
    if (lie) delta.head<3>() = dt / 6.0 * ksum;
    VectorXd v_new = v + dt / 6.0 * (acc[0] + 2.0 * acc[1] + 2.0 * acc[2] + acc[3]);
    VectorXd q_new(model.nq);
    pinocchio::integrate(model, q, delta, q_new);
    return py::make_tuple(q_new, v_new, acc[0], lam1);
  }
};

PYBIND11_MODULE(compiled_rk4, m) {
  py::class_<Rk4Step>(m, "Rk4Step")
      .def(py::init<const std::vector<std::string>&, const std::vector<int>&, const std::vector<Eigen::Matrix4d>&,
                    const std::vector<double>&, const std::vector<Eigen::Vector3d>&,
                    const std::vector<Eigen::Matrix3d>&, const VectorXd&, const MatrixXd&, double>())
      .def("step", &Rk4Step::step);
}
