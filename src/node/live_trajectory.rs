//! Trajectory sensitivity σ integrated along the incoming stream (eq. 13, live), as messages.

use std::sync::Arc;

use super::messages::{Header, JointState};
use crate::pipeline::Pipeline;
use crate::sensitivity::{Integration, StreamingTrajectory, UnusableParameter};

pub(crate) struct LiveTrajectory {
    sigma: StreamingTrajectory,
    /// One message per parameter: `position` = σ, `velocity` = σ̇ (behind an `Arc`, as the
    /// processor's outputs).
    pub messages: Vec<Arc<JointState>>,
    /// Why σ is not being integrated now (a singular D_c), if so.
    pub suspended: Option<String>,
    /// Samples for which nothing was published because of a suspension.
    pub suspended_samples: u64,
}

impl LiveTrajectory {
    pub fn new(p: &Pipeline, actuated: &[String]) -> Result<Self, UnusableParameter> {
        let na = actuated.len();
        let template = JointState {
            name: actuated.to_vec(),
            position: vec![0.0; na],
            velocity: vec![0.0; na],
            ..Default::default()
        };
        Ok(LiveTrajectory {
            sigma: p.streaming_trajectory(Integration::LIVE)?,
            messages: (0..p.parameters().len())
                .map(|_| Arc::new(template.clone()))
                .collect(),
            suspended: None,
            suspended_samples: 0,
        })
    }

    /// The stream restarted: σ starts again from zero at the next sample.
    pub fn restart(&mut self) {
        self.sigma.restart();
    }

    /// Advances σ to the sample at `header`'s stamp; true when `messages` hold σ for it.
    pub fn step(&mut self, header: &Header, q: &[f64], qd: &[f64], qdd: &[f64]) -> bool {
        match self.sigma.push(header.stamp.seconds(), (q, qd, qdd)) {
            Ok(()) => {
                self.suspended = None;
                let (sigma, dsigma) = (self.sigma.sigma(), self.sigma.dsigma());
                for (k, m) in self.messages.iter_mut().enumerate() {
                    let m = Arc::make_mut(m);
                    m.header.stamp = header.stamp;
                    m.header.frame_id.clone_from(&header.frame_id);
                    for a in 0..m.position.len() {
                        m.position[a] = sigma[(a, k)];
                        m.velocity[a] = dsigma[(a, k)];
                    }
                }
                self.messages
                    .iter()
                    .all(|m| m.position.iter().chain(&m.velocity).all(|v| v.is_finite()))
            }
            Err(e) => {
                self.suspended = Some(e.to_string());
                self.suspended_samples += 1;
                false
            }
        }
    }
}
