//! tintlab's bench workflow (issue 8): the pure state machine that leads a technician through a
//! dilution [`Plan`](tintlab_dilution::Plan) one addition at a time.
//!
//! For every addition it says which container to place, when to tare, what to add and how much,
//! and the tolerance band (the planner's per-weighing balance accuracy). It consumes balance
//! readings, balance faults and the technician's keys as plain values ([`Event`]), and answers
//! with what the runner must do ([`Effect`]: tare, record a weighing). After an addition lands
//! outside tolerance it recomputes the targets that follow ([`recompute`]), or flags that the
//! part's recipe must be re-optimised with the poured amount fixed. No I/O.

mod machine;
pub mod recompute;
mod view;

pub use machine::{Confirmed, Effect, Event, Key, Machine, MachineError, Phase};
pub use recompute::{Retarget, Unrestorable};
pub use view::{Band, View};
