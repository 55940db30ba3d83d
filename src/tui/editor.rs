//! The Editor screen's state and work (paper section 8): pick a recipe of the
//! lab, see its colour and translucency, its twelve variations (colour steps along +-L, +-a,
//! +-b; translucency steps T, S, R at constant colour) with their CIEDE2000 distance and gamut
//! status, the shadow-edge preview of the recipe beside that of the chosen variation, apply a
//! variation as a new recipe stored in the lab under a name the user types, and undo back to
//! the recipe it came from.
//!
//! The app side ([`apply`]) is pure state change; the session side ([`run_effect`], [`poll`])
//! stores recipes and runs the computation (variations and 13 previews, ~20 ms) on a worker
//! thread whenever the selected recipe has none, so drawing never computes.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use tintlab_edit::tintlab_color::{delta_e2000, ColorPipeline, Illuminant, Lab, Observer};
use tintlab_edit::{variations, Appearance, EdgePreview, EditOptions, RecipeEdges};
use tintlab_model::{PigmentSet, Recipe};

use super::action::{Action, Screen};
use super::app::{App, Effect};
use super::session::Session;
use super::worker::Job;

/// Pixel rows of each preview (the view resamples them to the terminal's half-block rows).
pub const PREVIEW_ROWS: usize = 96;

/// One variation as the screen shows it.
#[derive(Debug, Clone)]
pub struct VariationView {
    /// "L+", "a-", "T+", ...
    pub label: String,
    /// True for the colour steps, false for the translucency steps.
    pub colour: bool,
    pub fractions: BTreeMap<String, f64>,
    pub lab: Option<Lab>,
    pub srgb: Option<[u8; 3]>,
    /// CIEDE2000 from the current recipe's colour.
    pub delta_e2000: Option<f64>,
    /// Per-band transport mean free path (mm).
    pub mean_free_path_mm: Option<Vec<f64>>,
    /// Why it cannot be made (negative fraction, cure limit, not reached).
    pub limit: Option<String>,
    pub preview: Option<EdgePreview>,
}

impl VariationView {
    pub fn reachable(&self) -> bool {
        self.limit.is_none() && self.lab.is_some()
    }
}

/// Everything the screen shows about one recipe.
#[derive(Debug, Clone)]
pub struct EditorData {
    pub set_name: String,
    pub lab: Lab,
    pub srgb: [u8; 3],
    pub band_names: Vec<String>,
    pub mean_free_path_mm: Vec<f64>,
    pub preview: EdgePreview,
    /// L+ L- a+ a- b+ b- T+ T- S+ S- R+ R-.
    pub variations: Vec<VariationView>,
    pub seconds: f64,
}

/// The result for one recipe (an error says why nothing can be shown).
#[derive(Debug, Clone)]
pub struct Computed {
    pub recipe: Recipe,
    pub result: Result<EditorData, String>,
}

#[derive(Debug, Clone, Default)]
pub struct EditorState {
    /// Index into the lab's recipes.
    pub selected: usize,
    /// Index into the twelve variations.
    pub variation: usize,
    pub computed: Option<Computed>,
    /// The recipe being computed on the worker.
    pub computing: Option<String>,
    /// The name being typed for the new recipe (Enter on a variation opens it).
    pub prompt: Option<String>,
    /// Recipes left by applying a variation, newest last: undo goes back to them.
    pub history: Vec<String>,
    /// Select this recipe once the lab has reloaded (after a save).
    pub pending: Option<String>,
}

/// Work for the session.
#[derive(Debug, Clone, PartialEq)]
pub enum EditorEffect {
    /// Store this new recipe in the lab and continue editing from it; `from` is the recipe the
    /// variation was made from (for undo).
    Save { recipe: Recipe, from: String },
}

/// Whether keys type into the name prompt.
pub fn typing(app: &App) -> bool {
    app.screen == Screen::Editor && app.editor.prompt.is_some()
}

/// The recipe the screen is on.
pub fn current_recipe(app: &App) -> Option<&Recipe> {
    app.lab.recipes.get(app.editor.selected)
}

/// The computed data when it belongs to the recipe on screen.
pub fn current_data(app: &App) -> Option<&Computed> {
    let r = current_recipe(app)?;
    app.editor.computed.as_ref().filter(|c| c.recipe == *r)
}

fn say(app: &mut App, m: impl Into<String>) -> Option<Vec<Effect>> {
    app.message = Some(m.into());
    Some(vec![])
}

/// Handle `action` on the Editor screen; `None` lets the app handle it (screens, quit, help).
pub fn apply(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    if app.help || app.screen != Screen::Editor {
        return None;
    }
    if app.editor.prompt.is_some() {
        return prompt_key(app, action);
    }
    let n = app.lab.recipes.len();
    match action {
        Action::Up | Action::Down => {
            let d: i64 = if *action == Action::Up { -1 } else { 1 };
            app.editor.selected = if n == 0 {
                0
            } else {
                (app.editor.selected as i64 + d).clamp(0, n as i64 - 1) as usize
            };
            Some(vec![])
        }
        Action::Left | Action::Right => {
            let d: i64 = if *action == Action::Left { -1 } else { 1 };
            app.editor.variation = (app.editor.variation as i64 + d).rem_euclid(12) as usize;
            Some(vec![])
        }
        Action::Select => {
            let Some(c) = current_data(app) else {
                return say(app, "the variations are still being computed");
            };
            let data = match &c.result {
                Ok(d) => d,
                Err(e) => {
                    let m = format!("no variations for {}: {e}", c.recipe.name);
                    return say(app, m);
                }
            };
            let v = &data.variations[app.editor.variation];
            if let Some(limit) = &v.limit {
                let m = format!("{} is outside the pigments' gamut: {limit}", v.label);
                return say(app, m);
            }
            let name = format!("{} {}", c.recipe.name, v.label);
            app.editor.prompt = Some(name);
            say(
                app,
                "name the new recipe (Enter stores it in the lab, Esc cancels)",
            )
        }
        Action::Undo => {
            let Some(prev) = app.editor.history.pop() else {
                return say(app, "nothing to undo: no variation applied yet");
            };
            let left = current_recipe(app).map(|r| r.name.clone());
            match app.lab.recipes.iter().position(|r| r.name == prev) {
                Some(i) => {
                    app.editor.selected = i;
                    let m = match left {
                        Some(l) => format!("back to {prev} ('{l}' stays in the lab)"),
                        None => format!("back to {prev}"),
                    };
                    say(app, m)
                }
                None => say(app, format!("'{prev}' is no longer in the lab")),
            }
        }
        _ => None,
    }
}

fn prompt_key(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    let text = app.editor.prompt.as_mut()?;
    match action {
        Action::Type(c) => text.push(*c),
        Action::Backspace => {
            text.pop();
        }
        Action::Back => {
            app.editor.prompt = None;
            return say(app, "cancelled; no recipe stored");
        }
        Action::Select => {
            let name = text.trim().to_string();
            if name.is_empty() {
                return say(app, "type a name for the new recipe");
            }
            if app.lab.recipes.iter().any(|r| r.name == name) {
                return say(
                    app,
                    format!("the lab already has a recipe named '{name}'; choose another name"),
                );
            }
            let (Some(c), v) = (current_data(app), app.editor.variation) else {
                app.editor.prompt = None;
                return say(app, "the recipe changed; pick the variation again");
            };
            let Ok(data) = &c.result else {
                app.editor.prompt = None;
                return Some(vec![]);
            };
            let var = &data.variations[v];
            let recipe = Recipe {
                name,
                thickness_mm: c.recipe.thickness_mm,
                // Pigments the variation does not use are left out, as in a hand-written recipe.
                fractions: var
                    .fractions
                    .iter()
                    .filter(|(_, f)| **f > 0.0)
                    .map(|(k, f)| (k.clone(), *f))
                    .collect(),
            };
            let from = c.recipe.name.clone();
            app.editor.prompt = None;
            return Some(vec![Effect::Editor(EditorEffect::Save { recipe, from })]);
        }
        // Quitting, resizing and the balance go on while typing.
        Action::Quit | Action::Resize(..) | Action::Reading(_) | Action::BalanceFault(_) => {
            return None
        }
        _ => {}
    }
    Some(vec![])
}

/// Carry out an editor effect.
pub fn run_effect(s: &mut Session, e: EditorEffect) -> Result<()> {
    match e {
        EditorEffect::Save { recipe, from } => {
            if let Some(set) = s.app.lab.pigment_set_in_use() {
                recipe
                    .validate(set.max_total_fraction)
                    .context("the variation is not a valid recipe; nothing stored")?;
            }
            let json = serde_json::to_value(&recipe)?;
            s.store
                .save_recipe(&json)
                .with_context(|| format!("recipe '{}' was NOT stored", recipe.name))?;
            s.reload()?;
            match s.app.lab.recipes.iter().position(|r| r.name == recipe.name) {
                Some(i) => s.app.editor.selected = i,
                None => s.app.editor.pending = Some(recipe.name.clone()),
            }
            s.app.editor.history.push(from);
            s.app.message = Some(format!(
                "stored recipe '{}' in the lab; u goes back",
                recipe.name
            ));
        }
    }
    Ok(())
}

/// The worker job of the screen, if any (kept in the session).
pub type EditorJob = Job<Computed>;

/// Take in a finished computation, and start one when the screen shows a recipe without its
/// variations. With `wait`, block up to that long for the result (tests).
pub fn poll(s: &mut Session, wait: Option<Duration>) {
    if let Some(name) = s.app.editor.pending.take() {
        match s.app.lab.recipes.iter().position(|r| r.name == name) {
            Some(i) => s.app.editor.selected = i,
            None => s.app.editor.pending = Some(name),
        }
    }
    if s.editor_job.is_none() && s.app.screen == Screen::Editor {
        start(s);
    }
    let Some(job) = &s.editor_job else { return };
    let done = match wait {
        Some(t) => job.wait(t),
        None => job.poll(),
    };
    if let Some(c) = done {
        s.editor_job = None;
        s.app.editor.computing = None;
        s.app.editor.computed = Some(c);
        // The selection may have moved on meanwhile.
        if s.app.screen == Screen::Editor && current_data(&s.app).is_none() {
            start(s);
        }
    }
}

fn start(s: &mut Session) {
    let Some(recipe) = current_recipe(&s.app).cloned() else {
        return;
    };
    if current_data(&s.app).is_some() {
        return;
    }
    let set = s.app.lab.pigment_set_in_use().cloned();
    let data_dir = s.data_dir.clone();
    s.app.editor.computing = Some(recipe.name.clone());
    s.editor_job = Some(Job::spawn(
        format!("variations of {}", recipe.name),
        move || {
            let result = match set {
                Some(set) => compute(&set, &recipe, &data_dir),
                None => Err(
                    "the lab has no pigment set; store one (Pigments screen) to predict colours"
                        .into(),
                ),
            };
            Computed { recipe, result }
        },
    ));
}

/// The recipe's colour, translucency, twelve variations and thirteen previews (one field of
/// view for all, the current recipe's, so the previews compare at one scale).
pub fn compute(set: &PigmentSet, recipe: &Recipe, data_dir: &Path) -> Result<EditorData, String> {
    let t0 = Instant::now();
    let err = |e: &dyn std::fmt::Display| e.to_string();
    // Pencil-beam profiles: the part is lit by a broad light, not through the device's fibre.
    let model = tintlab_fit::forward::model_for(
        tintlab_fit::forward::DEFAULT_PROFILE_MODEL,
        None,
        data_dir,
    )
    .map_err(|e| err(&e))?;
    let pipeline = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree)
        .map_err(|e| err(&e))?;
    let app = Appearance::new(set, model.as_ref(), &pipeline, recipe.thickness_mm)
        .map_err(|e| err(&e))?;
    let v = variations(&app, recipe, &EditOptions::default()).map_err(|e| err(&e))?;
    let c0 = app.fraction_vector(recipe).map_err(|e| err(&e))?;
    let edges = RecipeEdges::compute(&app, &c0).map_err(|e| err(&e))?;
    let field = edges.auto_field_mm().map_err(|e| err(&e))?;
    let preview = EdgePreview::render(&app, &edges, field, PREVIEW_ROWS).map_err(|e| err(&e))?;
    let look = |fractions: &BTreeMap<String, f64>| -> Result<(Vec<f64>, EdgePreview), String> {
        let c: Vec<f64> = app
            .names
            .iter()
            .map(|n| fractions.get(n).copied().unwrap_or(0.0))
            .collect();
        let mfp = app.mean_free_path_mm(&c).map_err(|e| err(&e))?;
        let e = RecipeEdges::compute(&app, &c).map_err(|e| err(&e))?;
        let p = EdgePreview::render(&app, &e, field, PREVIEW_ROWS).map_err(|e| err(&e))?;
        Ok((mfp, p))
    };
    let mut out = Vec::with_capacity(12);
    for c in &v.color {
        let limit = c.limit.as_ref().map(|l| l.to_string());
        let (mfp, p) = match (&limit, c.lab) {
            (None, Some(_)) => {
                let (m, p) = look(&c.fractions)?;
                (Some(m), Some(p))
            }
            _ => (None, None),
        };
        out.push(VariationView {
            label: format!("{}{}", c.axis, c.sign),
            colour: true,
            fractions: c.fractions.clone(),
            lab: c.lab,
            srgb: c.lab.map(|l| pipeline.srgb_from_lab(l).to_u8()),
            delta_e2000: c.lab.map(|l| delta_e2000(v.current.lab, l)),
            mean_free_path_mm: mfp,
            limit,
            preview: p,
        });
    }
    for t in &v.translucency {
        let limit = t.limit.as_ref().map(|l| l.to_string());
        let p = match (&limit, t.lab) {
            (None, Some(_)) => Some(look(&t.fractions)?.1),
            _ => None,
        };
        out.push(VariationView {
            label: format!("{}{}", t.axis, t.sign),
            colour: false,
            fractions: t.fractions.clone(),
            lab: t.lab,
            srgb: t.lab.map(|l| pipeline.srgb_from_lab(l).to_u8()),
            delta_e2000: t.delta_e,
            mean_free_path_mm: t.mean_free_path_mm.clone(),
            limit,
            preview: p,
        });
    }
    Ok(EditorData {
        set_name: set.name.clone(),
        lab: v.current.lab,
        srgb: v.current.srgb.to_u8(),
        band_names: set.bands.iter().map(|b| b.name().to_string()).collect(),
        mean_free_path_mm: app.mean_free_path_mm(&c0).map_err(|e| err(&e))?,
        preview,
        variations: out,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
