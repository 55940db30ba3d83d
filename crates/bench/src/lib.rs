//! tintlab's bench workflow: the pure state machine that leads a technician through a
//! dilution [`Plan`](tintlab_dilution::Plan) one addition at a time.
//!
//! For every addition it says which container to place, when to tare, what to add and how much,
//! and the tolerance band (the planner's per-weighing balance accuracy). It consumes balance
//! readings, balance faults and the technician's keys as plain values ([`Event`]), and answers
//! with what the runner must do ([`Effect`]: tare, record a weighing, record a decision). After an addition lands
//! outside tolerance it recomputes the targets that follow ([`recompute`]); when the ratios cannot
//! be restored it asks for the part's recipe to be re-optimised with the poured amounts fixed
//! ([`reoptimise`], computed by the runner with the forward model it loads) and waits for the
//! technician to accept the preview or decline it. No I/O.

mod machine;
pub mod recompute;
pub mod reoptimise;
mod view;

pub use machine::{
    Confirmed, Decision, Effect, Event, Key, Machine, MachineError, Phase, ProposalState, Recorded,
    Taken,
};
pub use recompute::{Retarget, Unrestorable};
pub use reoptimise::{propose, Context, Proposal, ReoptimiseError, ReoptimiseRequest};
pub use view::{AdditionView, Band, View};
