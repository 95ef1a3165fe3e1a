//! Segmentation and planning off the DDS event loop, one job at a time. Two kinds of job wait:
//! the stream's newest pair (one slot; a newer pair replaces the waiting one, counted), and the
//! clouds that action goals brought (a short queue, planned first, never replaced: each has a
//! caller). Memory stays bounded: one job planning, one pair and at most
//! [`MAX_REQUEST_JOBS`] clouds waiting.

use crate::node::params::NodeParams;
use crate::node::requests::Source;
use crate::session::Job;
use crate::session::PairOutput;
use crate::RosError;
use preshape_core::config::PlannerConfig;
use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex};

/// Clouds from goals waiting to be planned, at most.
pub const MAX_REQUEST_JOBS: usize = 4;

#[derive(Default)]
struct Slot {
    stream: Option<(u64, Arc<Job>)>,
    requests: VecDeque<(u64, Job)>,
    replaced: u64,
    stop: bool,
    /// Parameters set while the node runs, for the jobs after the one planning.
    update: Option<NodeParams>,
}

/// A job's plan, or why it failed, with where the job came from.
pub type JobResult = (Source, Result<PairOutput, RosError>);

/// The worker thread and its queue.
pub struct Worker {
    slot: Arc<(Mutex<Slot>, Condvar)>,
    thread: std::thread::JoinHandle<()>,
}

impl Worker {
    /// Starts the thread; plans come back on the receiver.
    pub fn spawn(params: NodeParams) -> (Self, tokio::sync::mpsc::Receiver<JobResult>) {
        let slot = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
        let (tx, rx) = tokio::sync::mpsc::channel::<JobResult>(4);
        let shared = slot.clone();
        let thread = std::thread::spawn(move || {
            let mut params = params;
            let mut cfg: PlannerConfig = params.planner_config();
            while let Some((source, job, update)) = Self::next(&shared) {
                if let Some(p) = update {
                    (cfg, params) = (p.planner_config(), p);
                }
                let res = job.plan(
                    &params.planning_frame,
                    &cfg,
                    &params.segmentation,
                    params.max_points,
                );
                if tx.blocking_send((source, res)).is_err() {
                    return;
                }
            }
        });
        (Worker { slot, thread }, rx)
    }

    /// The next job (goals' clouds first) with any parameters set since the last, or `None`
    /// once stopped.
    #[allow(clippy::type_complexity)]
    fn next(slot: &(Mutex<Slot>, Condvar)) -> Option<(Source, Arc<Job>, Option<NodeParams>)> {
        let (m, cv) = slot;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        while s.stream.is_none() && s.requests.is_empty() && !s.stop {
            s = cv.wait(s).unwrap_or_else(|p| p.into_inner());
        }
        if s.stop {
            return None;
        }
        let update = s.update.take();
        if let Some((n, job)) = s.requests.pop_front() {
            return Some((Source::Request(n), Arc::new(job), update));
        }
        s.stream
            .take()
            .map(|(n, job)| (Source::Stream(n), job, update))
    }

    /// Parameters for the jobs from the next one on (the one planning keeps its own).
    pub fn update(&self, params: NodeParams) {
        let (m, _) = &*self.slot;
        m.lock().unwrap_or_else(|p| p.into_inner()).update = Some(params);
    }

    /// Hands the stream's pair number `n` to the worker; returns how many waiting pairs have
    /// been replaced so far when this one replaced another.
    pub fn offer_pair(&self, n: u64, job: Arc<Job>) -> Option<u64> {
        let (m, cv) = &*self.slot;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        let replaced = s.stream.replace((n, job)).is_some();
        if replaced {
            s.replaced += 1;
        }
        cv.notify_one();
        replaced.then_some(s.replaced)
    }

    /// Queues request number `n`'s cloud; gives the job back when [`MAX_REQUEST_JOBS`] wait.
    pub fn offer_request(&self, n: u64, job: Job) -> Result<(), Job> {
        let (m, cv) = &*self.slot;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        if s.requests.len() >= MAX_REQUEST_JOBS {
            return Err(job);
        }
        s.requests.push_back((n, job));
        cv.notify_one();
        Ok(())
    }

    /// Stops the thread after the job it is planning.
    pub fn stop(self) {
        let (m, cv) = &*self.slot;
        m.lock().unwrap_or_else(|p| p.into_inner()).stop = true;
        cv.notify_all();
        let _ = self.thread.join();
    }
}
