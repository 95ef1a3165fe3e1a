//! Planning on request, as state with no DDS in it: which plan answers which caller
//! ([`Waiters`]), and the action's goals through their states (action_msgs/GoalStatus:
//! accepted → executing → canceling → succeeded, aborted or canceled) with their results kept
//! for late result requests ([`GoalTable`]). Everything here is bounded: a peer that sends goals
//! or result requests without end gets refusals, not memory.

use crate::wire::moveit::Answer;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where a plan came from: a pair of the stream (numbered as they arrive), or a cloud a goal
/// brought (numbered apart).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Pair number n of the views' stream.
    Stream(u64),
    /// The cloud of request number n.
    Request(u64),
}

/// Callers waiting for a plan: those asking for the latest pair take the first plan of that pair
/// or a newer one; those that brought a cloud take that cloud's plan.
#[derive(Debug)]
pub struct Waiters<T> {
    waiting: Vec<(Source, T)>,
}

impl<T> Default for Waiters<T> {
    fn default() -> Self {
        Waiters {
            waiting: Vec::new(),
        }
    }
}

/// The most callers waiting at once; more are answered "busy" at once.
pub const MAX_WAITING: usize = 32;

impl<T> Waiters<T> {
    /// Adds a caller for `source` (for a stream pair: that pair or newer); gives it back when
    /// [`MAX_WAITING`] are waiting already.
    pub fn wait(&mut self, source: Source, caller: T) -> Result<(), T> {
        if self.waiting.len() >= MAX_WAITING {
            return Err(caller);
        }
        self.waiting.push((source, caller));
        Ok(())
    }

    /// The callers a plan of `done` answers, in the order they came.
    pub fn answered_by(&mut self, done: Source) -> Vec<T> {
        let (now, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.waiting)
            .into_iter()
            .partition(|(want, _)| match (want, done) {
                (Source::Stream(w), Source::Stream(d)) => d >= *w,
                (Source::Request(w), Source::Request(d)) => d == *w,
                _ => false,
            });
        self.waiting = later;
        now.into_iter().map(|(_, t)| t).collect()
    }

    /// How many are waiting.
    pub fn len(&self) -> usize {
        self.waiting.len()
    }
}

/// A goal's state, numbered as action_msgs/GoalStatus numbers them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalState {
    /// Planning (goals are planned as soon as they are accepted).
    Executing = 2,
    /// Cancel requested; it ends canceled when its plan returns.
    Canceling = 3,
    /// Ended with grasps.
    Succeeded = 4,
    /// Ended by a cancel request.
    Canceled = 5,
    /// Ended without grasps.
    Aborted = 6,
}

impl GoalState {
    fn is_terminal(self) -> bool {
        matches!(
            self,
            GoalState::Succeeded | GoalState::Canceled | GoalState::Aborted
        )
    }
}

/// One goal: its id, when it was accepted (ns since the epoch, as GoalInfo stamps it), state,
/// result once ended, and the result requests waiting for it.
#[derive(Debug)]
pub struct Goal<Id, R> {
    /// The goal's id.
    pub id: Id,
    /// Accepted at, ns since the epoch.
    pub stamp: i64,
    /// Its state.
    pub state: GoalState,
    result: Option<Arc<Answer>>,
    result_requests: Vec<R>,
    ended: Option<Instant>,
}

/// Why a goal was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GoalRefusal {
    /// Its id is one the table holds.
    #[error("a goal with this id exists")]
    Duplicate,
    /// [`MAX_ACTIVE_GOALS`] are being planned.
    #[error("{0} goals are being planned; try again when one has ended")]
    Busy(usize),
}

/// How a cancel request went, as action_msgs/CancelGoal's return codes say.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelOutcome {
    /// Some goals are now canceling.
    Canceling,
    /// None matched a goal that can be canceled.
    Rejected,
    /// The named goal is not known.
    UnknownGoal,
    /// The named goal has ended already.
    GoalTerminated,
}

/// What a result request gets now, or `Later` when its goal is still running.
#[derive(Debug, PartialEq)]
pub enum ResultNow {
    /// The goal ended: its state and answer.
    Ended(GoalState, Arc<Answer>),
    /// Not known (never accepted, or its result has expired): action_msgs' STATUS_UNKNOWN.
    Unknown,
    /// Held until the goal ends.
    Later,
}

/// Goals planned at once, at most (rclcpp accepts without limit; a bounded queue is the
/// convention's "reject").
pub const MAX_ACTIVE_GOALS: usize = 8;
/// Ended goals kept for late result requests, at most.
pub const MAX_ENDED_GOALS: usize = 32;
/// How long an ended goal's result is kept (rclcpp's result_timeout is 15 min; a grasp older
/// than a minute describes a scene that has moved on).
pub const RESULT_KEPT: Duration = Duration::from_secs(60);
/// Result requests held per running goal.
pub const MAX_RESULT_REQUESTS: usize = 4;

/// The action's goals.
#[derive(Debug)]
pub struct GoalTable<Id, R> {
    goals: Vec<Goal<Id, R>>,
}

impl<Id, R> Default for GoalTable<Id, R> {
    fn default() -> Self {
        GoalTable { goals: Vec::new() }
    }
}

impl<Id: PartialEq + Copy, R> GoalTable<Id, R> {
    /// Accepts goal `id` at `stamp` (ns), executing at once, unless it is a duplicate or too
    /// many are running.
    pub fn accept(&mut self, id: Id, stamp: i64, now: Instant) -> Result<(), GoalRefusal> {
        self.expire(now);
        if self.goals.iter().any(|g| g.id == id) {
            return Err(GoalRefusal::Duplicate);
        }
        let active = self.goals.iter().filter(|g| !g.state.is_terminal()).count();
        if active >= MAX_ACTIVE_GOALS {
            return Err(GoalRefusal::Busy(active));
        }
        self.goals.push(Goal {
            id,
            stamp,
            state: GoalState::Executing,
            result: None,
            result_requests: Vec::new(),
            ended: None,
        });
        Ok(())
    }

    /// A cancel request as action_msgs/CancelGoal means it: id `None` and stamp 0 cancel every
    /// goal; id `None` and a stamp, those accepted at or before it; an id alone, that goal; an
    /// id and a stamp, that goal and those at or before the stamp. Gives the outcome and the
    /// goals now canceling, (id, stamp).
    pub fn cancel(&mut self, id: Option<Id>, stamp: i64) -> (CancelOutcome, Vec<(Id, i64)>) {
        if let Some(id) = id {
            match self.goals.iter().find(|g| g.id == id) {
                None if stamp == 0 => return (CancelOutcome::UnknownGoal, Vec::new()),
                Some(g) if g.state.is_terminal() && stamp == 0 => {
                    return (CancelOutcome::GoalTerminated, Vec::new())
                }
                _ => {}
            }
        }
        let mut canceling = Vec::new();
        for g in self.goals.iter_mut() {
            let by_id = id.is_some_and(|i| i == g.id);
            let by_stamp = (id.is_none() && stamp == 0) || (stamp != 0 && g.stamp <= stamp);
            if g.state == GoalState::Executing && (by_id || by_stamp) {
                g.state = GoalState::Canceling;
                canceling.push((g.id, g.stamp));
            }
        }
        match canceling.is_empty() {
            true => (CancelOutcome::Rejected, canceling),
            false => (CancelOutcome::Canceling, canceling),
        }
    }

    /// The goal's plan returned: it ends canceled (if a cancel came), succeeded (with grasps)
    /// or aborted. Gives its end state, its result (a canceled goal's holds no grasps) and the
    /// result requests to answer with it.
    pub fn finish(
        &mut self,
        id: Id,
        answer: Arc<Answer>,
        now: Instant,
    ) -> Option<(GoalState, Arc<Answer>, Vec<R>)> {
        let g = self
            .goals
            .iter_mut()
            .find(|g| g.id == id && !g.state.is_terminal())?;
        g.state = match (g.state, answer.grasps.is_empty()) {
            (GoalState::Canceling, _) => GoalState::Canceled,
            (_, false) => GoalState::Succeeded,
            (_, true) => GoalState::Aborted,
        };
        g.result = Some(match g.state {
            // A canceled goal's result holds no grasps.
            GoalState::Canceled => Arc::new(Answer {
                grasps: Vec::new(),
                error: answer.error.clone(),
                grasp_objects: Vec::new(),
                objects: answer.objects.clone(),
            }),
            _ => answer,
        });
        g.ended = Some(now);
        let result = g.result.clone()?;
        Some((g.state, result, std::mem::take(&mut g.result_requests)))
    }

    /// A result request for goal `id`: answered now if it has ended or is unknown, held until
    /// it ends otherwise (up to [`MAX_RESULT_REQUESTS`] per goal; more get its state now with
    /// no result).
    pub fn result_request(&mut self, id: Id, request: R, now: Instant) -> ResultNow {
        self.expire(now);
        let Some(g) = self.goals.iter_mut().find(|g| g.id == id) else {
            return ResultNow::Unknown;
        };
        if let (true, Some(r)) = (g.state.is_terminal(), &g.result) {
            return ResultNow::Ended(g.state, r.clone());
        }
        if g.result_requests.len() >= MAX_RESULT_REQUESTS {
            return ResultNow::Unknown;
        }
        g.result_requests.push(request);
        ResultNow::Later
    }

    /// Forgets a goal just accepted that could not be queued after all (it is refused instead).
    pub fn forget(&mut self, id: Id) {
        self.goals.retain(|g| g.id != id || g.state.is_terminal());
    }

    /// Every goal held, for action_msgs/GoalStatusArray.
    pub fn goals(&self) -> impl Iterator<Item = &Goal<Id, R>> {
        self.goals.iter()
    }

    /// Drops ended goals older than [`RESULT_KEPT`], and the oldest beyond [`MAX_ENDED_GOALS`].
    fn expire(&mut self, now: Instant) {
        self.goals
            .retain(|g| g.ended.is_none_or(|t| now.duration_since(t) < RESULT_KEPT));
        let ended = self.goals.iter().filter(|g| g.ended.is_some()).count();
        let mut drop = ended.saturating_sub(MAX_ENDED_GOALS);
        self.goals.retain(|g| {
            if drop > 0 && g.ended.is_some() {
                drop -= 1;
                false
            } else {
                true
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::msgs::moveit_msgs::msg::{Grasp, MoveItErrorCodes};

    fn answer(grasps: usize) -> Arc<Answer> {
        Arc::new(Answer {
            grasps: vec![Grasp::default(); grasps],
            error: MoveItErrorCodes::default(),
            grasp_objects: vec![1; grasps],
            objects: vec![1],
        })
    }

    #[test]
    fn latest_pair_callers_take_that_pair_or_newer_and_cloud_callers_their_own() {
        let mut w = Waiters::default();
        w.wait(Source::Stream(5), "a").unwrap();
        w.wait(Source::Request(1), "b").unwrap();
        w.wait(Source::Stream(7), "c").unwrap();
        assert!(w.answered_by(Source::Stream(4)).is_empty());
        assert!(w.answered_by(Source::Request(2)).is_empty());
        assert_eq!(w.answered_by(Source::Stream(6)), vec!["a"]);
        assert_eq!(w.answered_by(Source::Request(1)), vec!["b"]);
        assert_eq!(w.answered_by(Source::Stream(9)), vec!["c"]);
        assert_eq!(w.len(), 0);
        for _ in 0..MAX_WAITING {
            w.wait(Source::Stream(1), "x").unwrap();
        }
        assert_eq!(w.wait(Source::Stream(1), "y"), Err("y"));
    }

    #[test]
    fn goals_run_to_an_end_state_and_late_result_requests_get_it() {
        let t0 = Instant::now();
        let mut t: GoalTable<u8, &str> = GoalTable::default();
        t.accept(1, 100, t0).unwrap();
        t.accept(2, 200, t0).unwrap();
        assert_eq!(t.accept(1, 300, t0), Err(GoalRefusal::Duplicate));
        // A result request before the end is held, and answered when the goal ends.
        assert_eq!(t.result_request(1, "r1", t0), ResultNow::Later);
        let (state, result, reqs) = t.finish(1, answer(3), t0).unwrap();
        assert_eq!((state, reqs), (GoalState::Succeeded, vec!["r1"]));
        assert_eq!(result.grasps.len(), 3);
        let (state, _, _) = t.finish(2, answer(0), t0).unwrap();
        assert_eq!(state, GoalState::Aborted);
        // After: answered at once, until the result expires.
        match t.result_request(1, "r2", t0 + Duration::from_secs(1)) {
            ResultNow::Ended(GoalState::Succeeded, a) => assert_eq!(a.grasps.len(), 3),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            t.result_request(1, "r3", t0 + RESULT_KEPT),
            ResultNow::Unknown
        );
        assert_eq!(t.result_request(9, "r4", t0), ResultNow::Unknown);
        assert!(
            t.finish(1, answer(1), t0).is_none(),
            "an ended goal stays ended"
        );
    }

    #[test]
    fn cancel_follows_action_msgs_rules() {
        let t0 = Instant::now();
        let mut t: GoalTable<u8, ()> = GoalTable::default();
        for (id, stamp) in [(1, 100), (2, 200), (3, 300)] {
            t.accept(id, stamp, t0).unwrap();
        }
        assert_eq!(t.cancel(Some(9), 0).0, CancelOutcome::UnknownGoal);
        // By stamp: those accepted at or before it.
        let (o, c) = t.cancel(None, 200);
        assert_eq!((o, c), (CancelOutcome::Canceling, vec![(1, 100), (2, 200)]));
        // A canceling goal ends canceled, with no grasps, whatever its plan found: for the
        // result requests waiting as for those that come later.
        assert_eq!(t.result_request(1, (), t0), ResultNow::Later);
        let (state, result, waiting) = t.finish(1, answer(2), t0).unwrap();
        assert_eq!((state, waiting.len()), (GoalState::Canceled, 1));
        assert!(result.grasps.is_empty());
        match t.result_request(1, (), t0) {
            ResultNow::Ended(GoalState::Canceled, a) => assert!(a.grasps.is_empty()),
            other => panic!("{other:?}"),
        }
        assert_eq!(t.cancel(Some(1), 0).0, CancelOutcome::GoalTerminated);
        // Id and stamp zero: all that can still be canceled.
        let (o, c) = t.cancel(None, 0);
        assert_eq!((o, c), (CancelOutcome::Canceling, vec![(3, 300)]));
        assert_eq!(t.cancel(None, 0).0, CancelOutcome::Rejected);
        t.accept(4, 400, t0).unwrap();
        t.forget(4);
        assert_eq!(t.result_request(4, (), t0), ResultNow::Unknown);
    }

    #[test]
    fn the_table_stays_bounded() {
        let t0 = Instant::now();
        let mut t: GoalTable<u32, u32> = GoalTable::default();
        for id in 0..MAX_ACTIVE_GOALS as u32 {
            t.accept(id, 1, t0).unwrap();
        }
        assert_eq!(
            t.accept(99, 1, t0),
            Err(GoalRefusal::Busy(MAX_ACTIVE_GOALS))
        );
        for r in 0..MAX_RESULT_REQUESTS as u32 {
            assert_eq!(t.result_request(0, r, t0), ResultNow::Later);
        }
        assert_eq!(t.result_request(0, 99, t0), ResultNow::Unknown);
        // Ended goals beyond MAX_ENDED_GOALS go, oldest first.
        for id in 1000..1000 + 3 * MAX_ENDED_GOALS as u32 {
            t.finish(id - 1000, answer(1), t0);
            t.accept(id, 1, t0).unwrap();
            t.finish(id, answer(1), t0);
        }
        assert!(t.goals().count() <= MAX_ENDED_GOALS + MAX_ACTIVE_GOALS + 1);
    }
}
