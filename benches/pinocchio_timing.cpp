// Times Pinocchio on URDF files, the way benches/compare.rs times loopdyn: for each algorithm,
// R batches of N calls on one fixed state, the median batch /N. Output lines:
// "<model> <algorithm> <ns per call>". Built twice by compare_pinocchio.sh: against the `pin`
// wheel's compiled library (reading URDF files), and header-only with -march=native
// (PINOCCHIO_FROM_DUMP: reading benches/pinocchio_dump.py's text of the same models, so that
// nothing of the differently aligned wheel library is linked).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#ifdef PINOCCHIO_FROM_DUMP
#include <fstream>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include <pinocchio/multibody.hpp>
#else
#include <pinocchio/parsers/urdf.hpp>
#endif

// BATCHES (environment, default 15): benches/compare_pinocchio.sh runs one batch per cell and
// alternates the programs every run.
static int batches_from_env() {
  const char* b = std::getenv("BATCHES");
  int n = b ? std::atoi(b) : 15;
  return n > 0 ? n : 15;
}

template <class F> double time_ns(F f, int batches = batches_from_env(), int calls = 2000) {
  std::vector<double> t;
  for (int b = 0; b < batches; ++b) {
    auto s = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; ++i) f();
    auto e = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double, std::nano>(e - s).count() / calls);
  }
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

#ifdef PINOCCHIO_FROM_DUMP
void build_from_dump(const char* path, pinocchio::Model& model) {
  using namespace pinocchio;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream f(line);
    double parent, a[3], r[9], p[3], m, c[3], ii[6];
    std::string kind;
    f >> parent >> kind >> a[0] >> a[1] >> a[2];
    for (double& v : r) f >> v;
    for (double& v : p) f >> v;
    f >> m >> c[0] >> c[1] >> c[2];
    for (double& v : ii) f >> v;
    if (!f) throw std::runtime_error("bad line in " + std::string(path) + ": " + line);
    Eigen::Matrix3d rot;
    rot << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    const SE3 x(rot, Eigen::Vector3d(p[0], p[1], p[2]));
    const Eigen::Vector3d axis(a[0], a[1], a[2]);
    const auto id = static_cast<JointIndex>(parent);
    const std::string name = "j" + std::to_string(model.njoints);
    JointIndex j;
    if (kind == "JointModelRX") j = model.addJoint(id, JointModelRX(), x, name);
    else if (kind == "JointModelRY") j = model.addJoint(id, JointModelRY(), x, name);
    else if (kind == "JointModelRZ") j = model.addJoint(id, JointModelRZ(), x, name);
    else if (kind == "JointModelRUBX") j = model.addJoint(id, JointModelRUBX(), x, name);
    else if (kind == "JointModelRUBY") j = model.addJoint(id, JointModelRUBY(), x, name);
    else if (kind == "JointModelRUBZ") j = model.addJoint(id, JointModelRUBZ(), x, name);
    else if (kind == "JointModelPX") j = model.addJoint(id, JointModelPX(), x, name);
    else if (kind == "JointModelPY") j = model.addJoint(id, JointModelPY(), x, name);
    else if (kind == "JointModelPZ") j = model.addJoint(id, JointModelPZ(), x, name);
    else if (kind == "JointModelRevoluteUnaligned") j = model.addJoint(id, JointModelRevoluteUnaligned(axis), x, name);
    else if (kind == "JointModelRevoluteUnboundedUnaligned") j = model.addJoint(id, JointModelRevoluteUnboundedUnaligned(axis), x, name);
    else if (kind == "JointModelPrismaticUnaligned") j = model.addJoint(id, JointModelPrismaticUnaligned(axis), x, name);
    else throw std::runtime_error("joint type " + kind + " not handled");
    Eigen::Matrix3d inertia;
    inertia << ii[0], ii[1], ii[3], ii[1], ii[2], ii[4], ii[3], ii[4], ii[5];
    model.appendBodyToJoint(j, Inertia(m, Eigen::Vector3d(c[0], c[1], c[2]), inertia), SE3::Identity());
  }
}
#endif

int main(int argc, char** argv) {
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string name = argv[k];
    pinocchio::Model model;
#ifdef PINOCCHIO_FROM_DUMP
    build_from_dump(argv[k + 1], model);
#else
    pinocchio::urdf::buildModel(argv[k + 1], model);
#endif
    pinocchio::Data data(model);
    Eigen::VectorXd v0(model.nv), v(model.nv), a(model.nv);
    for (int i = 0; i < model.nv; ++i) {
      v0[i] = std::sin(0.37 * (i + 1) * 1.0);
      v[i] = std::sin(0.37 * (i + 1) * 2.0);
      a[i] = std::sin(0.37 * (i + 1) * 3.0);
    }
    const Eigen::VectorXd q = pinocchio::integrate(model, pinocchio::neutral(model), v0);
    // Both builds must hold the same model: the script compares this line between them.
    std::printf("%s check %.12e\n", name.c_str(), pinocchio::rnea(model, data, q, v, a).sum());
    std::printf("%s rnea %.1f\n", name.c_str(), time_ns([&] { pinocchio::rnea(model, data, q, v, a); }));
    std::printf("%s crba %.1f\n", name.c_str(), time_ns([&] { pinocchio::crba(model, data, q); }));
    std::printf("%s regressor %.1f\n", name.c_str(), time_ns([&] { pinocchio::computeJointTorqueRegressor(model, data, q, v, a); }));
    std::printf("%s rnea_derivatives %.1f\n", name.c_str(), time_ns([&] { pinocchio::computeRNEADerivatives(model, data, q, v, a); }));
  }
  return 0;
}
