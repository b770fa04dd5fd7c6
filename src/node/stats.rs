//! What the node counts, and its `/diagnostics` message.

use super::messages::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};
use super::processor::{Outcome, PASSIVE_TOLERANCE, Processor, Reject};
use crate::closure::{INEXACT_RESIDUAL, WARN_CONDITION};

const WINDOW: usize = 4096;

/// Counters since start-up, and processing times of the last [`WINDOW`] messages.
#[derive(Clone, Debug)]
pub(crate) struct Stats {
    pub(crate) received: u64,
    pub(crate) published: u64,
    pub(crate) primed: u64,
    pub(crate) rejected: [u64; Reject::ALL.len()],
    /// Messages that arrived before any robot model was loaded.
    pub(crate) rejected_no_model: u64,
    pub(crate) passive_mismatch: u64,
    pub(crate) restarts: u64,
    /// Samples stamped from the future (a jump ahead the next sample did not follow), dropped.
    pub(crate) stamp_outliers: u64,
    /// Largest loop-closure residual of any published sample (m or rad).
    pub(crate) worst_residual: f64,
    /// Largest condition number of the loops' constraint Jacobian of any published sample,
    /// and the samples published past [`WARN_CONDITION`].
    pub(crate) worst_condition: f64,
    pub(crate) near_singular: u64,
    /// Published samples that also had a residual (their message carried efforts).
    pub(crate) residual_published: u64,
    /// Trajectories on `~/trajectory` answered and refused, and the last refusal's reason.
    pub(crate) trajectories_answered: u64,
    pub(crate) trajectories_refused: u64,
    pub(crate) trajectory_refusal: String,
    /// The lifecycle state's label, for a managed node.
    pub(crate) lifecycle_state: Option<&'static str>,
    times_ns: Vec<u64>,
    next: usize,
    scratch: Vec<u64>,
}

impl Default for Stats {
    fn default() -> Self {
        Stats {
            received: 0,
            published: 0,
            primed: 0,
            rejected: [0; Reject::ALL.len()],
            rejected_no_model: 0,
            passive_mismatch: 0,
            restarts: 0,
            stamp_outliers: 0,
            worst_residual: 0.0,
            worst_condition: 0.0,
            near_singular: 0,
            residual_published: 0,
            trajectories_answered: 0,
            trajectories_refused: 0,
            trajectory_refusal: String::new(),
            lifecycle_state: None,
            times_ns: Vec::with_capacity(WINDOW),
            next: 0,
            scratch: Vec::with_capacity(WINDOW),
        }
    }
}

impl Stats {
    /// Counts what one message came to: `result` of [`Processor::process`] on `proc`, which
    /// took `elapsed` (the node and the bag tool).
    pub(crate) fn count(
        &mut self,
        result: &Result<Outcome, Reject>,
        proc: &Processor,
        elapsed: std::time::Duration,
    ) {
        self.received += 1;
        match *result {
            Ok(Outcome::Primed) => self.primed += 1,
            Ok(Outcome::Published) => {
                self.published += 1;
                self.worst_residual = self.worst_residual.max(proc.pipeline.residual());
                let condition = proc.pipeline.loop_condition();
                self.worst_condition = self.worst_condition.max(condition);
                if condition > WARN_CONDITION {
                    self.near_singular += 1;
                }
                if proc.passive_deviation > PASSIVE_TOLERANCE {
                    self.passive_mismatch += 1;
                }
                if proc.residual().is_some() {
                    self.residual_published += 1;
                }
            }
            Err(r) => self.rejected[r.index()] += 1,
        }
        if proc.restarted() {
            self.restarts += 1;
        }
        if proc.dropped_outlier() {
            self.stamp_outliers += 1;
        }
        self.record_time(elapsed.as_nanos() as u64);
    }

    /// The `/diagnostics` message for the node's current state; `residual_rms_warn` > 0 is
    /// the rolling residual RMS above which a joint makes it a WARN.
    pub(crate) fn report(
        &mut self,
        stamp: Time,
        node: &str,
        robot: &str,
        proc: Option<&Processor>,
        residual_rms_warn: f64,
    ) -> DiagnosticArray {
        // Per actuated joint: its name and rolling residual RMS (None: no residual yet).
        let rms: Vec<(&str, Option<f64>)> = proc.map_or(Vec::new(), |p| {
            let names = p.torques().name.iter();
            names
                .enumerate()
                .map(|(a, n)| (n.as_str(), p.residuals.rms(a)))
                .collect()
        });
        let over: Vec<String> = rms
            .iter()
            .filter_map(|&(n, r)| {
                let r = r.filter(|r| residual_rms_warn > 0.0 && *r > residual_rms_warn)?;
                Some(format!("{n} {r:.3e}"))
            })
            .collect();
        let state = if let Some(s) = self.lifecycle_state.filter(|s| *s != "active") {
            s.to_string()
        } else if proc.is_none() {
            "waiting for a robot model".into()
        } else if !over.is_empty() {
            // Live, so before the counters since start-up.
            format!(
                "residual RMS above residual_rms_warn ({residual_rms_warn:e}): {}",
                over.join(", ")
            )
        } else if self.rejected_total() > 0 {
            "rejected some input".into()
        } else if self.near_singular > 0 {
            "near a singular loop configuration".into()
        } else if self.worst_residual > INEXACT_RESIDUAL {
            format!(
                "the loops close in the least-squares sense only (worst_loop_closure_residual {:.3e})",
                self.worst_residual
            )
        } else {
            "ok".into()
        };
        let trajectory = proc.and_then(|p| p.trajectory.as_ref());
        let kv = |k: &str, v: String| KeyValue {
            key: k.to_string(),
            value: v,
        };
        let mut extra = vec![
            kv(
                "trajectory_sensitivity",
                match trajectory {
                    None => "off",
                    Some(t) if t.suspended.is_some() => "suspended",
                    Some(_) => "integrating",
                }
                .into(),
            ),
            kv(
                "trajectory_sensitivity_suspended_samples",
                trajectory.map_or(0, |t| t.suspended_samples).to_string(),
            ),
            kv(
                "trajectory_sensitivity_reason",
                trajectory
                    .and_then(|t| t.suspended.clone())
                    .unwrap_or_default(),
            ),
            kv(
                "trajectories_answered",
                self.trajectories_answered.to_string(),
            ),
            kv(
                "trajectories_refused",
                self.trajectories_refused.to_string(),
            ),
            kv("trajectory_refusal", self.trajectory_refusal.clone()),
            kv("residual_published", self.residual_published.to_string()),
            kv(
                "residual_samples",
                proc.map_or(0, |p| p.residuals.filled()).to_string(),
            ),
        ];
        for (n, r) in rms {
            let value = r.map_or("n/a".into(), |r| format!("{r:.6e}"));
            extra.push(kv(&format!("residual_rms_{n}"), value));
        }
        if let Some(s) = self.lifecycle_state {
            extra.push(kv("lifecycle_state", s.to_string()));
        }
        self.message(stamp, node, robot, &state, extra)
    }

    pub(crate) fn record_time(&mut self, ns: u64) {
        if self.times_ns.len() < WINDOW {
            self.times_ns.push(ns);
        } else {
            self.times_ns[self.next] = ns;
        }
        self.next = (self.next + 1) % WINDOW;
    }

    pub(crate) fn rejected_total(&self) -> u64 {
        self.rejected.iter().sum::<u64>() + self.rejected_no_model
    }

    /// (p50, p99) of the processing times in microseconds.
    pub(crate) fn percentiles(&mut self) -> (f64, f64) {
        if self.times_ns.is_empty() {
            return (0.0, 0.0);
        }
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.times_ns);
        self.scratch.sort_unstable();
        let at = |p: f64| {
            self.scratch[((self.scratch.len() - 1) as f64 * p).round() as usize] as f64 / 1e3
        };
        (at(0.5), at(0.99))
    }

    fn message(
        &mut self,
        stamp: Time,
        node: &str,
        robot: &str,
        state: &str,
        extra: Vec<KeyValue>,
    ) -> DiagnosticArray {
        let (p50, p99) = self.percentiles();
        let mut values = vec![
            kv("messages_received", self.received),
            kv("messages_published", self.published),
            kv("messages_priming", self.primed),
            kv("messages_rejected", self.rejected_total()),
        ];
        for r in Reject::ALL {
            values.push(kv(
                &format!("rejected_{}", r.key()),
                self.rejected[r.index()],
            ));
        }
        values.push(kv("rejected_no_model", self.rejected_no_model));
        values.push(kv("passive_mismatch", self.passive_mismatch));
        values.push(kv("stream_restarts", self.restarts));
        values.push(kv("stamp_outliers", self.stamp_outliers));
        values.push(KeyValue {
            key: "processing_time_p50_us".into(),
            value: format!("{p50:.1}"),
        });
        values.push(KeyValue {
            key: "processing_time_p99_us".into(),
            value: format!("{p99:.1}"),
        });
        values.push(KeyValue {
            key: "worst_loop_closure_residual".into(),
            value: format!("{:.3e}", self.worst_residual),
        });
        values.push(KeyValue {
            key: "worst_loop_condition".into(),
            value: format!("{:.3e}", self.worst_condition),
        });
        values.push(kv("near_singular_samples", self.near_singular));
        values.extend(extra);
        // A managed node that is not active is where it was asked to be.
        let level = if state != "ok" && self.lifecycle_state != Some(state) {
            DiagnosticStatus::WARN
        } else {
            DiagnosticStatus::OK
        };
        DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status: vec![DiagnosticStatus {
                level,
                name: format!("{node}: inverse dynamics"),
                message: state.to_string(),
                hardware_id: robot.to_string(),
                values,
            }],
        }
    }
}

fn kv(key: &str, v: u64) -> KeyValue {
    KeyValue {
        key: key.to_string(),
        value: v.to_string(),
    }
}
