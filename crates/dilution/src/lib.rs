//! tintlab's dilution planner (paper section 9, "Hierarchical Dilution").
//!
//! Pigment amounts in a recipe are far below what a balance weighs (0.00012 % of a 300 g part is
//! 0.36 mg), so each pigment reaches its concentration through a ladder of dilutions of a 5 %
//! master batch with base silicone, and ladders shared by several recipes are made once. Given a
//! batch of recipes, the shelf stock and the lab's [`Rules`], [`plan`] returns a [`Plan`]: a DAG of
//! mixing steps in working order with the expected error of every pigment in every part.
//!
//! Pure and deterministic: no I/O beyond the serde types.

pub mod accuracy;
mod error;
mod ladder;
pub mod plan;
mod planner;
pub mod render;
mod request;
mod rules;

pub use error::PlanError;
pub use plan::{
    batch_id, Dropped, Input, Leftover, Material, MaterialKind, Part, Plan, SourceKind, Step,
    StepKind, StockSkip, StockUse, PLAN_FORMAT_VERSION,
};
pub use planner::plan;
pub use request::{BatchItem, PlanRequest, ShelfStock};
pub use rules::{Rules, PAPER_PIGMENTS};
