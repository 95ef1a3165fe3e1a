//! The node's side of planning on request: the stream's pairs by number, the latest plan's
//! answer, who waits for which plan, and the action's goals, over the pure state of
//! [`requests`](crate::node::requests) and the ros2-client types the service and action speak.

use crate::node::params::{Mode, NodeParams};
use crate::node::requests::{GoalState, GoalTable, Source, Waiters, MAX_WAITING};
use crate::node::worker::{Worker, MAX_REQUEST_JOBS};
use crate::session::PairOutput;
use crate::session::{Job, Session};
use crate::wire::moveit::{object_id, Answer, GraspExport};
use crate::wire::msgs::grasping_msgs::action::{GraspPlanningGoal, GraspPlanningResult};
use crate::wire::msgs::moveit_msgs::msg::MoveItErrorCodes;
use crate::wire::msgs::moveit_msgs::srv::{GraspPlanningRequest, GraspPlanningResponse};
use crate::RosError;
use ros2_client::action::{GetResultResponse, GoalId, GoalInfo, GoalStatusEnum};
use ros2_client::action_msgs::{GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time;
use ros2_client::RmwRequestId;
use std::collections::HashMap;
use std::sync::Arc;

/// Who waits for a plan.
#[derive(Debug, Clone, Copy)]
pub(super) enum Caller {
    /// A `~/plan_grasps` call.
    Service(RmwRequestId),
    /// A `~/grasp_planning` goal.
    Goal(GoalId),
}

/// Planning on request: the stream's pairs by number, the latest plan's answer, who waits for
/// which plan, and the action's goals.
pub(super) struct Requests {
    mode: Mode,
    export: GraspExport,
    /// The newest pair's number (0: none yet), and the newest handed to the worker.
    newest: u64,
    offered: u64,
    /// The newest pair, kept in `on_request` mode until a request plans it.
    latest: Option<Arc<Job>>,
    /// The answer of the newest stream plan, with its pair's number.
    last: Option<(u64, Arc<Answer>)>,
    /// Request numbers for goals' clouds, and the object name each goal gave.
    next_request: u64,
    names: HashMap<u64, String>,
    /// The object each waiting service call named.
    targets: Vec<(RmwRequestId, u32)>,
    waiters: Waiters<Caller>,
    /// The action's goals.
    pub(super) goals: GoalTable<GoalId, RmwRequestId>,
}

/// Goals, cancels and result requests read per poll of the action, at most.
pub(super) const ACTION_READS_PER_POLL: usize = 64;

impl Requests {
    pub(super) fn new(params: &NodeParams) -> Self {
        Requests {
            mode: params.mode,
            export: params.grasp_export(),
            newest: 0,
            offered: 0,
            latest: None,
            last: None,
            next_request: 0,
            names: HashMap::new(),
            targets: Vec::new(),
            waiters: Waiters::default(),
            goals: GoalTable::default(),
        }
    }

    /// A new pair of the stream: planned now (continuous) or kept for a request (on_request).
    /// Gives how many waiting pairs have been replaced when this one replaced another.
    pub(super) fn pair(&mut self, job: Job, worker: &Worker) -> Option<u64> {
        self.newest += 1;
        let job = Arc::new(job);
        match self.mode {
            Mode::Continuous => {
                self.offered = self.newest;
                worker.offer_pair(self.newest, job)
            }
            Mode::OnRequest => {
                self.latest = Some(job);
                None
            }
        }
    }

    /// A caller wants the latest pair's plan: the answer now if there is one (or there can be
    /// none), else it waits for the plan.
    fn ask_latest(&mut self, caller: Caller, worker: &Worker) -> Option<Arc<Answer>> {
        if self.newest == 0 {
            return Some(Arc::new(Answer::failed(
                MoveItErrorCodes::UNABLE_TO_AQUIRE_SENSOR_DATA,
                "no pair of clouds has arrived yet".into(),
            )));
        }
        if let Some((n, a)) = &self.last {
            if *n == self.newest {
                return Some(a.clone());
            }
        }
        if self
            .waiters
            .wait(Source::Stream(self.newest), caller)
            .is_err()
        {
            return Some(Arc::new(busy()));
        }
        if self.offered < self.newest {
            if let Some(job) = self.latest.clone() {
                self.offered = self.newest;
                worker.offer_pair(self.newest, job);
            }
        }
        None
    }

    /// A `~/plan_grasps` call; the response now, or `None` while it waits.
    pub(super) fn service(
        &mut self,
        req: &GraspPlanningRequest,
        id: RmwRequestId,
        worker: &Worker,
    ) -> Option<Arc<Answer>> {
        let target = &req.target.id;
        let object = match (target.is_empty(), object_id(target)) {
            (true, _) => None,
            (false, Some(n)) => Some(n),
            (false, None) => {
                return Some(Arc::new(Answer::failed(
                    MoveItErrorCodes::INVALID_OBJECT_NAME,
                    format!("no object {target:?}: objects are named object_1, object_2, … as in the GraspPlan (empty: every object)"),
                )))
            }
        };
        let now = self.ask_latest(Caller::Service(id), worker);
        match (now, object) {
            (Some(a), Some(n)) => Some(Arc::new(a.for_object(n))),
            (Some(a), None) => Some(a),
            (None, Some(n)) => {
                // Waiting callers are bounded (MAX_WAITING), and so are their targets.
                self.targets.push((id, n));
                None
            }
            (None, None) => None,
        }
    }

    /// What each moveit_msgs/Grasp says beyond the plan, from the next answer on (a live
    /// parameter set).
    pub(super) fn set_export(&mut self, export: GraspExport) {
        self.export = export;
    }

    /// The answer for a service caller: `answer`, or its grasps on the object the call named.
    pub(super) fn answer_for(&mut self, id: RmwRequestId, answer: &Arc<Answer>) -> Arc<Answer> {
        match self.targets.iter().position(|(r, _)| *r == id) {
            Some(k) => Arc::new(answer.for_object(self.targets.swap_remove(k).1)),
            None => answer.clone(),
        }
    }

    /// A goal: accepted (and planned on its own cloud, or on the latest pair) or refused with
    /// the reason. Gives the answer when it is there at once. `clock` is the node's time, ns
    /// (`None`: simulated time with no `/clock` yet, so its cloud's stamp is not checked).
    pub(super) fn goal(
        &mut self,
        id: GoalId,
        goal: GraspPlanningGoal,
        session: &Session,
        worker: &Worker,
        clock: Option<u64>,
    ) -> Result<Option<Arc<Answer>>, String> {
        if self.waiters.len() >= MAX_WAITING {
            return Err(busy().error.message);
        }
        let now = std::time::Instant::now();
        let stamp = Time::now().to_nanos();
        let mut cloud = goal.object.point_cluster;
        if cloud.width as u64 * cloud.height as u64 == 0 {
            // No cloud: the latest pair.
            self.goals
                .accept(id, stamp, now)
                .map_err(|e| e.to_string())?;
            return Ok(self.ask_latest(Caller::Goal(id), worker));
        }
        if cloud.header.frame_id.is_empty() {
            cloud.header.frame_id = goal.object.header.frame_id.clone();
        }
        let job = session
            .job_for_cloud(cloud, clock.unwrap_or(0))
            .map_err(|r| format!("its object's point_cluster: {r}"))?;
        self.goals
            .accept(id, stamp, now)
            .map_err(|e| e.to_string())?;
        self.next_request += 1;
        let n = self.next_request;
        if worker.offer_request(n, job).is_err() {
            self.goals.forget(id);
            return Err(format!(
                "{MAX_REQUEST_JOBS} goals' clouds are waiting to be planned"
            ));
        }
        if !goal.object.name.is_empty() {
            self.names.insert(n, goal.object.name.clone());
        }
        // Room was checked above.
        let _ = self.waiters.wait(Source::Request(n), Caller::Goal(id));
        Ok(None)
    }

    /// A plan came back: its answer, and who it answers.
    pub(super) fn done(
        &mut self,
        source: Source,
        res: &Result<PairOutput, RosError>,
    ) -> (Arc<Answer>, Vec<Caller>) {
        let mut export = self.export.clone();
        if let Source::Request(n) = source {
            if let Some(name) = self.names.remove(&n) {
                export.object_name = Some(name);
            }
        }
        let answer = Arc::new(match res {
            Ok(out) => Answer::of_plan(&out.grasp_plan, &export),
            Err(e) => Answer::failed(MoveItErrorCodes::PLANNING_FAILED, e.to_string()),
        });
        if let Source::Stream(n) = source {
            if self.last.as_ref().is_none_or(|(m, _)| n >= *m) {
                self.last = Some((n, answer.clone()));
            }
        }
        (answer.clone(), self.waiters.answered_by(source))
    }

    pub(super) fn statuses(&self) -> GoalStatusArray {
        GoalStatusArray {
            status_list: self
                .goals
                .goals()
                .map(|g| GoalStatus {
                    goal_info: GoalInfo {
                        goal_id: g.id,
                        stamp: Time::from_nanos(g.stamp),
                    },
                    status: status_enum(g.state),
                })
                .collect(),
        }
    }
}

/// The goal info of a cancel request. ros2-client keeps the field private and offers no
/// accessor; the request is plain data, so it is read back through its own serde form.
pub(super) fn cancel_info(c: &ros2_client::action::CancelGoalRequest) -> Option<GoalInfo> {
    #[derive(serde::Deserialize)]
    struct Request {
        goal_info: GoalInfo,
    }
    let v = serde_json::to_value(c).ok()?;
    serde_json::from_value::<Request>(v)
        .ok()
        .map(|r| r.goal_info)
}

fn busy() -> Answer {
    Answer::failed(
        MoveItErrorCodes::FAILURE,
        format!("busy: {MAX_WAITING} requests are waiting for plans"),
    )
}

pub(super) fn status_enum(s: GoalState) -> GoalStatusEnum {
    match s {
        GoalState::Executing => GoalStatusEnum::Executing,
        GoalState::Canceling => GoalStatusEnum::Canceling,
        GoalState::Succeeded => GoalStatusEnum::Succeeded,
        GoalState::Canceled => GoalStatusEnum::Canceled,
        GoalState::Aborted => GoalStatusEnum::Aborted,
    }
}

pub(super) fn service_response(a: &Answer) -> GraspPlanningResponse {
    GraspPlanningResponse {
        grasps: a.grasps.clone(),
        error_code: a.error.clone(),
    }
}

pub(super) fn result_response(
    state: GoalStatusEnum,
    a: &Answer,
) -> GetResultResponse<GraspPlanningResult> {
    GetResultResponse {
        status: state,
        result: GraspPlanningResult {
            grasps: a.grasps.clone(),
        },
    }
}
