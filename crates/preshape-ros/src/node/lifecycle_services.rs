//! The managed node's endpoints, with rclcpp_lifecycle's names and types: `~/get_state`,
//! `~/change_state`, `~/get_available_states`, `~/get_available_transitions`,
//! `~/get_transition_graph` (lifecycle_msgs/srv) and `~/transition_event`. The queries are
//! answered here from the [`Lifecycle`]; a change is handed to the event loop, which runs its
//! step and answers it.

use crate::node::lifecycle::{Lifecycle, State, Transition, GRAPH};
use crate::node::parameter_services::PER_POLL;
use crate::wire::msgs::lifecycle_msgs::msg as lc;
use crate::wire::msgs::lifecycle_msgs::srv::{
    ChangeStateRequest, ChangeStateResponse, GetAvailableStatesRequest, GetAvailableStatesResponse,
    GetAvailableTransitionsRequest, GetAvailableTransitionsResponse, GetStateRequest,
    GetStateResponse,
};
use crate::wire::{dds, qos};
use crate::RosError;
use ros2_client::{Name, Publisher, RmwRequestId, Server, ServiceMapping, ServiceTypeName};

type Transitions = Server<GetAvailableTransitionsRequest, GetAvailableTransitionsResponse>;

pub(super) struct LifecycleServices {
    get_state: Server<GetStateRequest, GetStateResponse>,
    change_state: Server<ChangeStateRequest, ChangeStateResponse>,
    available_states: Server<GetAvailableStatesRequest, GetAvailableStatesResponse>,
    available_transitions: Transitions,
    transition_graph: Transitions,
    events: Publisher<lc::TransitionEvent>,
}

fn state_msg(s: State) -> lc::State {
    lc::State {
        id: s.id(),
        label: s.label().into(),
    }
}

fn description(t: &Transition) -> lc::TransitionDescription {
    lc::TransitionDescription {
        transition: lc::Transition {
            id: t.id,
            label: t.label.into(),
        },
        start_state: state_msg(t.start),
        goal_state: state_msg(t.goal),
    }
}

impl LifecycleServices {
    pub(super) fn new(node: &mut dds::DdsNode, mapping: ServiceMapping) -> Result<Self, RosError> {
        let fqn = node.fully_qualified_name();
        macro_rules! server {
            ($name:literal, $ty:literal) => {{
                let name = Name::new(&fqn, $name).map_err(|e| RosError::dds($name, e))?;
                let srv = concat!("lifecycle_msgs/srv/", $ty);
                dds::prepare_server(&format!("{fqn}/{}", $name), srv, qos::SMALL_MESSAGE_BYTES);
                node.create_server(
                    mapping,
                    &name,
                    &ServiceTypeName::new("lifecycle_msgs", $ty),
                    qos::services(),
                    qos::services(),
                )
                .map_err(|e| RosError::dds(concat!("service ~/", $name), e))?
            }};
        }
        let topic = format!("{fqn}/transition_event").replace("//", "/");
        Ok(Self {
            get_state: server!("get_state", "GetState"),
            change_state: server!("change_state", "ChangeState"),
            available_states: server!("get_available_states", "GetAvailableStates"),
            available_transitions: server!("get_available_transitions", "GetAvailableTransitions"),
            transition_graph: server!("get_transition_graph", "GetAvailableTransitions"),
            events: dds::publisher(node, &topic, qos::transition_events())?,
        })
    }

    /// Answers the queries that have come in; returns the change requests, for the event loop
    /// to run and answer with [`LifecycleServices::answer`].
    pub(super) fn serve(&self, l: &Lifecycle) -> Vec<(RmwRequestId, lc::Transition)> {
        macro_rules! each {
            ($srv:expr, $answer:expr) => {
                for _ in 0..PER_POLL {
                    let Ok(Some((id, _))) = $srv.receive_request() else {
                        break;
                    };
                    // A client that went away is no reason to stop serving the others.
                    let _ = $srv.send_response(id, $answer);
                }
            };
        }
        each!(
            self.get_state,
            GetStateResponse {
                current_state: state_msg(l.state()),
            }
        );
        each!(
            self.available_states,
            GetAvailableStatesResponse {
                available_states: State::ALL.into_iter().map(state_msg).collect(),
            }
        );
        each!(
            self.available_transitions,
            GetAvailableTransitionsResponse {
                available_transitions: l.available().iter().map(description).collect(),
            }
        );
        each!(
            self.transition_graph,
            GetAvailableTransitionsResponse {
                available_transitions: GRAPH.iter().map(description).collect(),
            }
        );
        let mut changes = Vec::new();
        for _ in 0..PER_POLL {
            let Ok(Some((id, req))) = self.change_state.receive_request() else {
                break;
            };
            changes.push((id, req.transition));
        }
        changes
    }

    /// A change request's answer: whether its goal state was reached.
    pub(super) fn answer(&self, id: RmwRequestId, success: bool) {
        let _ = self
            .change_state
            .send_response(id, ChangeStateResponse { success });
    }

    /// Each edge a change took on `~/transition_event`, at `stamp` (ns).
    pub(super) fn announce(&self, edges: &[Transition], stamp: u64) {
        for e in edges {
            let d = description(e);
            let _ = self.events.publish(lc::TransitionEvent {
                timestamp: stamp,
                transition: d.transition,
                start_state: d.start_state,
                goal_state: d.goal_state,
            });
        }
    }
}
