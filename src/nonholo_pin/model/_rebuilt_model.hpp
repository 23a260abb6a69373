// The Pinocchio model of a compiled kernel, rebuilt from the Python model's description
// (nonholo_pin.model.kernels.model_arguments): joints, placements, inertias, armature and gravity.
//
// Why rebuilt: the kernels are header-only against Pinocchio (hatch_build.py), so nothing of the Python
// model's C++ objects crosses the module boundary and no Pinocchio library is linked.
#pragma once

#include <pinocchio/config.hpp>  // PINOCCHIO_VERSION: the headers the kernel is built on
#include <pinocchio/multibody.hpp>
#include <pybind11/pybind11.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <stdexcept>
#include <string>
#include <vector>

// the sha256 of the kernel's source and this header, stamped by hatch_build.py (the stale check)
#ifndef NONHOLO_PIN_KERNEL_SOURCE
#define NONHOLO_PIN_KERNEL_SOURCE "unknown"
#endif

namespace py = pybind11;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using VecRef = Eigen::Ref<const VectorXd>;

namespace nonholo_pin {

// joints in model order after the universe: type (the names below), parent, placement (4x4), axis
// (unaligned joints), and the joint's inertia (mass kg, lever m, rotational inertia kg m^2 about the COM)
struct ModelDescription {
  std::vector<std::string> types;
  std::vector<int> parents;
  std::vector<Eigen::Matrix4d> placements;
  std::vector<Eigen::Vector3d> axes;
  std::vector<double> masses;
  std::vector<Eigen::Vector3d> levers;
  std::vector<Eigen::Matrix3d> inertias;
  Eigen::VectorXd armature;
  Eigen::Vector3d gravity;
};

inline pinocchio::JointIndex add_joint(pinocchio::Model& model, const std::string& type, int parent,
                                       const pinocchio::SE3& M, const Eigen::Vector3d& axis,
                                       const std::string& name) {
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
  if (type == "revolute_unbounded_unaligned")  // a continuous joint about -x, -y, -z or any other axis
    return model.addJoint(parent, JointModelRevoluteUnboundedUnaligned(axis), M, name);
  throw std::invalid_argument("joint type '" + type + "' is not in the compiled kernels");
}

inline pinocchio::Model build_model(const ModelDescription& d) {
  const size_t n = d.types.size();
  if (d.parents.size() != n || d.placements.size() != n || d.axes.size() != n || d.masses.size() != n ||
      d.levers.size() != n || d.inertias.size() != n)
    throw std::invalid_argument("the model description's lists must all have one entry per joint");
  pinocchio::Model model;
  for (size_t i = 0; i < n; ++i) {
    const pinocchio::SE3 M(Eigen::Matrix3d(d.placements[i].topLeftCorner<3, 3>()),
                           Eigen::Vector3d(d.placements[i].topRightCorner<3, 1>()));
    const auto id = add_joint(model, d.types[i], d.parents[i], M, d.axes[i], "j" + std::to_string(i + 1));
    model.appendBodyToJoint(id, pinocchio::Inertia(d.masses[i], d.levers[i], d.inertias[i]),
                            pinocchio::SE3::Identity());
  }
  if (d.armature.size() != model.nv)
    throw std::invalid_argument("armature must have nv = " + std::to_string(model.nv) + " entries");
  model.armature = d.armature;
  model.gravity.linear(d.gravity);
  return model;
}

// the description as nonholo_pin.model.kernels.model_arguments gives it: a tuple in the field order above
inline ModelDescription from_tuple(const pybind11::tuple& t) {
  if (t.size() != 9) throw std::invalid_argument("a model description is a tuple of 9 entries");
  return {t[0].cast<std::vector<std::string>>(), t[1].cast<std::vector<int>>(),
          t[2].cast<std::vector<Eigen::Matrix4d>>(), t[3].cast<std::vector<Eigen::Vector3d>>(),
          t[4].cast<std::vector<double>>(), t[5].cast<std::vector<Eigen::Vector3d>>(),
          t[6].cast<std::vector<Eigen::Matrix3d>>(), t[7].cast<Eigen::VectorXd>(), t[8].cast<Eigen::Vector3d>()};
}

}  // namespace nonholo_pin
