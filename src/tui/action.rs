//! Everything that can happen to the app, as data: key presses are mapped to these, balance
//! readings and job results arrive as these, and tests drive the app with them. Serialisable so
//! a key flow can be written down (and replayed) as JSON.

use serde::{Deserialize, Serialize};

/// The screens, in tab order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Screen {
    Today,
    Inventory,
    Measurements,
    Pigments,
    Targets,
    Editor,
    Plan,
    Bench,
}

impl Screen {
    pub const ALL: [Screen; 8] = [
        Screen::Today,
        Screen::Inventory,
        Screen::Measurements,
        Screen::Pigments,
        Screen::Targets,
        Screen::Editor,
        Screen::Plan,
        Screen::Bench,
    ];
    pub fn title(self) -> &'static str {
        match self {
            Screen::Today => "Today",
            Screen::Inventory => "Inventory",
            Screen::Measurements => "Measurements",
            Screen::Pigments => "Pigments",
            Screen::Targets => "Targets",
            Screen::Editor => "Editor",
            Screen::Plan => "Plan",
            Screen::Bench => "Bench",
        }
    }
    /// Tab-bar names for narrow terminals (below 100 columns).
    pub fn short_title(self) -> &'static str {
        match self {
            Screen::Today => "Today",
            Screen::Inventory => "Stock",
            Screen::Measurements => "Meas",
            Screen::Pigments => "Pigm",
            Screen::Targets => "Targets",
            Screen::Editor => "Edit",
            Screen::Plan => "Plan",
            Screen::Bench => "Bench",
        }
    }
    /// The title the tab bar uses at this terminal width.
    pub fn tab_title(self, width: u16) -> &'static str {
        if width < 100 {
            self.short_title()
        } else {
            self.title()
        }
    }
    pub fn index(self) -> usize {
        Screen::ALL.iter().position(|s| *s == self).unwrap_or(0)
    }
}

/// A balance reading as the bench sees it (net grams after tare).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiveReading {
    pub grams: f64,
    /// tintlab's verdict together with the balance's own flag.
    pub stable: bool,
    pub raw: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    Quit,
    ToggleHelp,
    Goto(Screen),
    NextScreen,
    PrevScreen,
    Up,
    Down,
    Left,
    Right,
    /// Enter: open / pick / confirm depending on the screen.
    Select,
    /// Esc: close the overlay, leave the search, cancel.
    Back,
    /// Start typing a search (Inventory).
    Search,
    Type(char),
    Backspace,
    /// Bench: tare the balance.
    Tare,
    /// Bench, simulated balance only: pour the current target onto the pan.
    SimPour,
    /// Bench: record the reading (only inside tolerance and stable).
    Confirm,
    /// Bench: record the reading although it is outside tolerance (flagged in the record).
    ConfirmOverride,
    /// Bench: take the re-optimised remaining amounts shown for a stuck step.
    AcceptProposal,
    /// Bench: decline the re-optimisation (accept the deviation, best rescaling).
    DeclineProposal,
    /// Measurements: move the fit range's start / end by one profile point.
    FitStartLeft,
    FitStartRight,
    FitEndLeft,
    FitEndRight,
    /// Targets: compute a recipe for the selected target (off the UI thread).
    ComputeRecipe,
    /// Measurements: import a file or capture (opens a path prompt).
    ImportFile,
    /// Measurements: fit the selected measurement over its fit range; Pigments: refit the set
    /// from the dilution database.
    Fit,
    /// Store the result on screen (Measurements: the import; Pigments: the refitted set).
    SaveResult,
    /// Editor: back to the recipe the last applied variation came from.
    Undo,
    /// Plan: open / close the batch builder.
    NewBatch,
    /// Plan builder: part mass of the recipe under the cursor up / down.
    MoreMass,
    LessMass,
    /// Plan builder: plan the picked recipes (off the UI thread).
    PlanBatch,
    /// Plan: print the protocol and labels as PDF.
    Print,
    /// Cancel the running job.
    CancelJob,
    /// Reload the lab database.
    Reload,
    // ---- not from keys -------------------------------------------------------------------
    Reading(LiveReading),
    BalanceFault(String),
    /// Bench: the confirmed weighing was committed (the status text) or not (why).
    BenchRecorded(Result<String, String>),
    /// Bench: the re-optimisation of a stuck step, or why there is none.
    BenchProposal(Result<Box<tintlab_bench::Proposal>, String>),
    Resize(u16, u16),
}
