//! The tree algorithms against independent references on loopdyn's robots and on
//! tests/mixed_joints.urdf (every joint form `src/model/joint.rs` treats apart): the closed-form
//! RNEA derivatives against forward-mode dual numbers pushed through the RNEA (exact, a
//! different algorithm), their D (base frame) against the CRBA (link frames) and their τ against
//! the RNEA; the CRBA's columns against RNEA with one unit acceleration. Real robots (UR5,
//! Panda, Talos, ...) are compared with Pinocchio in tests/test_pinocchio.py.

mod common;

use common::{Rng, description};
use loopdyn::dynamics::{
    Convention, RneaDerivatives, Workspace, crba, crba_in, rnea, rnea_derivatives,
};
use loopdyn::model::Model;
use loopdyn::scalar::Dual;
use nalgebra::DMatrix;
use nalgebra::Vector3;

fn close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 1e-10 * want.abs().max(1.0),
        "{what}: {got} vs {want}"
    );
}

const ROBOTS: [&str; 5] = [
    "two_link.urdf",
    "five_link.urdf",
    "four_bar.urdf",
    "palletizer.urdf",
    "mixed_joints.urdf",
];

#[test]
fn crba_columns_are_rnea_of_unit_accelerations() {
    for name in ROBOTS {
        let m = Model::new(&description(name)).unwrap();
        let n = m.n();
        let mut ws = Workspace::new(&m);
        let mut rng = Rng::new(5);
        let (zero, no_gravity) = (vec![0.0; n], Vector3::zeros());
        for _ in 0..4 {
            let q = rng.vec(n, -3.0, 3.0);
            for convention in [Convention::Local, Convention::World] {
                let mut dm = DMatrix::zeros(n, n);
                crba_in(convention, &m, &mut ws, &q, &mut dm);
                let mut col = vec![0.0; n];
                for j in 0..n {
                    let mut e = zero.clone();
                    e[j] = 1.0;
                    rnea(&m, &mut ws, &q, &zero, &e, &no_gravity, &mut col);
                    for i in 0..n {
                        let what = format!("{name} ({convention:?}): D[{i},{j}]");
                        close(dm[(i, j)], col[i], &what);
                    }
                }
            }
        }
    }
}

#[test]
fn rnea_derivatives_match_dual_numbers_and_crba() {
    for name in ROBOTS {
        let d = description(name);
        let m = Model::new(&d).unwrap();
        let md: Model<Dual> = m.cast();
        let n = m.n();
        let mut ws = Workspace::new(&m);
        let mut wsd = Workspace::new(&md);
        let mut out = RneaDerivatives::new(n);
        let mut rng = Rng::new(11);
        for _ in 0..4 {
            let (q, v, a) = (
                rng.vec(n, -3.0, 3.0),
                rng.vec(n, -2.0, 2.0),
                rng.vec(n, -3.0, 3.0),
            );
            rnea_derivatives(&m, &mut ws, &q, &v, &a, m.gravity(), &mut out);
            let mut tau = vec![0.0; n];
            rnea(&m, &mut ws, &q, &v, &a, m.gravity(), &mut tau);
            let mut dm = DMatrix::zeros(n, n);
            crba(&m, &mut ws, &q, &mut dm);
            for i in 0..n {
                close(out.tau[i], tau[i], &format!("{name}: tau[{i}]"));
                for j in 0..n {
                    close(out.d[(i, j)], dm[(i, j)], &format!("{name}: D[{i},{j}]"));
                }
            }
            for j in 0..n {
                for (which, got) in [(0, &out.dtau_dq), (1, &out.dtau_dqd), (2, &out.d)] {
                    let seed = |k: usize, x: &[f64], w: usize| -> Vec<Dual> {
                        (0..n)
                            .map(|i| Dual::new(x[i], if w == k && i == j { 1.0 } else { 0.0 }))
                            .collect()
                    };
                    let (qd, vd, ad) = (seed(0, &q, which), seed(1, &v, which), seed(2, &a, which));
                    let mut td = vec![Dual::default(); n];
                    rnea(&md, &mut wsd, &qd, &vd, &ad, md.gravity(), &mut td);
                    for i in 0..n {
                        close(
                            got[(i, j)],
                            td[i].eps,
                            &format!("{name}: d tau[{i}] / d x{which}[{j}]"),
                        );
                    }
                }
            }
        }
    }
}
