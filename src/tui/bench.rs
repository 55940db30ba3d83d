//! The bench screen's logic while the bench workflow crate (issue 8) is not available: which
//! addition of which plan step comes next, from the plan and the weighings already recorded,
//! and where the live reading stands against the target and its tolerance. Pure: no I/O.
//!
//! It does not recompute the rest of the plan after an over-pour (issue 8's state machine
//! will); an out-of-tolerance reading can only be recorded with an explicit override, which
//! the record flags.

use tintlab_dilution::{Input, Plan, SourceKind, Step, StepKind};
use tintlab_store::{
    Container, ContainerKind, ContainerState, Lot, MaterialKind, PlanProgress, Source,
};

/// The next addition of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct NextAddition {
    pub step_index: usize,
    pub input_index: usize,
    pub step_id: String,
    /// The container the step fills.
    pub container: String,
    pub container_kind: ContainerKind,
    pub what: String,
    pub target_g: f64,
    pub tolerance_g: f64,
    /// The last addition of its step: confirming it marks the step done.
    pub completes_step: bool,
}

/// Where a reading stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Band {
    Below,
    Inside,
    Above,
}

pub fn band(reading_g: f64, target_g: f64, tolerance_g: f64) -> Band {
    // Compare on the balance's 0.1 mg grid so 12.35 against 12.30 +- 0.05 counts as inside.
    let d = ((reading_g - target_g) * 1e4).round() / 1e4;
    if d < -tolerance_g {
        Band::Below
    } else if d > tolerance_g {
        Band::Above
    } else {
        Band::Inside
    }
}

/// The tolerance of one addition: the plan's balance accuracy (the error every weighing is
/// given in the planner's error propagation).
pub fn tolerance_g(plan: &Plan) -> f64 {
    plan.rules.balance_accuracy_g
}

pub fn next_addition(plan: &Plan, progress: &PlanProgress) -> Option<NextAddition> {
    for (si, step) in plan.steps.iter().enumerate() {
        if progress.is_done(&step.id) {
            continue;
        }
        let made = progress
            .weighings_for(&step.id)
            .filter(|w| w.corrects.is_none())
            .count();
        let ii = made.min(step.inputs.len().saturating_sub(1));
        let input = step.inputs.get(ii)?;
        return Some(NextAddition {
            step_index: si,
            input_index: ii,
            step_id: step.id.clone(),
            container: step.label.clone(),
            container_kind: container_kind(step),
            what: plan.source_name(input),
            target_g: input.grams,
            tolerance_g: tolerance_g(plan),
            completes_step: ii + 1 == step.inputs.len(),
        });
    }
    None
}

pub fn container_kind(step: &Step) -> ContainerKind {
    match step.kind {
        StepKind::FinalMix => ContainerKind::FinalMix,
        StepKind::Dilution | StepKind::ExactDilution => ContainerKind::Dilution,
    }
}

/// Which container or lot of the inventory an input draws from. Master batches, base and
/// catalyst are found by what they are (an open master batch of the pigment, the open base
/// stock with the most left, the newest unexpired catalyst lot).
pub fn resolve_source(
    plan: &Plan,
    input: &Input,
    containers: &[Container],
    lots: &[Lot],
) -> Result<Source, String> {
    match input.source {
        SourceKind::Stock => Ok(Source::container(&input.from)),
        SourceKind::Step => plan
            .step(&input.from)
            .map(|s| Source::container(&s.label))
            .ok_or_else(|| format!("the plan names an unknown step {}", input.from)),
        SourceKind::Material => {
            let open = || {
                containers
                    .iter()
                    .filter(|c| c.state == ContainerState::Open)
            };
            if let Some(pigment) = input.from.strip_prefix("master:") {
                open()
                    .filter(|c| {
                        c.kind == ContainerKind::MasterBatch
                            && c.pigment_fractions().contains_key(pigment)
                    })
                    .max_by(|a, b| a.mass_g.total_cmp(&b.mass_g))
                    .map(|c| Source::container(&c.label))
                    .ok_or_else(|| {
                        format!(
                            "no open master batch of {pigment} in the inventory; make one first"
                        )
                    })
            } else if input.from == "base" {
                open()
                    .filter(|c| c.kind == ContainerKind::BaseStock)
                    .max_by(|a, b| a.mass_g.total_cmp(&b.mass_g))
                    .map(|c| Source::container(&c.label))
                    .ok_or_else(|| {
                        "no open base stock container in the inventory; register one first"
                            .to_string()
                    })
            } else if input.from == "catalyst" {
                lots.iter()
                    .filter(|l| l.material_kind == MaterialKind::CatalystB)
                    .max_by_key(|l| l.received)
                    .map(|l| Source::lot(&l.material, &l.lot_number))
                    .ok_or_else(|| "no catalyst lot in the inventory; add one first".to_string())
            } else {
                Err(format!("the plan names an unknown material {}", input.from))
            }
        }
    }
}
