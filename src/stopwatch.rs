//! Wall-clock time of the host's phases (loading, creating the device and the passes, a frame's submission and
//! readback, writing), reported beside the GPU's per-pass times: what a run spends outside the GPU.

use std::time::Instant;

/// One phase: its name and wall-clock milliseconds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HostPhase {
    pub phase: &'static str,
    pub ms: f64,
}

/// Laps of consecutive phases.
#[derive(Clone, Debug)]
pub struct Stopwatch {
    last: Instant,
    pub phases: Vec<HostPhase>,
}

impl Default for Stopwatch {
    fn default() -> Self {
        Self::new()
    }
}

impl Stopwatch {
    pub fn new() -> Self {
        Self {
            last: Instant::now(),
            phases: Vec::new(),
        }
    }

    /// Ends phase `phase`, begun at the last lap (or at the start).
    pub fn lap(&mut self, phase: &'static str) {
        let now = Instant::now();
        self.phases.push(HostPhase {
            phase,
            ms: (now - self.last).as_secs_f64() * 1e3,
        });
        self.last = now;
    }

    /// Appends `phases` (measured by another stopwatch in between) and restarts the lap after them.
    pub fn extend(&mut self, phases: &[HostPhase]) {
        self.phases.extend_from_slice(phases);
        self.last = Instant::now();
    }

    pub fn total_ms(&self) -> f64 {
        self.phases.iter().map(|p| p.ms).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_are_consecutive_phases() {
        let mut watch = Stopwatch::new();
        std::thread::sleep(std::time::Duration::from_millis(5));
        watch.lap("first");
        watch.extend(&[HostPhase {
            phase: "elsewhere",
            ms: 2.0,
        }]);
        watch.lap("second");
        let names: Vec<_> = watch.phases.iter().map(|p| p.phase).collect();
        assert_eq!(names, ["first", "elsewhere", "second"]);
        assert!(watch.phases[0].ms >= 5.0 && watch.total_ms() >= 7.0);
    }
}
