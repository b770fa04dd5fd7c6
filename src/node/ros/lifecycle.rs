//! The managed node's services and `~/transition_event` (parameter `lifecycle`): what a
//! transition does to the node is in `node.rs` (`configure`, `activate`, ...); the state machine
//! is `node/lifecycle.rs`.

use futures::FutureExt;
use ros2_client::RmwRequestId;
use ros2_client::dds::{Publisher, Server, ServiceMapping};
use ros2_client::{Name, Node as RosNode, ServiceTypeName};

use super::outputs::publisher;
use super::qos::qos;
use crate::node::lifecycle::Primary;
use crate::node::messages::{
    ChangeStateRequest, ChangeStateResponse, Empty, GetAvailableStatesResponse,
    GetAvailableTransitionsResponse, GetStateResponse, State, Transition, TransitionEvent,
};
use crate::node::names::Names;

pub(super) struct Lifecycle {
    pub state: Primary,
    change_state: Server<ChangeStateRequest, ChangeStateResponse>,
    get_state: Server<Empty, GetStateResponse>,
    get_available_states: Server<Empty, GetAvailableStatesResponse>,
    get_available_transitions: Server<Empty, GetAvailableTransitionsResponse>,
    get_transition_graph: Server<Empty, GetAvailableTransitionsResponse>,
    events: Publisher<TransitionEvent>,
}

/// A request to one of the lifecycle services.
pub(super) enum Request {
    ChangeState(RmwRequestId, Transition),
    GetState(RmwRequestId),
    AvailableStates(RmwRequestId),
    AvailableTransitions(RmwRequestId),
    TransitionGraph(RmwRequestId),
}

fn server<Req, Resp>(
    node: &mut RosNode,
    names: &Names,
    service: &str,
    ty: &str,
) -> Result<Server<Req, Resp>, String>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let full = names.resolve(&format!("~/{service}"))?;
    let name = Name::parse(&full).map_err(|e| format!("service {full}: {e:?}"))?;
    node.create_server(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new("lifecycle_msgs", ty),
        qos(true, 10, false),
        qos(true, 10, false),
    )
    .map_err(|e| format!("service {full}: {e:?}"))
}

impl Lifecycle {
    /// The services and the event topic, in the unconfigured state.
    pub fn new(node: &mut RosNode, names: &Names) -> Result<Lifecycle, String> {
        let (_, events) = publisher(
            node,
            names,
            "~/transition_event",
            ("lifecycle_msgs", "TransitionEvent"),
            &qos(true, 10, false),
        )?;
        Ok(Lifecycle {
            state: Primary::Unconfigured,
            change_state: server(node, names, "change_state", "ChangeState")?,
            get_state: server(node, names, "get_state", "GetState")?,
            get_available_states: server(
                node,
                names,
                "get_available_states",
                "GetAvailableStates",
            )?,
            get_available_transitions: server(
                node,
                names,
                "get_available_transitions",
                "GetAvailableTransitions",
            )?,
            get_transition_graph: server(
                node,
                names,
                "get_transition_graph",
                // As rclcpp serves it: there is no GetTransitionGraph type.
                "GetAvailableTransitions",
            )?,
            events,
        })
    }

    /// The next request to any of the services (requests that cannot be read are skipped).
    pub async fn next(&self) -> Request {
        loop {
            futures::select! {
                r = self.change_state.async_receive_request().fuse() => {
                    if let Ok((id, r)) = r { return Request::ChangeState(id, r.transition) }
                }
                r = self.get_state.async_receive_request().fuse() => {
                    if let Ok((id, _)) = r { return Request::GetState(id) }
                }
                r = self.get_available_states.async_receive_request().fuse() => {
                    if let Ok((id, _)) = r { return Request::AvailableStates(id) }
                }
                r = self.get_available_transitions.async_receive_request().fuse() => {
                    if let Ok((id, _)) = r { return Request::AvailableTransitions(id) }
                }
                r = self.get_transition_graph.async_receive_request().fuse() => {
                    if let Ok((id, _)) = r { return Request::TransitionGraph(id) }
                }
            }
        }
    }

    /// Answers a query; a change of state is answered by [`Lifecycle::answer_change`].
    pub fn answer_query(&self, request: &Request) -> Result<(), String> {
        use crate::node::lifecycle::{available_states, available_transitions, transition_graph};
        let sent = match request {
            Request::ChangeState(..) => return Ok(()),
            Request::GetState(id) => self.get_state.send_response(
                *id,
                GetStateResponse {
                    current_state: self.state.state(),
                },
            ),
            Request::AvailableStates(id) => self.get_available_states.send_response(
                *id,
                GetAvailableStatesResponse {
                    available_states: available_states(),
                },
            ),
            Request::AvailableTransitions(id) => self.get_available_transitions.send_response(
                *id,
                GetAvailableTransitionsResponse {
                    available_transitions: available_transitions(self.state),
                },
            ),
            Request::TransitionGraph(id) => self.get_transition_graph.send_response(
                *id,
                GetAvailableTransitionsResponse {
                    available_transitions: transition_graph(),
                },
            ),
        };
        sent.map_err(|e| format!("lifecycle service response: {e:?}"))
    }

    pub fn answer_change(&self, id: RmwRequestId, success: bool) -> Result<(), String> {
        self.change_state
            .send_response(id, ChangeStateResponse { success })
            .map_err(|e| format!("change_state response: {e:?}"))
    }

    /// Publishes one step of a transition on `~/transition_event`.
    /// `timestamp` in nanoseconds of the node's clock.
    pub fn event(
        &self,
        timestamp: u64,
        transition: Transition,
        start_state: State,
        goal_state: State,
    ) {
        let _ = self.events.publish(TransitionEvent {
            timestamp,
            transition,
            start_state,
            goal_state,
        });
    }
}
