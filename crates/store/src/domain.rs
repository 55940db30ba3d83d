//! The inventory's domain types: what the API takes and returns. Masses are grams (`_g`),
//! compositions mass fractions (0.05 = 5 %) of the container's whole contents.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use chrono::{DateTime, NaiveDate, Utc};
use serde::{Deserialize, Serialize};

use crate::error::StoreError;

pub type MaterialId = i64;
pub type LotId = i64;
pub type ContainerId = i64;
pub type WeighingId = i64;
pub type PlanId = i64;

macro_rules! text_enum {
    ($(#[$m:meta])* $name:ident { $($variant:ident => $text:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum $name { $($variant),+ }
        impl $name {
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            pub fn as_str(self) -> &'static str { match self { $($name::$variant => $text),+ } }
        }
        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result { f.write_str(self.as_str()) }
        }
        impl FromStr for $name {
            type Err = StoreError;
            fn from_str(s: &str) -> Result<Self, StoreError> {
                match s { $($text => Ok($name::$variant),)+ _ => Err(StoreError::Invalid(format!(
                    concat!("'{}' is not a ", stringify!($name), "; use one of: {}"), s,
                    [$($text),+].join(", ")))) }
            }
        }
    };
}

text_enum!(
    /// What a material is: a pigment, the base silicone (part A) or its catalyst (part B).
    MaterialKind { Pigment => "pigment", BaseA => "base_a", CatalystB => "catalyst_b" }
);
text_enum!(
    /// What a container holds.
    ContainerKind {
        MasterBatch => "master_batch",
        Dilution => "dilution",
        BaseStock => "base_stock",
        FinalMix => "final_mix",
        CuredSample => "cured_sample",
    }
);
text_enum!(
    /// Where a container is in its life. Only `open` containers are weighed into or taken from.
    ContainerState { Open => "open", UsedUp => "used_up", Discarded => "discarded", Cured => "cured" }
);
text_enum!(
    /// A plan's status.
    PlanStatus { Draft => "draft", Active => "active", Done => "done", Abandoned => "abandoned" }
);

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub id: MaterialId,
    /// For pigments, the pigment's key in pigment sets and recipes (e.g. "white").
    pub name: String,
    pub kind: MaterialKind,
    pub supplier: Option<String>,
    /// A colour reference such as "Pantone White C".
    pub colour_ref: Option<String>,
    /// Part A : part B by mass (10 = 10:1), for catalysts.
    pub mix_ratio_a_per_b: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewMaterial {
    pub name: String,
    pub kind: MaterialKind,
    pub supplier: Option<String>,
    pub colour_ref: Option<String>,
    /// For a catalyst; `None` means the default 10:1.
    pub mix_ratio_a_per_b: Option<f64>,
}

impl NewMaterial {
    pub fn new(name: impl Into<String>, kind: MaterialKind) -> Self {
        NewMaterial {
            name: name.into(),
            kind,
            supplier: None,
            colour_ref: None,
            mix_ratio_a_per_b: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lot {
    pub id: LotId,
    pub material: String,
    pub material_kind: MaterialKind,
    pub lot_number: String,
    pub received: NaiveDate,
    pub expiry: Option<NaiveDate>,
}

impl Lot {
    pub fn is_expired_on(&self, day: NaiveDate) -> bool {
        self.expiry.is_some_and(|e| e < day)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewLot {
    pub material: String,
    pub lot_number: String,
    pub received: NaiveDate,
    pub expiry: Option<NaiveDate>,
}

/// One material's share of a container.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Component {
    pub material: String,
    pub kind: MaterialKind,
    pub mass_g: f64,
    /// Mass fraction of the container's contents.
    pub fraction: f64,
}

/// Where a container's contents came from: a parent container or a material lot, with the net
/// grams taken from it (corrections included).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parent {
    pub source: SourceRef,
    pub taken_g: f64,
}

/// A weighing's source as stored.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum SourceRef {
    Container {
        label: String,
    },
    Lot {
        material: String,
        lot_number: String,
    },
}

impl fmt::Display for SourceRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SourceRef::Container { label } => f.write_str(label),
            SourceRef::Lot {
                material,
                lot_number,
            } => write!(f, "{material} lot {lot_number}"),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Container {
    pub id: ContainerId,
    pub label: String,
    pub kind: ContainerKind,
    pub state: ContainerState,
    pub mass_g: f64,
    /// Bumped on every change of mass or state.
    pub version: i64,
    /// Every material in the container, largest first.
    pub components: Vec<Component>,
    pub parents: Vec<Parent>,
    pub location: Option<String>,
    pub made_by: Option<String>,
    pub created: DateTime<Utc>,
    pub note: Option<String>,
}

impl Container {
    /// Mass fraction per material (all materials, base included), summing to 1 for a non-empty container.
    pub fn composition(&self) -> BTreeMap<String, f64> {
        self.components
            .iter()
            .map(|c| (c.material.clone(), c.fraction))
            .collect()
    }
    /// Mass fraction per pigment only (the recipe view; the silicone is the rest).
    pub fn pigment_fractions(&self) -> BTreeMap<String, f64> {
        self.components
            .iter()
            .filter(|c| c.kind == MaterialKind::Pigment)
            .map(|c| (c.material.clone(), c.fraction))
            .collect()
    }
}

/// What a new container is, for weighings that create it and for registering stock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewContainer {
    pub kind: ContainerKind,
    pub location: Option<String>,
    pub made_by: Option<String>,
    pub note: Option<String>,
}

impl NewContainer {
    pub fn of_kind(kind: ContainerKind) -> Self {
        NewContainer {
            kind,
            location: None,
            made_by: None,
            note: None,
        }
    }
}

/// The contents of stock that exists before tintlab knew of it (registration, CSV import): the
/// only place a composition is typed rather than computed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpeningContents {
    pub mass_g: f64,
    /// Mass fraction per material name; must be finite, >= 0, and sum to at most 1.
    pub fractions: BTreeMap<String, f64>,
    /// The material that makes up the rest when the fractions sum below 1. `None`: the only
    /// `base_a` material, if there is exactly one.
    pub remainder: Option<String>,
}

/// Where a weighing takes its mass from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Source {
    /// A container; `seen_mass_g` is the mass the caller based the weighing on. When given, the
    /// weighing is refused if the container changed since (another process took from it).
    Container {
        label: String,
        seen_mass_g: Option<f64>,
    },
    /// A material lot straight from the supplier's jar (its mass is not tracked).
    Lot {
        material: String,
        lot_number: String,
    },
}

impl Source {
    pub fn container(label: impl Into<String>) -> Self {
        Source::Container {
            label: label.into(),
            seen_mass_g: None,
        }
    }
    pub fn lot(material: impl Into<String>, lot_number: impl Into<String>) -> Self {
        Source::Lot {
            material: material.into(),
            lot_number: lot_number.into(),
        }
    }
}

/// Where a weighing puts its mass: an existing container, or a new one made with this label
/// when `create` is given and the label is not yet in use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    pub label: String,
    pub create: Option<NewContainer>,
    /// Guard against stale reads of the destination, as for sources.
    pub seen_mass_g: Option<f64>,
}

impl Target {
    pub fn existing(label: impl Into<String>) -> Self {
        Target {
            label: label.into(),
            create: None,
            seen_mass_g: None,
        }
    }
    pub fn new_or_existing(label: impl Into<String>, kind: ContainerKind) -> Self {
        Target {
            label: label.into(),
            create: Some(NewContainer::of_kind(kind)),
            seen_mass_g: None,
        }
    }
}

/// One confirmed weighing, as the bench hands it over.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewWeighing {
    pub plan_id: Option<PlanId>,
    pub step_id: Option<String>,
    /// Mark the plan step done in the same transaction (its last addition).
    pub completes_step: bool,
    pub source: Source,
    pub target: Target,
    pub target_g: Option<f64>,
    pub actual_g: f64,
    /// The reading was stable (balance flag and tintlab's judgement) when confirmed.
    pub stable: bool,
    pub raw_frames: Vec<String>,
    pub balance_id: Option<String>,
    pub operator: String,
    pub note: Option<String>,
}

impl NewWeighing {
    /// A weighing with no plan, no balance frames and a stable reading.
    pub fn simple(
        source: Source,
        target: Target,
        actual_g: f64,
        operator: impl Into<String>,
    ) -> Self {
        NewWeighing {
            plan_id: None,
            step_id: None,
            completes_step: false,
            source,
            target,
            target_g: None,
            actual_g,
            stable: true,
            raw_frames: vec![],
            balance_id: None,
            operator: operator.into(),
            note: None,
        }
    }
}

/// A correction of an earlier weighing: the amount that really went in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewCorrection {
    pub corrects: WeighingId,
    /// The corrected total for that weighing (may be 0: nothing went in).
    pub actual_g: f64,
    pub stable: bool,
    pub raw_frames: Vec<String>,
    pub balance_id: Option<String>,
    pub operator: String,
    pub note: Option<String>,
}

/// What a committed weighing did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recorded {
    pub weighing_id: WeighingId,
    /// The source container's mass after the take (`None` for a lot).
    pub source_mass_g: Option<f64>,
    pub target_mass_g: f64,
    pub target_created: bool,
    /// Things the technician should know, such as an expired lot.
    pub warnings: Vec<String>,
}

/// A stored weighing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Weighing {
    pub id: WeighingId,
    pub plan_id: Option<PlanId>,
    pub step_id: Option<String>,
    pub source: SourceRef,
    pub target: String,
    pub target_g: Option<f64>,
    pub actual_g: f64,
    pub stable: bool,
    pub raw_frames: Vec<String>,
    pub balance_id: Option<String>,
    pub operator: String,
    pub created: DateTime<Utc>,
    pub corrects: Option<WeighingId>,
    pub note: Option<String>,
}

/// One line of a container's mass history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryEntry {
    /// `transfer`, `opening` or `discard`.
    pub kind: String,
    pub delta_g: f64,
    pub weighing_id: Option<WeighingId>,
    /// The other side of a transfer.
    pub counterpart: Option<String>,
    pub created: DateTime<Utc>,
}

/// A container with its history, its ancestry and what was made from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContainerDetail {
    pub container: Container,
    /// Every ancestor, depth-first: depth 1 are the parents.
    pub ancestry: Vec<AncestryNode>,
    pub children: Vec<Parent>,
    pub history: Vec<HistoryEntry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AncestryNode {
    pub depth: usize,
    pub source: SourceRef,
    pub taken_g: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    pub id: PlanId,
    pub name: String,
    pub created: DateTime<Utc>,
    pub status: PlanStatus,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredPlan {
    pub summary: PlanSummary,
    /// The planner's Plan JSON, as saved.
    pub plan: serde_json::Value,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DoneStep {
    pub step_id: String,
    pub weighing_id: Option<WeighingId>,
    pub done_at: DateTime<Utc>,
}

/// How far the bench got with a plan: what it needs to resume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanProgress {
    pub plan_id: PlanId,
    pub done_steps: Vec<DoneStep>,
    /// Every weighing recorded under the plan, oldest first (corrections included).
    pub weighings: Vec<Weighing>,
}

impl PlanProgress {
    pub fn is_done(&self, step_id: &str) -> bool {
        self.done_steps.iter().any(|d| d.step_id == step_id)
    }
    pub fn weighings_for<'a>(
        &'a self,
        step_id: &'a str,
    ) -> impl Iterator<Item = &'a Weighing> + 'a {
        self.weighings
            .iter()
            .filter(move |w| w.step_id.as_deref() == Some(step_id))
    }
    pub fn last_weighing(&self) -> Option<&Weighing> {
        self.weighings.last()
    }
}
