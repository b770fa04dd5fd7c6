// RBDL-ORB's side of benches/compare_closed.sh: closed-chain inverse dynamics by
// InverseDynamicsConstraints (the loop constraints' multipliers and the actuated torques, given
// the full consistent state), timed as benches/closed.rs times loopdyn (BATCHES batches,
// default 15, of 2000 calls over the same 1000 samples, median batch).
// usage: rbdl_timing NAME MODEL STATES [NAME MODEL STATES ...]
//   MODEL: benches/rbdl_dump.py's text of the URDF; STATES: benches/closed.rs's samples (the
//   full q, q̇, q̈ loopdyn solved, and its τ_c).
// Prints "<model> tau_c <ns per call>", "<model> check <Σ τ_c>", "<model> maxdiff <largest
// |τ_c − loopdyn's τ_c|>", "<model> scale <largest |τ_c|>" over the samples, and "<model> rows
// <independent constraint rows>".
#include <rbdl/rbdl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace RigidBodyDynamics;
using namespace RigidBodyDynamics::Math;

static int batches() {
  const char *b = std::getenv("BATCHES");
  int n = b ? std::atoi(b) : 0;
  return n > 0 ? n : 15;
}

static void die(const std::string &why) {
  std::cerr << "rbdl_timing: " << why << "\n";
  std::exit(1);
}

static Matrix3d mat3(std::istream &in) {
  Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) in >> m(i, j);
  return m;
}

static Vector3d vec3(std::istream &in) {
  Vector3d v;
  in >> v[0] >> v[1] >> v[2];
  return v;
}

struct Row {
  unsigned pred, succ;
  Vector3d p_pred, p_succ;
  SpatialVector axis;  // [ω; v], in the predecessor body's coordinates
};

// Two unit vectors that complete `a` to an orthonormal basis.
static void normals(const Vector3d &a, Vector3d &u, Vector3d &w) {
  Vector3d t = std::abs(a[0]) < 0.9 ? Vector3d(1, 0, 0) : Vector3d(0, 1, 0);
  u = a.cross(t).normalized();
  w = a.cross(u).normalized();
}

static ConstraintSet constraints(Model &model, const std::vector<Row> &rows) {
  ConstraintSet cs;
  for (const Row &r : rows) {
    cs.AddLoopConstraint(r.pred, r.succ, SpatialTransform(Matrix3d::Identity(), r.p_pred),
                         SpatialTransform(Matrix3d::Identity(), r.p_succ), r.axis, false, 0.1,
                         "loop");  // a name: RBDL makes a std::string of it
  }
  cs.Bind(model);
  return cs;
}

int main(int argc, char **argv) {
  if (argc < 4 || (argc - 1) % 3 != 0) die("usage: rbdl_timing NAME MODEL STATES [...]");
  for (int c = 1; c < argc; c += 3) {
    std::string name = argv[c];
    Model model;
    std::map<std::string, unsigned> body;  // link → RBDL body id
    std::map<std::string, unsigned> dof;   // joint → q index
    std::vector<Row> rows;
    std::ifstream mf(argv[c + 1]);
    if (!mf) die(std::string("cannot read ") + argv[c + 1]);
    std::string line;
    while (std::getline(mf, line)) {
      std::istringstream in(line);
      std::string kind;
      in >> kind;
      if (kind == "body") {
        std::string joint, link, parent, type;
        in >> joint >> link >> parent >> type;
        Matrix3d R = mat3(in);
        Vector3d p = vec3(in), axis = vec3(in);
        double mass;
        in >> mass;
        Vector3d com = vec3(in);
        Matrix3d I = mat3(in);
        if (!in) die("malformed body line: " + line);
        // The first body's parent is the root link, RBDL's body 0.
        if (body.empty()) body[parent] = 0;
        if (!body.count(parent)) die("body " + link + ": its parent " + parent + " comes later");
        unsigned pid = body[parent];
        Joint j = type == "revolute"    ? Joint(SpatialVector(axis[0], axis[1], axis[2], 0, 0, 0))
                  : type == "prismatic" ? Joint(SpatialVector(0, 0, 0, axis[0], axis[1], axis[2]))
                                        : Joint(JointTypeFixed);
        // RBDL's joint frame maps parent coordinates to child coordinates: Rᵀ.
        unsigned id = model.AddBody(pid, SpatialTransform(R.transpose(), p), j,
                                    Body(mass, com, I), link);
        body[link] = id;
        if (type != "fixed") dof[joint] = model.mJoints[id].q_index;
      } else if (kind == "loop") {
        std::string lname, type, a, b;
        in >> lname >> type >> a;
        Matrix3d Ra = mat3(in);
        Vector3d pa = vec3(in);
        in >> b;
        Matrix3d Rb = mat3(in);
        Vector3d pb = vec3(in), axis = vec3(in);
        if (!in) die("malformed loop line: " + line);
        if (!body.count(a) || !body.count(b)) die("loop " + lname + ": unknown link");
        Vector3d ax = Ra * axis, u, w;
        normals(ax, u, w);
        std::vector<SpatialVector> axes;
        auto rot = [&](const Vector3d &d) { axes.push_back(SpatialVector(d[0], d[1], d[2], 0, 0, 0)); };
        auto tra = [&](const Vector3d &d) { axes.push_back(SpatialVector(0, 0, 0, d[0], d[1], d[2])); };
        // The cut joint's constrained directions, in the predecessor's coordinates.
        if (type == "revolute") { tra({1, 0, 0}); tra({0, 1, 0}); tra({0, 0, 1}); rot(u); rot(w); }
        else if (type == "prismatic") { rot({1, 0, 0}); rot({0, 1, 0}); rot({0, 0, 1}); tra(u); tra(w); }
        else if (type == "spherical") { tra({1, 0, 0}); tra({0, 1, 0}); tra({0, 0, 1}); }
        else if (type == "fixed") { rot({1, 0, 0}); rot({0, 1, 0}); rot({0, 0, 1}); tra({1, 0, 0}); tra({0, 1, 0}); tra({0, 0, 1}); }
        else die("loop " + lname + ": type " + type);
        for (auto &s : axes) rows.push_back({body[a], body[b], pa, pb, s});
      } else if (!kind.empty()) {
        die("unknown line: " + line);
      }
    }
    // The samples, into RBDL's joint order.
    std::ifstream sf(argv[c + 2]);
    if (!sf) die(std::string("cannot read ") + argv[c + 2]);
    std::vector<unsigned> order, actuated;
    std::vector<VectorNd> Q, QD, QDD;
    std::vector<std::vector<double>> tau_ref;
    const unsigned n = model.dof_count;
    while (std::getline(sf, line)) {
      std::istringstream in(line);
      std::string kind, s;
      in >> kind;
      if (kind == "joints") {
        while (in >> s) {
          if (!dof.count(s)) die("joint " + s + " is not in the model");
          order.push_back(dof[s]);
        }
        if (order.size() != n) die("the samples' joints are not the model's");
      } else if (kind == "actuated") {
        while (in >> s) actuated.push_back(dof.at(s));
      } else if (kind == "gravity") {
        model.gravity = vec3(in);
      } else if (kind == "sample") {
        VectorNd q(n), qd(n), qdd(n);
        for (VectorNd *v : {&q, &qd, &qdd})
          for (unsigned i = 0; i < n; ++i) in >> (*v)[order[i]];
        std::vector<double> t(actuated.size());
        for (double &x : t) in >> x;
        if (!in) die("malformed sample");
        Q.push_back(q), QD.push_back(qd), QDD.push_back(qdd), tau_ref.push_back(t);
      }
    }
    if (Q.empty()) die("no samples");
    // Only independent constraint rows (a planar loop's out-of-plane rows vanish): RBDL's best
    // case. A constraint set may not have more rows than the model has joints, so G is
    // stacked a row at a time.
    MatrixNd G = MatrixNd::Zero(rows.size(), n);
    for (size_t i = 0; i < rows.size(); ++i) {
      ConstraintSet one = constraints(model, {rows[i]});
      MatrixNd g = MatrixNd::Zero(1, n);
      CalcConstraintsJacobian(model, Q[0], one, g);
      G.row(i) = g.row(0);
    }
    Eigen::ColPivHouseholderQR<MatrixNd> qr(G.transpose());
    qr.setThreshold(1e-10);
    std::vector<Row> kept;
    for (int i = 0; i < int(qr.rank()); ++i) kept.push_back(rows[qr.colsPermutation().indices()[i]]);
    ConstraintSet cs = constraints(model, kept);
    std::vector<bool> map(n, false);
    for (unsigned a : actuated) map[a] = true;
    cs.SetActuationMap(model, map);
    if (!isConstrainedSystemFullyActuated(model, Q[0], QD[0], cs))
      die(name + ": RBDL finds the constrained system not fully actuated");
    VectorNd qdd_out = VectorNd::Zero(n), tau = VectorNd::Zero(n);
    double check = 0, maxdiff = 0, scale = 0;
    for (size_t k = 0; k < Q.size(); ++k) {
      InverseDynamicsConstraints(model, Q[k], QD[k], QDD[k], cs, qdd_out, tau);
      for (size_t i = 0; i < actuated.size(); ++i) {
        check += tau[actuated[i]];
        double d = std::abs(tau[actuated[i]] - tau_ref[k][i]);
        if (!(d <= maxdiff)) maxdiff = d;  // a NaN is the largest difference
        scale = std::max(scale, std::abs(tau_ref[k][i]));
      }
    }
    std::vector<double> t;
    size_t k = 0;
    for (int b = 0; b < batches(); ++b) {
      auto s = std::chrono::steady_clock::now();
      for (int i = 0; i < 2000; ++i) {
        InverseDynamicsConstraints(model, Q[k], QD[k], QDD[k], cs, qdd_out, tau);
        k = (k + 1) % Q.size();
      }
      t.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - s).count() / 2000);
    }
    std::sort(t.begin(), t.end());
    std::printf("%s tau_c %.1f\n%s check %.12e\n%s maxdiff %.3e\n%s scale %.3e\n%s rows %zu\n",
                name.c_str(), t[t.size() / 2], name.c_str(), check, name.c_str(), maxdiff,
                name.c_str(), scale, name.c_str(), kept.size());
  }
  return 0;
}
