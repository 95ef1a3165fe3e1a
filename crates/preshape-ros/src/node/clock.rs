//! The time the node reads: the wall clock, or with `use_sim_time` the latest `/clock`
//! (rosgraph_msgs/Clock) as every ROS 2 node reads it then.

/// The wall clock, ns since the epoch (0 before 1970): what a cloud's stamp is checked against.
pub(crate) fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// The node's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum NodeClock {
    /// The wall clock.
    Wall,
    /// Simulated time: the latest `/clock`, ns (`None` until the first).
    Sim(Option<u64>),
}

/// What a `/clock` message did to simulated time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Tick {
    /// The first time the node has.
    First,
    /// On, or the same.
    On,
    /// Back from the time before (ns): a bag looped or a simulation reset.
    Back(u64),
}

impl NodeClock {
    pub(crate) fn new(use_sim_time: bool) -> Self {
        match use_sim_time {
            true => NodeClock::Sim(None),
            false => NodeClock::Wall,
        }
    }

    /// Now, ns since the epoch; `None` while simulated time has had no `/clock`.
    pub(crate) fn now(&self) -> Option<u64> {
        match self {
            NodeClock::Wall => Some(wall_ns()),
            NodeClock::Sim(t) => *t,
        }
    }

    /// Takes a `/clock` time, ns (ignored on the wall clock).
    pub(crate) fn tick(&mut self, t: u64) -> Tick {
        match self {
            NodeClock::Wall => Tick::On,
            NodeClock::Sim(now) => {
                let before = now.replace(t);
                match before {
                    None => Tick::First,
                    Some(b) if t < b => Tick::Back(b),
                    Some(_) => Tick::On,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_time_is_the_latest_clock_and_says_when_it_goes_back() {
        let mut c = NodeClock::new(true);
        assert_eq!(c.now(), None);
        assert_eq!(c.tick(5), Tick::First);
        assert_eq!(c.tick(7), Tick::On);
        assert_eq!(c.tick(7), Tick::On);
        assert_eq!(c.tick(3), Tick::Back(7));
        assert_eq!(c.now(), Some(3));
        let mut w = NodeClock::new(false);
        assert_eq!(w.tick(3), Tick::On);
        assert!(w.now().unwrap() > 1_600_000_000_000_000_000);
    }
}
