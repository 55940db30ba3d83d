//! Re-optimising a final mix whose ratios cannot be restored: the recipe
//! optimiser of the fitting crate runs with what is already in the container fixed
//! ([`tintlab_fit::fixed`]), and the technician sees the new remaining amounts with the predicted
//! colour change before choosing.
//!
//! The machine describes the step as a [`ReoptimiseRequest`] (pure data: what was poured, what
//! each remaining source carries and still holds, the limits). [`propose`] needs what the plan
//! does not carry: a forward model, the pigment set, the colour pipeline and the part's
//! thickness (the runner finds the recipe and the set in the lab database). It optimises towards
//! the predicted appearance of the *planned* part (eq. 14 against the model's own prediction of
//! the plan), so that with nothing off the plan comes back unchanged, and compares three parts
//! in CIEDE2000 (D65, 2-degree observer, specular excluded): the planned one, the re-optimised
//! one, and the one declining would make (the best rescaling, [`crate::Unrestorable`]'s
//! fallback); against the measured target too when the lab has it.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use tintlab_color::{delta_e2000, ColorPipeline, Lab};
use tintlab_edit::Appearance;
use tintlab_fit::fixed::{
    default_radii_mm, optimise_poured, predicted_targets, FixedOptions, PouredMix, RemainingSource,
};
use tintlab_fit::forward::{ForwardModel, SlabBand};
use tintlab_measure::{Measurement, ReflectanceConvention};
use tintlab_model::{PigmentSet, BANDS};

/// What an input of the step is, for the optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Carries pigment (a dilution, a master batch, a shelf container).
    Pigment,
    Base,
    Catalyst,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RequestInput {
    /// Readable source name.
    pub name: String,
    pub role: Role,
    /// Actual pigment mass fractions of the source.
    pub fractions: BTreeMap<String, f64>,
    /// Confirmed mass, g (`None`: still to come).
    pub weighed_g: Option<f64>,
    /// The step's current plan for it, g.
    pub planned_g: f64,
    /// What declining would pour (the best rescaling), g.
    pub declined_g: f64,
    /// What the source can still give to this step, g (`None`: not limited).
    pub available_g: Option<f64>,
}

/// The step the machine could not restore, as data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReoptimiseRequest {
    pub step_index: usize,
    pub step_id: String,
    pub label: String,
    /// The recipe a final mix realises; `None` for a dilution.
    pub recipe: Option<String>,
    pub reason: String,
    pub inputs: Vec<RequestInput>,
    /// The planned composition of the cured part (mass fractions).
    pub planned_fractions: BTreeMap<String, f64>,
    /// Catalyst per g of part A.
    pub catalyst_ratio: f64,
    /// The part's mass must stay within these, g (the parts it must give, the container).
    pub min_total_g: f64,
    pub max_total_g: f64,
    pub max_total_fraction: f64,
}

/// One line of the preview.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProposalRow {
    pub name: String,
    pub weighed_g: Option<f64>,
    pub planned_g: f64,
    pub declined_g: f64,
    pub proposed_g: f64,
}

/// CIEDE2000 of each option against a reference colour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Deltas {
    pub planned: f64,
    pub proposed: f64,
    pub declined: f64,
}

/// What re-optimising would do, for the technician to accept or decline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    pub step_index: usize,
    pub step_id: String,
    pub recipe: String,
    /// New target of every input of the step, g (weighed ones: their actual mass).
    pub targets_g: Vec<f64>,
    pub rows: Vec<ProposalRow>,
    pub total_planned_g: f64,
    pub total_proposed_g: f64,
    pub total_declined_g: f64,
    pub fractions_planned: BTreeMap<String, f64>,
    pub fractions_proposed: BTreeMap<String, f64>,
    pub fractions_declined: BTreeMap<String, f64>,
    pub lab_planned: Lab,
    pub lab_proposed: Lab,
    pub lab_declined: Lab,
    /// CIEDE2000 against the planned part (`planned` is 0 by definition).
    pub delta_e00_vs_plan: Deltas,
    /// CIEDE2000 against the measured target, when the lab has it.
    pub target: Option<String>,
    pub delta_e00_vs_target: Option<Deltas>,
    /// Eq. 14 at the proposal, against the planned part's predicted appearance.
    pub distance: f64,
}

/// A re-optimised part less than this much closer (CIEDE2000 against the planned part) than the
/// rescaled one is no better than rescaling: the preview shows ΔE00 with two decimals, so a
/// smaller gain would read as the same number twice.
pub const NO_BETTER_DELTA_E00: f64 = 0.01;

impl Proposal {
    /// How much closer to the planned part (ΔE00) the re-optimised part is than the rescaled one
    /// declining makes; negative when it is further.
    pub fn gain_over_rescaling(&self) -> f64 {
        self.delta_e00_vs_plan.declined - self.delta_e00_vs_plan.proposed
    }

    /// Re-optimising gains less than [`NO_BETTER_DELTA_E00`] over the rescaling: the preview says
    /// so rather than offering two equal numbers as a choice.
    pub fn no_better_than_rescaling(&self) -> bool {
        self.gain_over_rescaling() < NO_BETTER_DELTA_E00
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReoptimiseError {
    /// Nothing to re-optimise (a dilution, the catalyst already in); declining is the way on.
    #[error("{0}")]
    NotApplicable(String),
    /// The inputs do not allow it (no pigment set, unknown pigment, no feasible mass).
    #[error("{0}")]
    Failed(String),
}

/// What [`propose`] needs beyond the request.
pub struct Context<'a> {
    pub model: &'a dyn ForwardModel,
    pub set: &'a PigmentSet,
    pub pipeline: &'a ColorPipeline,
    /// Thickness of the part, mm (`None`: semi-infinite), the recipe's.
    pub thickness_mm: Option<f64>,
    /// The measured target of the recipe, if the lab has one.
    pub target: Option<&'a Measurement>,
}

fn failed(e: impl std::fmt::Display) -> ReoptimiseError {
    ReoptimiseError::Failed(e.to_string())
}

/// Pigment fractions of the cured part for the given masses of every input.
pub fn part_fractions(req: &ReoptimiseRequest, grams: &[f64]) -> (BTreeMap<String, f64>, f64) {
    let total: f64 = grams.iter().sum();
    let mut pigment: BTreeMap<String, f64> = BTreeMap::new();
    for (x, g) in req.inputs.iter().zip(grams) {
        for (p, c) in &x.fractions {
            *pigment.entry(p.clone()).or_default() += g * c;
        }
    }
    let f = pigment
        .into_iter()
        .map(|(p, g)| (p, if total > 0.0 { g / total } else { 0.0 }))
        .collect();
    (f, total)
}

/// The optimiser's problem for the request.
pub fn poured_mix(req: &ReoptimiseRequest) -> Result<PouredMix, ReoptimiseError> {
    if req.recipe.is_none() {
        return Err(ReoptimiseError::NotApplicable(format!(
            "{} is a dilution, not a recipe: declining keeps its actual concentration, and the final mixes drawing from it are recomputed from what it really holds",
            req.label
        )));
    }
    if req
        .inputs
        .iter()
        .any(|x| x.role == Role::Catalyst && x.weighed_g.is_some())
    {
        return Err(ReoptimiseError::NotApplicable(format!(
            "the catalyst is already in {}: the part can no longer be changed",
            req.label
        )));
    }
    let mut poured_pigment_g: BTreeMap<String, f64> = BTreeMap::new();
    let mut poured_part_a_g = 0.0;
    let mut sources = Vec::new();
    let mut base_max_g = 0.0;
    for x in &req.inputs {
        match (x.role, x.weighed_g) {
            (Role::Catalyst, _) => {}
            (_, Some(g)) => {
                poured_part_a_g += g;
                for (p, c) in &x.fractions {
                    *poured_pigment_g.entry(p.clone()).or_default() += g * c;
                }
            }
            (Role::Pigment, None) => sources.push(RemainingSource {
                name: x.name.clone(),
                fractions: x.fractions.clone(),
                max_g: x.available_g.unwrap_or(f64::INFINITY),
                start_g: x.planned_g,
            }),
            (Role::Base, None) => base_max_g += x.available_g.unwrap_or(f64::INFINITY),
        }
    }
    Ok(PouredMix {
        poured_pigment_g,
        poured_part_a_g,
        sources,
        base_max_g,
        catalyst_ratio: req.catalyst_ratio,
        total_min_g: req.min_total_g,
        total_max_g: req.max_total_g,
        max_total_fraction: req.max_total_fraction,
    })
}

/// The colour of a part with these pigment fractions (pigments outside the set are an error).
fn lab_of(a: &Appearance<'_>, fractions: &BTreeMap<String, f64>) -> Result<Lab, ReoptimiseError> {
    for p in fractions.keys() {
        if !a.names.iter().any(|n| n == p) {
            return Err(failed(format!(
                "pigment '{p}' of the part is not in pigment set '{}'",
                a.set.name
            )));
        }
    }
    let c: Vec<f64> = a
        .names
        .iter()
        .map(|n| fractions.get(n).copied().unwrap_or(0.0))
        .collect();
    a.lab(&c).map_err(failed)
}

/// The colour the measured target shows: its own reflectances when measured without the
/// specular part, else those of its single-material fit (section 6.2) in that convention.
fn target_lab(ctx: &Context<'_>, m: &Measurement) -> Result<Lab, ReoptimiseError> {
    let mut rho = [0.0; 5];
    if m.reflectance_convention == ReflectanceConvention::NormalDiffuseSce {
        for (k, b) in BANDS.iter().enumerate() {
            rho[k] = m
                .bands
                .get(b)
                .ok_or_else(|| failed(format!("target '{}' has no {b} band", m.name)))?
                .reflectance;
        }
    } else {
        let fits = tintlab_fit::sample_fit::fit_measurement(
            ctx.model,
            m,
            tintlab_fit::distance::ReflectanceWeighting::default(),
        )
        .map_err(failed)?;
        for (k, b) in BANDS.iter().enumerate() {
            let f = &fits[b];
            let slab = SlabBand {
                albedo: f.albedo,
                sigma_t_per_mm: f.sigma_t_per_mm,
                thickness_mm: m.thickness_mm,
                eta: m.eta,
            };
            rho[k] = ctx
                .model
                .reflectance(&slab, ReflectanceConvention::NormalDiffuseSce)
                .map_err(failed)?;
        }
    }
    ctx.pipeline.lab_from_bands(&rho).map_err(failed)
}

/// Re-optimise the step (module docs).
pub fn propose(req: &ReoptimiseRequest, ctx: &Context<'_>) -> Result<Proposal, ReoptimiseError> {
    let mix = poured_mix(req)?;
    let recipe = req.recipe.clone().unwrap_or_default();
    let convention = ctx.target.map_or(ReflectanceConvention::Device45_0, |t| {
        t.reflectance_convention
    });
    let targets = predicted_targets(
        ctx.model,
        ctx.set,
        &req.planned_fractions,
        ctx.thickness_mm,
        convention,
        &default_radii_mm(),
    )
    .map_err(|e| failed(format!("the planned part of {recipe}: {e}")))?;
    let result = optimise_poured(
        ctx.model,
        ctx.set,
        &targets,
        &mix,
        &FixedOptions::new(ctx.thickness_mm, ctx.set.eta),
    )
    .map_err(failed)?;

    // Back from the optimiser's sources to the step's inputs.
    let base_planned: f64 = req
        .inputs
        .iter()
        .filter(|x| x.role == Role::Base && x.weighed_g.is_none())
        .map(|x| x.planned_g)
        .sum();
    let n_base = req
        .inputs
        .iter()
        .filter(|x| x.role == Role::Base && x.weighed_g.is_none())
        .count();
    let n_cat = req
        .inputs
        .iter()
        .filter(|x| x.role == Role::Catalyst)
        .count()
        .max(1);
    let mut next_source = result.source_g.iter();
    let targets_g: Vec<f64> = req
        .inputs
        .iter()
        .map(|x| match (x.role, x.weighed_g) {
            (_, Some(g)) => g,
            (Role::Pigment, None) => *next_source.next().unwrap_or(&0.0),
            (Role::Base, None) => {
                if base_planned > 0.0 {
                    result.base_g * x.planned_g / base_planned
                } else {
                    result.base_g / n_base as f64
                }
            }
            (Role::Catalyst, None) => result.catalyst_g / n_cat as f64,
        })
        .collect();
    let planned_g: Vec<f64> = req.inputs.iter().map(|x| x.planned_g).collect();
    let declined_g: Vec<f64> = req
        .inputs
        .iter()
        .map(|x| x.weighed_g.unwrap_or(x.declined_g))
        .collect();
    let (fractions_proposed, total_proposed_g) = part_fractions(req, &targets_g);
    let (fractions_declined, total_declined_g) = part_fractions(req, &declined_g);
    let total_planned_g: f64 = planned_g.iter().sum();

    let appearance =
        Appearance::new(ctx.set, ctx.model, ctx.pipeline, ctx.thickness_mm).map_err(failed)?;
    let lab_planned = lab_of(&appearance, &req.planned_fractions)?;
    let lab_proposed = lab_of(&appearance, &fractions_proposed)?;
    let lab_declined = lab_of(&appearance, &fractions_declined)?;
    let against = |reference: Lab| Deltas {
        planned: delta_e2000(lab_planned, reference),
        proposed: delta_e2000(lab_proposed, reference),
        declined: delta_e2000(lab_declined, reference),
    };
    let (target, delta_e00_vs_target) = match ctx.target {
        Some(m) => (Some(m.name.clone()), Some(against(target_lab(ctx, m)?))),
        None => (None, None),
    };
    Ok(Proposal {
        step_index: req.step_index,
        step_id: req.step_id.clone(),
        recipe,
        rows: req
            .inputs
            .iter()
            .zip(&targets_g)
            .zip(&declined_g)
            .map(|((x, t), d)| ProposalRow {
                name: x.name.clone(),
                weighed_g: x.weighed_g,
                planned_g: x.planned_g,
                declined_g: *d,
                proposed_g: *t,
            })
            .collect(),
        targets_g,
        total_planned_g,
        total_proposed_g,
        total_declined_g,
        fractions_planned: req.planned_fractions.clone(),
        fractions_proposed,
        fractions_declined,
        lab_planned,
        lab_proposed,
        lab_declined,
        delta_e00_vs_plan: against(lab_planned),
        target,
        delta_e00_vs_target,
        distance: result.distance,
    })
}
