//! What the bench screen shows: a plain, serialisable snapshot of the state machine that the TUI
//! draws and the headless runner prints.

use serde::Serialize;

use crate::machine::{Confirmed, Phase, ProposalState};

/// Where the live reading stands against the target and its tolerance band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Band {
    Below,
    Inside,
    Above,
}

impl Band {
    /// Compare on a 0.1 mg grid so that a reading exactly on the band edge counts as inside.
    pub fn of(reading_g: f64, target_g: f64, tolerance_g: f64) -> Band {
        let d = ((reading_g - target_g) * 1e4).round() / 1e4;
        if d < -tolerance_g {
            Band::Below
        } else if d > tolerance_g {
            Band::Above
        } else {
            Band::Inside
        }
    }
}

/// One addition of the current step: its target now (recomputed after every confirmed one),
/// the plan's, and the confirmed mass once weighed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdditionView {
    pub name: String,
    pub target_g: f64,
    pub planned_g: f64,
    pub weighed_g: Option<f64>,
    pub current: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct View {
    pub phase: Phase,
    /// Every addition of the current step (empty when the plan is done).
    pub additions: Vec<AdditionView>,
    /// The re-optimisation preview while a step is stuck (`none` otherwise).
    pub proposal: ProposalState,
    pub done_steps: usize,
    pub total_steps: usize,
    /// Index and id of the current step (`None` when the plan is done).
    pub step_index: Option<usize>,
    pub step_id: Option<String>,
    /// The container this step fills (its label) and the addition within the step.
    pub container_label: Option<String>,
    pub addition_index: Option<usize>,
    pub additions_in_step: Option<usize>,
    /// What to add, readable, and its target and band, g.
    pub source_name: Option<String>,
    pub target_g: Option<f64>,
    pub tolerance_g: f64,
    /// The live net reading, g, its stability, and where it stands.
    pub live_g: Option<f64>,
    pub live_stable: bool,
    pub band: Option<Band>,
    /// Confirm is allowed now without an override.
    pub can_confirm: bool,
    /// One line saying what to do next.
    pub instruction: String,
    pub last_confirmed: Option<Confirmed>,
    /// Recomputations and warnings so far, newest last.
    pub notices: Vec<String>,
}
