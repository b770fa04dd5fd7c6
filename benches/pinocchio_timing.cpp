// Times Pinocchio (the `pin` wheel's library) on URDF files, the way benches/compare.rs times
// loopdyn: for each algorithm, R batches of N calls on one fixed state, the median batch /N.
// Output lines: "<model> <algorithm> <ns per call>". Built and run by compare_pinocchio.sh.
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
#include <pinocchio/parsers/urdf.hpp>

template <class F> double time_ns(F f, int batches = 15, int calls = 2000) {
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

int main(int argc, char** argv) {
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string name = argv[k];
    pinocchio::Model model;
    pinocchio::urdf::buildModel(argv[k + 1], model);
    pinocchio::Data data(model);
    Eigen::VectorXd v0(model.nv), v(model.nv), a(model.nv);
    for (int i = 0; i < model.nv; ++i) {
      v0[i] = std::sin(0.37 * (i + 1) * 1.0);
      v[i] = std::sin(0.37 * (i + 1) * 2.0);
      a[i] = std::sin(0.37 * (i + 1) * 3.0);
    }
    const Eigen::VectorXd q = pinocchio::integrate(model, pinocchio::neutral(model), v0);
    std::printf("%s rnea %.1f\n", name.c_str(), time_ns([&] { pinocchio::rnea(model, data, q, v, a); }));
    std::printf("%s crba %.1f\n", name.c_str(), time_ns([&] { pinocchio::crba(model, data, q); }));
    std::printf("%s regressor %.1f\n", name.c_str(), time_ns([&] { pinocchio::computeJointTorqueRegressor(model, data, q, v, a); }));
    std::printf("%s rnea_derivatives %.1f\n", name.c_str(), time_ns([&] { pinocchio::computeRNEADerivatives(model, data, q, v, a); }));
  }
  return 0;
}
