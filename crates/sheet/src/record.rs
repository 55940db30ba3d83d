//! Recorded weighings: the input of the completed record. The bench writes one JSON list per
//! batch; each entry says which addition of which step was weighed, what the balance read,
//! when and by whom, and whether the rest of the plan was re-optimised after it.

use serde::{Deserialize, Serialize};
use tintlab_dilution::Plan;

use crate::error::{Result, SheetError};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedWeighing {
    /// Step id (`s1`, ...).
    pub step: String,
    /// Index of the addition in the step's `inputs` (0 = the first one weighed).
    pub input: usize,
    /// What the balance read once stable, g.
    pub actual_g: f64,
    /// When (ISO 8601; printed as given, the time of day is shown in the table).
    pub time: String,
    /// Initials or name of whoever weighed.
    pub operator: String,
    /// The remaining steps were re-planned after this weighing (an over-pour absorbed).
    #[serde(default)]
    pub reoptimised: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// Parse a JSON list of recorded weighings and check each names a step and input of `plan`
/// and a plausible mass.
pub fn parse_recorded(json: &str, plan: &Plan) -> Result<Vec<RecordedWeighing>> {
    let list: Vec<RecordedWeighing> = serde_json::from_str(json)?;
    for (i, w) in list.iter().enumerate() {
        let step = plan.step(&w.step).ok_or_else(|| SheetError::Record {
            index: i,
            message: format!("step `{}` is not in the plan", w.step),
        })?;
        if w.input >= step.inputs.len() {
            return Err(SheetError::Record {
                index: i,
                message: format!(
                    "step {} has {} additions, input {} does not exist",
                    w.step,
                    step.inputs.len(),
                    w.input
                ),
            });
        }
        if !w.actual_g.is_finite() || w.actual_g < 0.0 {
            return Err(SheetError::Record {
                index: i,
                message: format!("actual_g {} is not a mass in grams", w.actual_g),
            });
        }
    }
    Ok(list)
}
