//! tintlab's own stability judgement, kept apart from the balance's flag: a reading is stable when
//! every reading over the last `window` lies within `spread_g`, and the readings cover the whole
//! window. Balances in streaming mode rarely flag "stable"; this judgement does not depend on it.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The judgement's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityConfig {
    /// Largest max-minus-min of the readings in the window, in grams.
    pub spread_g: f64,
    /// How long the readings must stay within the spread.
    pub window: Duration,
}

impl Default for StabilityConfig {
    /// Two digits of a 0.01 g balance for one second.
    fn default() -> Self {
        StabilityConfig {
            spread_g: 0.02,
            window: Duration::from_secs(1),
        }
    }
}

/// Readings of the last window.
#[derive(Debug, Clone)]
pub struct StabilityJudge {
    config: StabilityConfig,
    readings: VecDeque<(Instant, f64)>,
}

impl StabilityJudge {
    pub fn new(config: StabilityConfig) -> Self {
        StabilityJudge {
            config,
            readings: VecDeque::new(),
        }
    }

    pub fn config(&self) -> StabilityConfig {
        self.config
    }

    /// Forget the history (after an error, a tare, a reconnect: the next readings start afresh).
    pub fn reset(&mut self) {
        self.readings.clear();
    }

    /// Record a reading and judge it.
    pub fn push(&mut self, at: Instant, grams: f64) -> bool {
        if self.readings.back().is_some_and(|(t, _)| at < *t) {
            // A clock going backwards cannot happen with Instant, but a caller's stale timestamp
            // can: start over rather than judge an unordered window.
            self.readings.clear();
        }
        self.readings.push_back((at, grams));
        let start = at.checked_sub(self.config.window);
        // Keep one reading at or before the window's start, so coverage of the window shows.
        while let (Some(start), Some(second)) = (start, self.readings.get(1)) {
            if second.0 <= start {
                self.readings.pop_front();
            } else {
                break;
            }
        }
        let covered = match (start, self.readings.front()) {
            (Some(start), Some(first)) => first.0 <= start,
            _ => false,
        };
        if !covered {
            return false;
        }
        let (lo, hi) = self
            .readings
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, g)| {
                (lo.min(*g), hi.max(*g))
            });
        hi - lo <= self.config.spread_g + 1e-9
    }
}
