//! The managed node's state machine: rcl_lifecycle's default one (the states and transitions
//! of design.ros2.org's node lifecycle, with lifecycle_msgs' ids and rcl's labels), as pure
//! state. The node's endpoints (`lifecycle_services`) ask it what a request means and report
//! what each step did; what configure or activate does is the event loop's.

/// A state, with lifecycle_msgs/State's id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Unknown = 0,
    Unconfigured = 1,
    Inactive = 2,
    Active = 3,
    Finalized = 4,
    Configuring = 10,
    CleaningUp = 11,
    ShuttingDown = 12,
    Activating = 13,
    Deactivating = 14,
    ErrorProcessing = 15,
}

impl State {
    /// Every state, in rcl's order.
    pub const ALL: [State; 11] = [
        State::Unknown,
        State::Unconfigured,
        State::Inactive,
        State::Active,
        State::Finalized,
        State::Configuring,
        State::CleaningUp,
        State::ShuttingDown,
        State::Activating,
        State::Deactivating,
        State::ErrorProcessing,
    ];

    pub fn id(self) -> u8 {
        self as u8
    }

    /// rcl's label.
    pub fn label(self) -> &'static str {
        match self {
            State::Unknown => "unknown",
            State::Unconfigured => "unconfigured",
            State::Inactive => "inactive",
            State::Active => "active",
            State::Finalized => "finalized",
            State::Configuring => "configuring",
            State::CleaningUp => "cleaningup",
            State::ShuttingDown => "shuttingdown",
            State::Activating => "activating",
            State::Deactivating => "deactivating",
            State::ErrorProcessing => "errorprocessing",
        }
    }
}

/// One edge of the graph, with lifecycle_msgs/Transition's id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    pub id: u8,
    pub label: &'static str,
    pub start: State,
    pub goal: State,
}

const fn edge(id: u8, label: &'static str, start: State, goal: State) -> Transition {
    Transition {
        id,
        label,
        start,
        goal,
    }
}

use State as S;

/// rcl_lifecycle's default transition graph, in its order: each primary transition into its
/// transition state, then that state's success, failure and error edges.
pub const GRAPH: [Transition; 25] = [
    edge(1, "configure", S::Unconfigured, S::Configuring),
    edge(10, "transition_success", S::Configuring, S::Inactive),
    edge(11, "transition_failure", S::Configuring, S::Unconfigured),
    edge(12, "transition_error", S::Configuring, S::ErrorProcessing),
    edge(2, "cleanup", S::Inactive, S::CleaningUp),
    edge(20, "transition_success", S::CleaningUp, S::Unconfigured),
    edge(21, "transition_failure", S::CleaningUp, S::Inactive),
    edge(22, "transition_error", S::CleaningUp, S::ErrorProcessing),
    edge(3, "activate", S::Inactive, S::Activating),
    edge(30, "transition_success", S::Activating, S::Active),
    edge(31, "transition_failure", S::Activating, S::Inactive),
    edge(32, "transition_error", S::Activating, S::ErrorProcessing),
    edge(4, "deactivate", S::Active, S::Deactivating),
    edge(40, "transition_success", S::Deactivating, S::Inactive),
    edge(41, "transition_failure", S::Deactivating, S::Active),
    edge(42, "transition_error", S::Deactivating, S::ErrorProcessing),
    edge(5, "shutdown", S::Unconfigured, S::ShuttingDown),
    edge(6, "shutdown", S::Inactive, S::ShuttingDown),
    edge(7, "shutdown", S::Active, S::ShuttingDown),
    edge(50, "transition_success", S::ShuttingDown, S::Finalized),
    edge(51, "transition_failure", S::ShuttingDown, S::Finalized),
    edge(52, "transition_error", S::ShuttingDown, S::ErrorProcessing),
    edge(
        60,
        "transition_success",
        S::ErrorProcessing,
        S::Unconfigured,
    ),
    edge(61, "transition_failure", S::ErrorProcessing, S::Finalized),
    edge(62, "transition_error", S::ErrorProcessing, S::Finalized),
];

/// What a step (a callback, in rclcpp's words) returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Success,
    Failure,
    Error,
}

/// The work a primary transition asks of the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    Configure,
    Activate,
    Deactivate,
    Cleanup,
    Shutdown,
    /// After an error: undo what was made (rclcpp's `on_error`).
    Error,
}

/// The step a primary transition runs, by the transition state it enters.
fn step_of(primary: Transition) -> Step {
    match primary.goal {
        S::Configuring => Step::Configure,
        S::Activating => Step::Activate,
        S::Deactivating => Step::Deactivate,
        S::CleaningUp => Step::Cleanup,
        _ => Step::Shutdown,
    }
}

/// The machine: the current state.
#[derive(Debug)]
pub struct Lifecycle {
    state: State,
}

impl Default for Lifecycle {
    fn default() -> Self {
        Lifecycle {
            state: State::Unconfigured,
        }
    }
}

/// Why a change was not started.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotStarted {
    #[error("no transition {id} ('{label}') from the {state} state")]
    Unavailable {
        id: u8,
        label: String,
        state: &'static str,
    },
}

impl Lifecycle {
    pub fn state(&self) -> State {
        self.state
    }

    /// The transitions out of the current state (rcl's available transitions).
    pub fn available(&self) -> Vec<Transition> {
        GRAPH
            .iter()
            .filter(|t| t.start == self.state)
            .copied()
            .collect()
    }

    /// The primary transition a change_state request names: by id, or by label when the id is
    /// 0 (rclcpp's rule), from the current state only.
    pub fn requested(&self, id: u8, label: &str) -> Result<Transition, NotStarted> {
        let primary = |t: &&Transition| t.start == self.state && t.id < 10;
        let found = match id {
            0 => GRAPH.iter().filter(primary).find(|t| t.label == label),
            _ => GRAPH.iter().filter(primary).find(|t| t.id == id),
        };
        found.copied().ok_or_else(|| NotStarted::Unavailable {
            id,
            label: label.to_string(),
            state: self.state.label(),
        })
    }

    /// Runs a primary transition: into its transition state, `run` the step, then the edge its
    /// outcome names; an error runs the error step from ErrorProcessing. Returns whether the
    /// goal state was reached, and each edge taken, in order.
    pub fn change(
        &mut self,
        primary: Transition,
        mut run: impl FnMut(Step) -> Outcome,
    ) -> (bool, Vec<Transition>) {
        let mut taken = vec![primary];
        self.state = primary.goal;
        let outcome = run(step_of(primary));
        let succeeded = outcome == Outcome::Success;
        let mut edge = self.completion(outcome);
        loop {
            taken.push(edge);
            self.state = edge.goal;
            if self.state != S::ErrorProcessing {
                break;
            }
            edge = self.completion(run(Step::Error));
        }
        (succeeded, taken)
    }

    /// The edge out of the current transition state for an outcome.
    fn completion(&self, outcome: Outcome) -> Transition {
        let offset = match outcome {
            Outcome::Success => 0,
            Outcome::Failure => 1,
            Outcome::Error => 2,
        };
        let first = GRAPH
            .iter()
            .position(|t| t.start == self.state && t.label == "transition_success")
            .expect("every transition state has its three edges");
        GRAPH[first + offset]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(l: &mut Lifecycle, label: &str, outcome: Outcome) -> (bool, Vec<u8>) {
        let t = l.requested(0, label).unwrap();
        let (ok, edges) = l.change(t, |_| outcome);
        (ok, edges.iter().map(|e| e.id).collect())
    }

    #[test]
    fn the_default_walk_takes_rcls_edges() {
        let mut l = Lifecycle::default();
        assert_eq!(l.state(), State::Unconfigured);
        assert_eq!(
            walk(&mut l, "configure", Outcome::Success),
            (true, vec![1, 10])
        );
        assert_eq!(l.state(), State::Inactive);
        assert_eq!(
            walk(&mut l, "activate", Outcome::Success),
            (true, vec![3, 30])
        );
        assert_eq!(
            walk(&mut l, "deactivate", Outcome::Success),
            (true, vec![4, 40])
        );
        assert_eq!(
            walk(&mut l, "cleanup", Outcome::Success),
            (true, vec![2, 20])
        );
        assert_eq!(l.state(), State::Unconfigured);
        // Shutdown from unconfigured is transition 5; from active it would be 7.
        assert_eq!(
            walk(&mut l, "shutdown", Outcome::Success),
            (true, vec![5, 50])
        );
        assert_eq!(l.state(), State::Finalized);
        assert!(l.available().is_empty());
    }

    #[test]
    fn failures_return_and_errors_go_through_error_processing() {
        let mut l = Lifecycle::default();
        assert_eq!(
            walk(&mut l, "configure", Outcome::Failure),
            (false, vec![1, 11])
        );
        assert_eq!(l.state(), State::Unconfigured);
        // An error, then a successful error step: back to unconfigured (60).
        let t = l.requested(1, "").unwrap();
        let mut steps = vec![];
        let (ok, edges) = l.change(t, |s| {
            steps.push(s);
            match s {
                Step::Configure => Outcome::Error,
                _ => Outcome::Success,
            }
        });
        assert!(!ok);
        assert_eq!(steps, vec![Step::Configure, Step::Error]);
        assert_eq!(
            edges.iter().map(|e| e.id).collect::<Vec<_>>(),
            vec![1, 12, 60]
        );
        assert_eq!(l.state(), State::Unconfigured);
        // An error step that fails finalizes (61); one that errors too, as well (62).
        let t = l.requested(1, "").unwrap();
        let (_, edges) = l.change(t, |s| match s {
            Step::Configure => Outcome::Error,
            _ => Outcome::Failure,
        });
        assert_eq!(
            edges.iter().map(|e| e.id).collect::<Vec<_>>(),
            vec![1, 12, 61]
        );
        assert_eq!(l.state(), State::Finalized);
        let mut l = Lifecycle::default();
        let (_, edges) = walk(&mut l, "configure", Outcome::Error);
        assert_eq!(edges, vec![1, 12, 62]);
        assert_eq!(l.state(), State::Finalized);
    }

    #[test]
    fn only_the_current_states_primary_transitions_are_requested() {
        let mut l = Lifecycle::default();
        assert!(l.requested(3, "").is_err(), "activate before configure");
        assert!(
            l.requested(10, "").is_err(),
            "a completion edge is not requested"
        );
        assert!(l.requested(0, "transition_success").is_err());
        let ids = |l: &Lifecycle| l.available().iter().map(|t| t.id).collect::<Vec<_>>();
        assert_eq!(ids(&l), vec![1, 5]);
        walk(&mut l, "configure", Outcome::Success);
        assert_eq!(ids(&l), vec![2, 3, 6]);
        walk(&mut l, "activate", Outcome::Success);
        assert_eq!(ids(&l), vec![4, 7]);
        let e = l.requested(0, "configure").unwrap_err();
        assert_eq!(
            e.to_string(),
            "no transition 0 ('configure') from the active state"
        );
    }
}
