//! `tintlab edit variations`: the appearance editor's colour and translucency variations of a
//! recipe (paper section 8, issue 10), inside the pigments' gamut.

use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand};
use tintlab_edit::tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::{variations, Appearance, EditOptions, Variations};
use tintlab_model::{PigmentSet, Recipe};

use super::Context;

#[derive(Debug, Args)]
pub struct EditArgs {
    #[command(subcommand)]
    pub command: EditCommand,
}

#[derive(Debug, Subcommand)]
pub enum EditCommand {
    /// The current colour and the variations along +-L, +-a, +-b (colour) and +-T, +-S, +-R
    /// (translucency at constant colour); unreachable ones name the gamut limit they hit.
    Variations(VariationsArgs),
}

#[derive(Debug, Args)]
pub struct VariationsArgs {
    /// The recipe (JSON: name, thickness_mm, fractions).
    pub recipe: PathBuf,
    /// The pigment set (JSON) whose coefficients predict the colour. (The global `--db LAB`
    /// source is not supported yet.)
    #[arg(long, value_name = "SET.json")]
    pub pigments: Option<PathBuf>,
    /// Colour step, CIELab units along one axis.
    #[arg(long, default_value_t = 2.0)]
    pub step: f64,
    /// Illuminant: D65, D50, A or a blackbody temperature such as 4700K.
    #[arg(long, default_value = "D65")]
    pub illuminant: String,
    /// Observer: 2 (CIE 1931) or 10 (CIE 1964).
    #[arg(long, default_value = "2")]
    pub observer: String,
    /// Translucency step: relative change of the mean extinction (T) or of the scaled fractions (S, R).
    #[arg(long, default_value_t = 0.2)]
    pub translucency_step: f64,
    /// Largest colour change (Delta E00) a translucency variation may cause.
    #[arg(long, default_value_t = 0.5)]
    pub max_delta_e: f64,
    /// Part thickness in mm, overriding the recipe's.
    #[arg(long)]
    pub thickness_mm: Option<f64>,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &EditArgs, ctx: &Context) -> Result<()> {
    match &args.command {
        EditCommand::Variations(a) => run_variations(a, ctx),
    }
}

fn run_variations(a: &VariationsArgs, ctx: &Context) -> Result<()> {
    let set_path = match (&a.pigments, ctx.db_explicit) {
        (Some(p), _) => p.clone(),
        (None, true) => bail!(
            "reading the pigment set from a lab database (--db) is not yet supported; use --pigments SET.json (e.g. data/pigments/papas2013-table1.json)"
        ),
        (None, false) => bail!("say which pigments to use: --pigments SET.json (e.g. data/pigments/papas2013-table1.json)"),
    };
    let set = PigmentSet::read(&set_path)?;
    let recipe: Recipe = tintlab_model::read_json(&a.recipe, "recipe")?;
    let illuminant: Illuminant = a.illuminant.parse()?;
    let observer: Observer = a.observer.parse()?;
    let model = super::pigments::model()?;
    let pipeline =
        ColorPipeline::with_defaults(illuminant, observer).context("loading the colour tables")?;
    let thickness = a.thickness_mm.or(recipe.thickness_mm);
    let app = Appearance::new(&set, model.as_ref(), &pipeline, thickness)?;
    let opts = EditOptions {
        step: a.step,
        translucency_step: a.translucency_step,
        max_delta_e2000: a.max_delta_e,
    };
    let v = variations(&app, &recipe, &opts)
        .with_context(|| format!("computing the variations of {}", a.recipe.display()))?;
    super::emit(a.json, &v, || human(&recipe, thickness, &v))
}

fn human(recipe: &Recipe, thickness: Option<f64>, v: &Variations) -> String {
    let d = thickness.map_or("semi-infinite".to_string(), |d| format!("{d} mm"));
    let l = v.current.lab;
    let mut s = format!(
        "{} ({d}): L* {:.2}, a* {:.2}, b* {:.2}  sRGB {}\n\ncolour variations:\n",
        recipe.name,
        l.l,
        l.a,
        l.b,
        v.current.srgb.hex()
    );
    for c in &v.color {
        match (c.lab, c.delta_e, &c.limit) {
            (Some(lab), Some(de), None) => {
                s += &format!(
                    "  {}{}  L* {:.2}, a* {:.2}, b* {:.2}  (Delta E76 {de:.2})\n",
                    c.axis, c.sign, lab.l, lab.a, lab.b
                )
            }
            (_, _, limit) => {
                s += &format!(
                    "  {}{}  unreachable: {}\n",
                    c.axis,
                    c.sign,
                    limit.as_ref().map_or("-".into(), |l| l.to_string())
                )
            }
        }
    }
    s += "\ntranslucency variations (colour kept):\n";
    for t in &v.translucency {
        match (t.delta_e, t.mean_free_path_change, &t.limit) {
            (Some(de), Some(m), None) => {
                s += &format!(
                    "  {}{}  Delta E00 {de:.3}, mean free path changes up to {:.1} %\n",
                    t.axis,
                    t.sign,
                    100.0 * m
                )
            }
            (_, _, limit) => {
                s += &format!(
                    "  {}{}  unreachable: {}\n",
                    t.axis,
                    t.sign,
                    limit.as_ref().map_or("-".into(), |l| l.to_string())
                )
            }
        }
    }
    s
}
