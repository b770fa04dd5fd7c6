//! The hot path — one JointState in, every output message's values out and handed to its
//! publisher, the torque residual and the live trajectory sensitivity included — allocates
//! nothing after start-up (DDS's own serialization buffer aside): a counting global allocator,
//! per thread, proves it.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

use loopdyn::model::{Model, ParamId};
use loopdyn::node::messages::{Header, JointState, Time};
use loopdyn::node::{AccelerationSource, FeedforwardMode};
use loopdyn::node::{Outcome, Processor};
use loopdyn::pipeline::Pipeline;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

fn stream(names: &[&str], n: usize, f: impl Fn(usize, f64) -> f64) -> Vec<JointState> {
    (0..n)
        .map(|k| {
            let t = k as f64 * 1e-3;
            JointState {
                header: Header {
                    stamp: Time::from_nanos(1_000_000_000 + k as i64 * 1_000_000),
                    frame_id: "base".into(),
                },
                name: names.iter().map(|s| s.to_string()).collect(),
                position: (0..names.len()).map(|j| f(j, t)).collect(),
                velocity: (0..names.len())
                    .map(|j| (f(j, t + 1e-6) - f(j, t - 1e-6)) / 2e-6)
                    .collect(),
                // Measured efforts: every sample has a residual too.
                effort: (0..names.len()).map(|j| 10.0 * f(j, t)).collect(),
            }
        })
        .collect()
}

fn check(file: &str, params: &[&str], names: &[&str], source: AccelerationSource) {
    check_with(file, params, names, source, None, None);
}

fn check_with(
    file: &str,
    params: &[&str],
    names: &[&str],
    source: AccelerationSource,
    trajectory: Option<&[f64]>,
    command: Option<FeedforwardMode>,
) {
    let d = common::description(file);
    let ids = ParamId::parse_list(
        &d,
        &params.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap();
    let model = Model::with_gravity(&d, [0.0, 0.0, -9.81]).unwrap();
    let mut p = Processor::new(Pipeline::new(model, &ids).unwrap(), source);
    p.set_trajectory_sensitivity(trajectory.is_some()).unwrap();
    if let Some(mode) = command {
        p.set_feedforward(&[], true, mode).unwrap();
    }
    let msgs = if let Some(base) = trajectory {
        // About `base`, away from singular D_c (where σ is suspended).
        stream(names, 1200, |j, t| {
            base[j] + 0.1 * ((1.0 + j as f64) * t).sin()
        })
    } else {
        stream(names, 1200, |j, t| {
            0.3 + 0.2 * j as f64 + 0.3 * ((1.0 + j as f64) * t).sin()
        })
    };
    for m in &msgs[..200] {
        p.process(m).unwrap();
    }
    let before = allocations();
    let mut published = 0;
    for m in &msgs[200..] {
        if p.process(m).unwrap() == Outcome::Published {
            published += 1;
            // What the node hands each publisher: a clone of the Arc, which DDS drops once it
            // has serialized the message; the next sample then writes in place.
            let traj = p.trajectory_sensitivity().into_iter().flatten();
            let residual = p.residual().expect("efforts give a residual");
            for out in [p.torques(), p.tree_joint_states(), residual]
                .into_iter()
                .chain(p.torque_sensitivity())
                .chain(traj)
            {
                drop(std::hint::black_box(Arc::clone(out)));
            }
            if let Some(c) = p.effort_command() {
                drop(std::hint::black_box(Arc::clone(c)));
            }
        }
    }
    let during = allocations() - before;
    assert_eq!(published, 1000);
    if trajectory.is_some() {
        assert!(
            p.trajectory_sensitivity().is_some(),
            "{file}: σ is published"
        );
        assert_eq!(
            p.trajectory_suspended_samples(),
            0,
            "{file}: σ was suspended"
        );
    }
    assert_eq!(during, 0, "{file}: {during} allocations in 1000 samples");
}

#[test]
fn processing_a_joint_state_allocates_nothing() {
    // The counter sees this thread's allocations.
    let a = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > a);
    drop(v);
    check(
        "five_link.urdf",
        &["link1/mass", "link2/mass", "link3/iyy", "joint3/origin_x"],
        &["joint1", "joint2", "joint4"],
        AccelerationSource::Backward,
    );
    check(
        "five_link_explicit.urdf",
        &["link3/mass"],
        &["joint4", "joint2", "joint1", "extra"],
        AccelerationSource::Central,
    );
    check(
        "palletizer.urdf",
        &["flange/mass", "upper_arm/com_x", "wrist_pitch/origin_x"],
        &["j1_base", "j2_lower_arm", "j3_crank", "j4_flange"],
        AccelerationSource::Backward,
    );
}

#[test]
fn the_live_trajectory_sensitivity_allocates_nothing_either() {
    // The five-link robot away from its flat fold (q2 = q4), affine and explicit (η of a joint
    // origin and ∂τ_c/∂q_a in dual numbers), and the palletizer.
    check_with(
        "five_link.urdf",
        &["link1/mass", "link3/iyy", "joint3/origin_x"],
        &["joint1", "joint2", "joint4"],
        AccelerationSource::Backward,
        Some(&[0.3, 1.2, 0.2]),
        None,
    );
    check_with(
        "five_link_explicit.urdf",
        &["link3/mass", "joint3/origin_x"],
        &["joint4", "joint2", "joint1", "extra"],
        AccelerationSource::Central,
        Some(&[0.2, 1.2, 0.3, 0.0]),
        None,
    );
    check_with(
        "palletizer.urdf",
        &["flange/mass", "upper_arm/com_x", "wrist_pitch/origin_x"],
        &["j1_base", "j2_lower_arm", "j3_crank", "j4_flange"],
        AccelerationSource::Backward,
        Some(&[0.1, 0.05, -0.1, 0.0]),
        None,
    );
}

#[test]
fn the_effort_command_allocates_nothing_either() {
    for mode in [FeedforwardMode::InverseDynamics, FeedforwardMode::Gravity] {
        for (file, names) in [
            ("five_link.urdf", &["joint1", "joint2", "joint4"][..]),
            (
                "palletizer.urdf",
                &["j1_base", "j2_lower_arm", "j3_crank", "j4_flange"][..],
            ),
        ] {
            check_with(
                file,
                &[],
                names,
                AccelerationSource::Backward,
                None,
                Some(mode),
            );
        }
    }
}
