//! `loopdyn terms`: the open tree's dynamic terms at one state, as JSON.

use std::path::Path;

use nalgebra::DMatrix;
use serde_json::json;

use super::{Error, Result, emit, load};
use crate::dynamics::{
    RneaDerivatives, Workspace, bias_and_gravity, crba, regressor, rnea, rnea_derivatives,
};
use crate::spatial::N_INERTIAL;

pub(super) fn terms(
    path: &Path,
    q: &[f64],
    dq: &[f64],
    ddq: &[f64],
    gravity: Option<Vec<f64>>,
) -> Result<()> {
    let p = load(path, gravity)?;
    let (d, m) = (p.description(), p.model());
    let n = m.n();
    for (name, v) in [("--q", q), ("--dq", dq), ("--ddq", ddq)] {
        if v.len() != n {
            return Err(Error::Argument(format!(
                "{name} has {} values; the tree has {n} joints ({})",
                v.len(),
                m.joint_names().join(", ")
            )));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(Error::Argument(format!("{name} has a non-finite value")));
        }
    }
    let mut ws = Workspace::new(m);
    let mut tau = vec![0.0; n];
    rnea(m, &mut ws, q, dq, ddq, &m.gravity, &mut tau);
    let mut dm = DMatrix::zeros(n, n);
    crba(m, &mut ws, q, &mut dm);
    let (mut c, mut g) = (vec![0.0; n], vec![0.0; n]);
    bias_and_gravity(m, &mut ws, q, dq, &mut c, &mut g);
    let mut y = DMatrix::zeros(n, N_INERTIAL * n);
    regressor(m, &mut ws, q, dq, ddq, &m.gravity, &mut y);
    let mut der = RneaDerivatives::new(n);
    rnea_derivatives(m, &mut ws, q, dq, ddq, &m.gravity, &mut der);
    let rows = |a: &DMatrix<f64>| {
        (0..a.nrows())
            .map(|i| a.row(i).iter().copied().collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let columns: Vec<String> = (1..=n)
        .flat_map(|i| {
            let link = d.links[d.joints[m.topology.joint[i]].child].name.clone();
            [
                "m", "hx", "hy", "hz", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
            ]
            .map(move |k| format!("{link}/{k}"))
        })
        .collect();
    let all = tau
        .iter()
        .chain(&c)
        .chain(&g)
        .chain(dm.iter())
        .chain(y.iter())
        .chain(der.dtau_dq.iter())
        .chain(der.dtau_dqd.iter());
    if let Some(v) = all.into_iter().find(|v| !v.is_finite()) {
        return Err(Error::Argument(format!(
            "the terms at this state are not finite ({v}): the inputs are finite, but too large for them"
        )));
    }
    let out = json!({
        "joints": m.joint_names(),
        "tau": tau, "D": rows(&dm), "C": c, "G": g,
        "regressor": rows(&y),
        "dtau_dq": rows(&der.dtau_dq), "dtau_ddq": rows(&der.dtau_dqd), "regressor_columns": columns,
        "inertial_parameters": (1..=n).flat_map(|i| m.inertial_parameters(i)).collect::<Vec<f64>>(),
    });
    emit(&(serde_json::to_string(&out).expect("JSON of plain values") + "\n"));
    Ok(())
}
