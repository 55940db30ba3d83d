//! The simulated balance's mechanics: the true load on the pan (pours deliver it over time), the
//! indicated value that follows it with a first-order lag (time constant a tenth of the settle
//! time, so a step settles to the last digit in about the settle time), drift, noise at the last
//! digit, tare and zero, and the balance's own stability flag.

use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// An addition spread over time.
#[derive(Debug, Clone)]
struct Pour {
    start: Instant,
    duration: Duration,
    grams: f64,
    delivered_g: f64,
}

/// What the display would show now, before formatting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Display {
    /// Net value in grams, rounded to the readability.
    pub net_g: f64,
    /// Gross value (load since the last zero), grams.
    pub gross_g: f64,
    pub stable: bool,
}

#[derive(Debug, Clone)]
pub struct Pan {
    pub resolution_g: f64,
    pub settle: Duration,
    pub drift_g_per_s: f64,
    /// Noise amplitude in digits of the readability (uniform, ±half this many digits).
    pub noise_digits: f64,
    load_g: f64,
    indicated_g: f64,
    pours: Vec<Pour>,
    last_update: Instant,
    drift_g: f64,
    zero_g: f64,
    tare_g: f64,
    unstable_until: Option<Instant>,
    rng: Xoshiro256PlusPlus,
}

impl Pan {
    pub fn new(resolution_g: f64, settle: Duration, seed: u64, now: Instant) -> Self {
        Pan {
            resolution_g,
            settle,
            drift_g_per_s: 0.0,
            noise_digits: 1.0,
            load_g: 0.0,
            indicated_g: 0.0,
            pours: Vec::new(),
            last_update: now,
            drift_g: 0.0,
            zero_g: 0.0,
            tare_g: 0.0,
            unstable_until: None,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// The true mass on the pan (what pours and additions have delivered so far), grams.
    pub fn load_g(&self) -> f64 {
        self.load_g
    }

    /// Mass still to come from pours in progress, grams.
    pub fn pouring_g(&self) -> f64 {
        self.pours.iter().map(|p| p.grams - p.delivered_g).sum()
    }

    pub fn tare_g(&self) -> f64 {
        self.tare_g
    }

    pub fn add(&mut self, now: Instant, grams: f64) {
        self.update(now);
        self.load_g += grams;
    }

    pub fn set_load(&mut self, now: Instant, grams: f64) {
        self.update(now);
        self.load_g = grams;
    }

    pub fn pour(&mut self, now: Instant, grams: f64, duration: Duration) {
        self.update(now);
        if duration.is_zero() {
            self.load_g += grams;
        } else {
            self.pours.push(Pour {
                start: now,
                duration,
                grams,
                delivered_g: 0.0,
            });
        }
    }

    pub fn unstable_for(&mut self, now: Instant, d: Duration) {
        self.unstable_until = Some(now + d);
    }

    /// Advance the mechanics to `now`.
    pub fn update(&mut self, now: Instant) {
        let dt = now
            .saturating_duration_since(self.last_update)
            .as_secs_f64();
        self.last_update = now;
        for p in &mut self.pours {
            let frac = (now.saturating_duration_since(p.start).as_secs_f64()
                / p.duration.as_secs_f64())
            .min(1.0);
            let d = p.grams * frac;
            self.load_g += d - p.delivered_g;
            p.delivered_g = d;
        }
        self.pours.retain(|p| p.delivered_g != p.grams);
        let tau = (self.settle.as_secs_f64() / 10.0).max(1e-3);
        let alpha = 1.0 - (-dt / tau).exp();
        self.indicated_g += (self.load_g - self.indicated_g) * alpha;
        if (self.indicated_g - self.load_g).abs() < 0.05 * self.resolution_g {
            self.indicated_g = self.load_g;
        }
        self.drift_g += self.drift_g_per_s * dt;
    }

    fn settled(&self, now: Instant) -> bool {
        self.pours.is_empty()
            && (self.indicated_g - self.load_g).abs() < 0.5 * self.resolution_g
            && self.unstable_until.is_none_or(|t| now >= t)
    }

    /// Gross value without noise (the zero point removed), grams.
    fn gross_exact(&self) -> f64 {
        self.indicated_g + self.drift_g - self.zero_g
    }

    pub fn display(&mut self, now: Instant) -> Display {
        self.update(now);
        let stable = self.settled(now);
        let mut noise = self.noise_digits * self.resolution_g * (self.rng.random::<f64>() - 0.5);
        if !stable && self.unstable_until.is_some_and(|t| now < t) {
            // A draught: a wobble of several digits.
            noise += 6.0 * self.resolution_g * (self.rng.random::<f64>() - 0.5);
        }
        let gross = self.gross_exact() + noise;
        let round = |v: f64| (v / self.resolution_g).round() * self.resolution_g;
        Display {
            net_g: round(gross - self.tare_g),
            gross_g: round(gross),
            stable,
        }
    }

    /// Tare: the current gross becomes the tare. Returns the tare value, grams.
    pub fn tare(&mut self, now: Instant) -> f64 {
        self.update(now);
        let g = self.gross_exact();
        self.tare_g = (g / self.resolution_g).round() * self.resolution_g;
        self.tare_g
    }

    /// Zero: the current load becomes the zero point, the tare is cleared.
    pub fn zero(&mut self, now: Instant) {
        self.update(now);
        self.zero_g = self.indicated_g + self.drift_g;
        self.tare_g = 0.0;
    }
}
