//! The ROS 2 managed-node state machine (rcl_lifecycle's default one, the ids and labels of
//! `lifecycle_msgs`): primary states, the transitions a user asks for, and the intermediate
//! state each passes through. No DDS here; `ros/lifecycle.rs` serves it.

use super::messages::{State, Transition, TransitionDescription};

/// A primary state of a managed node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Primary {
    Unconfigured,
    Inactive,
    Active,
    Finalized,
}

/// lifecycle_msgs/msg/State ids and labels.
const STATES: [(u8, &str); 11] = [
    (0, "unknown"),
    (1, "unconfigured"),
    (2, "inactive"),
    (3, "active"),
    (4, "finalized"),
    (10, "configuring"),
    (11, "cleaningup"),
    (12, "shuttingdown"),
    (13, "activating"),
    (14, "deactivating"),
    (15, "errorprocessing"),
];

pub(crate) fn state(id: u8) -> State {
    let label = STATES
        .iter()
        .find(|(i, _)| *i == id)
        .map_or("unknown", |(_, l)| l);
    State {
        id,
        label: label.to_string(),
    }
}

fn transition(id: u8, label: &str) -> Transition {
    Transition {
        id,
        label: label.to_string(),
    }
}

impl Primary {
    pub(crate) fn id(&self) -> u8 {
        match self {
            Primary::Unconfigured => 1,
            Primary::Inactive => 2,
            Primary::Active => 3,
            Primary::Finalized => 4,
        }
    }

    pub(crate) fn label(&self) -> &'static str {
        STATES[self.id() as usize].1
    }

    pub(crate) fn state(&self) -> State {
        state(self.id())
    }
}

/// A transition a user asks for (`~/change_state`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Request {
    Configure,
    Cleanup,
    Activate,
    Deactivate,
    Shutdown,
}

/// A transition from a primary state: the request, its id, the intermediate state it runs in,
/// the state success leads to, and the one failure leads back to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Step {
    pub request: Request,
    pub id: u8,
    pub intermediate: u8,
    pub success: Primary,
    pub failure: Primary,
}

impl Step {
    pub(crate) fn label(&self) -> &'static str {
        match self.request {
            Request::Configure => "configure",
            Request::Cleanup => "cleanup",
            Request::Activate => "activate",
            Request::Deactivate => "deactivate",
            Request::Shutdown => "shutdown",
        }
    }

    pub(crate) fn transition(&self) -> Transition {
        transition(self.id, self.label())
    }

    /// The transition that ends this one: `transition_success` or `transition_failure`, with
    /// rcl_lifecycle's ids (the step's id × 10, + 1 for a failure; shutdowns share 50/51).
    pub(crate) fn outcome(&self, ok: bool) -> (Transition, State) {
        let base = match self.request {
            Request::Shutdown => 50,
            _ => self.id * 10,
        };
        if ok {
            (transition(base, "transition_success"), self.success.state())
        } else {
            (
                transition(base + 1, "transition_failure"),
                self.failure.state(),
            )
        }
    }

    fn description(&self, from: Primary) -> TransitionDescription {
        TransitionDescription {
            transition: self.transition(),
            start_state: from.state(),
            goal_state: state(self.intermediate),
        }
    }
}

/// The transitions a user may ask for in `from`.
pub(crate) fn steps(from: Primary) -> Vec<Step> {
    use Primary::*;
    let step = |request, id, intermediate, success, failure| Step {
        request,
        id,
        intermediate,
        success,
        failure,
    };
    let shutdown = |id| step(Request::Shutdown, id, 12, Finalized, Finalized);
    match from {
        Unconfigured => vec![
            step(Request::Configure, 1, 10, Inactive, Unconfigured),
            shutdown(5),
        ],
        Inactive => vec![
            step(Request::Cleanup, 2, 11, Unconfigured, Inactive),
            step(Request::Activate, 3, 13, Active, Inactive),
            shutdown(6),
        ],
        Active => vec![
            step(Request::Deactivate, 4, 14, Inactive, Active),
            shutdown(7),
        ],
        Finalized => Vec::new(),
    }
}

/// The step `~/change_state` asks for in `from`: by label when one is given (as rclcpp does),
/// else by id. The error says why there is none.
pub(crate) fn find(from: Primary, asked: &Transition) -> Result<Step, String> {
    let steps = steps(from);
    let found = if asked.label.is_empty() {
        steps.iter().find(|s| s.id == asked.id)
    } else {
        steps.iter().find(|s| s.label() == asked.label)
    };
    found.copied().ok_or_else(|| {
        let what = if asked.label.is_empty() {
            format!("transition id {}", asked.id)
        } else {
            format!("transition '{}'", asked.label)
        };
        let allowed: Vec<String> = steps
            .iter()
            .map(|s| format!("{} ({})", s.label(), s.id))
            .collect();
        format!(
            "{what} is not available in state {}; available: {}",
            from.label(),
            if allowed.is_empty() {
                "none".to_string()
            } else {
                allowed.join(", ")
            }
        )
    })
}

/// `~/get_available_states`: every state of the machine.
pub(crate) fn available_states() -> Vec<State> {
    STATES.iter().map(|&(id, _)| state(id)).collect()
}

/// `~/get_available_transitions` in `from`.
pub(crate) fn available_transitions(from: Primary) -> Vec<TransitionDescription> {
    steps(from).iter().map(|s| s.description(from)).collect()
}

/// `~/get_transition_graph`: rcl_lifecycle's whole graph — every user transition, its success,
/// failure and error outcomes, and the ways out of `errorprocessing` (loopdyn's transitions
/// never end in an error, so the node itself never enters that state).
pub(crate) fn transition_graph() -> Vec<TransitionDescription> {
    use Primary::*;
    const ERROR_PROCESSING: u8 = 15;
    let mut out = Vec::new();
    let mut add = |d: TransitionDescription| {
        if !out.contains(&d) {
            out.push(d);
        }
    };
    for from in [Unconfigured, Inactive, Active] {
        for s in steps(from) {
            add(s.description(from));
            for ok in [true, false] {
                let (transition, goal_state) = s.outcome(ok);
                add(TransitionDescription {
                    transition,
                    start_state: state(s.intermediate),
                    goal_state,
                });
            }
            let (success, _) = s.outcome(true);
            add(TransitionDescription {
                transition: transition(success.id + 2, "transition_error"),
                start_state: state(s.intermediate),
                goal_state: state(ERROR_PROCESSING),
            });
        }
    }
    for (id, label, goal) in [
        (60, "transition_success", Unconfigured),
        (61, "transition_failure", Finalized),
        (62, "transition_error", Finalized),
    ] {
        add(TransitionDescription {
            transition: transition(id, label),
            start_state: state(ERROR_PROCESSING),
            goal_state: goal.state(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Configure → activate → deactivate → cleanup → configure → shutdown, by id and by label;
    /// what each state refuses.
    #[test]
    fn the_default_state_machine() {
        let by_id = |id| Transition {
            id,
            label: String::new(),
        };
        let by_label = |l: &str| Transition {
            id: 0,
            label: l.into(),
        };
        let mut s = Primary::Unconfigured;
        for (asked, then) in [
            (by_id(1), Primary::Inactive),
            (by_label("activate"), Primary::Active),
            (by_id(4), Primary::Inactive),
            (by_label("cleanup"), Primary::Unconfigured),
            (by_label("configure"), Primary::Inactive),
            (by_label("shutdown"), Primary::Finalized),
        ] {
            let step = find(s, &asked).unwrap();
            assert_eq!(step.outcome(true).1, then.state());
            s = step.success;
        }
        assert!(
            find(Primary::Unconfigured, &by_id(3))
                .unwrap_err()
                .contains("available: configure (1), shutdown (5)")
        );
        assert!(find(Primary::Finalized, &by_label("configure")).is_err());
        assert_eq!(Primary::Inactive.label(), "inactive");
        assert_eq!(available_states().len(), 11);
        assert_eq!(available_transitions(Primary::Inactive).len(), 3);
        let (failed, back) = find(Primary::Unconfigured, &by_id(1))
            .unwrap()
            .outcome(false);
        assert_eq!((failed.id, back.id), (11, 1));
        // rcl_lifecycle's graph: 7 user transitions, 5 intermediate states × 3 outcomes
        // (the three shutdowns share theirs), 3 ways out of errorprocessing.
        assert_eq!(transition_graph().len(), 7 + 15 + 3);
    }
}
