//! `tintlab edit variations`: the appearance editor's colour and translucency variations of a
//! recipe (paper section 8), inside the pigments' gamut; `tintlab edit preview`: its
//! shadow-edge picture (section 8.3, Figures 7 and 9) as a PNG with a physical scale.
//! The pigments come from a set file (`--pigments`) or from the lab (`--db`, the newest stored
//! set unless `--pigment-set` names one).

use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand};
use tintlab_edit::tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::{variations, Appearance, EdgePreview, EditOptions, Variations};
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
    /// The shadow-edge preview: the part lit above a sharp shadow edge, glowing into the shadow
    /// as its scattering profile says, written as a PNG with a scale bar in mm.
    Preview(PreviewArgs),
}

/// Where the pigment coefficients come from.
#[derive(Debug, Args)]
pub struct PigmentSource {
    /// The pigment set (JSON) whose coefficients predict the colour. Without it, the lab
    /// database given with the global `--db LAB` provides the set.
    #[arg(long, value_name = "SET.json")]
    pub pigments: Option<PathBuf>,
    /// With `--db`: the stored pigment set to use (default: the newest).
    #[arg(long, value_name = "NAME")]
    pub pigment_set: Option<String>,
}

#[derive(Debug, Args)]
pub struct PreviewArgs {
    /// The recipe (JSON: name, thickness_mm, fractions).
    pub recipe: PathBuf,
    #[command(flatten)]
    pub source: PigmentSource,
    /// Where to write the PNG.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    /// Height of the field of view across the edge, in mm (default: chosen so the whole glow
    /// shows; give the same value to compare recipes at one scale).
    #[arg(long)]
    pub field_mm: Option<f64>,
    /// Image width in pixels.
    #[arg(long, default_value_t = 480)]
    pub width_px: usize,
    /// Image height in pixels (rows across the edge).
    #[arg(long, default_value_t = 480)]
    pub height_px: usize,
    /// Illuminant: D65, D50, A or a blackbody temperature such as 4700K (the paper's Figure 9).
    #[arg(long, default_value = "D65")]
    pub illuminant: String,
    /// Observer: 2 (CIE 1931) or 10 (CIE 1964).
    #[arg(long, default_value = "2")]
    pub observer: String,
    /// Part thickness in mm, overriding the recipe's.
    #[arg(long)]
    pub thickness_mm: Option<f64>,
    /// Profile shape of the forward model: qd (quantized diffusion) or mc (Monte Carlo table).
    #[arg(long, value_enum, default_value_t = super::pigments::ProfileModelArg::default())]
    pub profile_model: super::pigments::ProfileModelArg,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct VariationsArgs {
    /// The recipe (JSON: name, thickness_mm, fractions).
    pub recipe: PathBuf,
    #[command(flatten)]
    pub source: PigmentSource,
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
    /// Smallest change of a band's mean free path, in percent, that a translucency variation
    /// must make; a step that keeps the colour but changes less is reported as "no room".
    #[arg(long, default_value_t = 0.5)]
    pub min_mfp_change_percent: f64,
    /// Part thickness in mm, overriding the recipe's.
    #[arg(long)]
    pub thickness_mm: Option<f64>,
    #[command(flatten)]
    pub model: super::pigments::ModelArgs,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &EditArgs, ctx: &Context) -> Result<()> {
    match &args.command {
        EditCommand::Variations(a) => run_variations(a, ctx),
        EditCommand::Preview(a) => run_preview(a, ctx),
    }
}

/// The pigment set from `--pigments`, else from the lab named by `--db`.
pub fn pigment_set(source: &PigmentSource, ctx: &Context) -> Result<PigmentSet> {
    if let Some(p) = &source.pigments {
        if source.pigment_set.is_some() {
            bail!("--pigment-set chooses a set stored in the lab (--db); it cannot be combined with --pigments {}", p.display());
        }
        return Ok(PigmentSet::read(p)?);
    }
    if !ctx.db_explicit {
        bail!("say which pigments to use: --pigments SET.json (e.g. data/pigments/papas2013-table1.json), or --db LAB for the lab's stored pigment sets");
    }
    // Reading only: never create or change a lab database by asking it for pigments.
    let store = super::db::open_read_only(&ctx.db).context(
        "the pigments come from the lab's stored pigment sets (--db LAB) or from --pigments SET.json",
    )?;
    let stored = store.choose_pigment_set(source.pigment_set.as_deref())?;
    let set: PigmentSet = serde_json::from_value(stored.set).with_context(|| {
        format!(
            "the lab's pigment set '{}' is not a readable pigment set",
            stored.info.name
        )
    })?;
    set.validate()
        .with_context(|| format!("the lab's pigment set '{}' is not valid", stored.info.name))?;
    Ok(set)
}

fn run_variations(a: &VariationsArgs, ctx: &Context) -> Result<()> {
    let set = pigment_set(&a.source, ctx)?;
    let recipe: Recipe = tintlab_model::read_json(&a.recipe, "recipe")?;
    let illuminant: Illuminant = a.illuminant.parse()?;
    let observer: Observer = a.observer.parse()?;
    let model = super::pigments::model_from(&a.model)?;
    let pipeline =
        ColorPipeline::with_defaults(illuminant, observer).context("loading the colour tables")?;
    let thickness = a.thickness_mm.or(recipe.thickness_mm);
    let app = Appearance::new(&set, model.as_ref(), &pipeline, thickness)?;
    let opts = EditOptions {
        step: a.step,
        translucency_step: a.translucency_step,
        max_delta_e2000: a.max_delta_e,
        min_mean_free_path_change: a.min_mfp_change_percent / 100.0,
    };
    let v = variations(&app, &recipe, &opts)
        .with_context(|| format!("computing the variations of {}", a.recipe.display()))?;
    #[derive(serde::Serialize)]
    struct VariationsOutput<'a> {
        profile_model: tintlab_fit::forward::ProfileModel,
        model: String,
        #[serde(flatten)]
        variations: &'a Variations,
    }
    let out = VariationsOutput {
        profile_model: model.profile_model(),
        model: model.name(),
        variations: &v,
    };
    super::emit(a.json, &out, || human(&recipe, thickness, &v))
}

fn run_preview(a: &PreviewArgs, ctx: &Context) -> Result<()> {
    if !(8..=8000).contains(&a.width_px) || !(16..=8000).contains(&a.height_px) {
        bail!(
            "--width-px {} / --height-px {}: give 8-8000 pixels of width and 16-8000 of height",
            a.width_px,
            a.height_px
        );
    }
    if let Some(f) = a.field_mm {
        if !(f.is_finite() && f > 0.0) {
            bail!("--field-mm {f} must be a positive length in mm");
        }
    }
    let set = pigment_set(&a.source, ctx)?;
    let recipe: Recipe = tintlab_model::read_json(&a.recipe, "recipe")?;
    let illuminant: Illuminant = a.illuminant.parse()?;
    let observer: Observer = a.observer.parse()?;
    let model = preview_model(a.profile_model.into())?;
    let pipeline =
        ColorPipeline::with_defaults(illuminant, observer).context("loading the colour tables")?;
    let thickness = a.thickness_mm.or(recipe.thickness_mm);
    let app = Appearance::new(&set, model.as_ref(), &pipeline, thickness)?;
    recipe.validate(set.max_total_fraction)?;
    let c = app.fraction_vector(&recipe)?;
    let p = tintlab_edit::preview(&app, &c, a.field_mm, a.height_px)
        .with_context(|| format!("rendering the preview of {}", a.recipe.display()))?;
    let raster = tintlab_edit::image::raster(&[&p], a.width_px)?;
    let png =
        tintlab_edit::image::encode_png(&raster, &format!("{}: shadow-edge preview", recipe.name))?;
    let mut inputs = vec![a.recipe.as_path()];
    inputs.extend(a.source.pigments.as_deref());
    super::write_out(&a.out, a.force, &inputs, &png)?;
    let out = PreviewOutput {
        recipe: recipe.name.clone(),
        thickness_mm: thickness,
        out: a.out.display().to_string(),
        width_px: a.width_px,
        height_px: a.height_px,
        illuminant: pipeline.illuminant().to_string(),
        profile_model: model.profile_model(),
        model: model.name(),
        preview: &p,
    };
    super::emit(a.json, &out, || human_preview(&out))
}

/// The forward model of the preview: the material's own (pencil-beam) profile, since the part
/// is lit by a broad light, not through the measuring device's fibre.
fn preview_model(
    profile_model: tintlab_fit::forward::ProfileModel,
) -> Result<Box<dyn tintlab_fit::forward::ForwardModel>> {
    let data = crate::paths::lab_data_dir();
    tintlab_fit::forward::model_for(profile_model, None, &data)
        .with_context(|| format!("loading the forward model from {}", data.display()))
}

#[derive(serde::Serialize)]
struct PreviewOutput<'a> {
    recipe: String,
    thickness_mm: Option<f64>,
    out: String,
    width_px: usize,
    height_px: usize,
    illuminant: String,
    profile_model: tintlab_fit::forward::ProfileModel,
    model: String,
    #[serde(flatten)]
    preview: &'a EdgePreview,
}

fn human_preview(o: &PreviewOutput) -> String {
    let p = o.preview;
    let d = o
        .thickness_mm
        .map_or("semi-infinite".to_string(), |d| format!("{d} mm"));
    let mut s = format!(
        "{} ({d}) under {}: wrote {} ({}x{} px, {:.4} mm per pixel, field {} mm across the edge, scale bar {} mm)\n",
        o.recipe,
        o.illuminant,
        o.out,
        o.width_px,
        o.height_px,
        p.mm_per_px,
        tintlab_edit::image::format_mm(p.field_mm),
        tintlab_edit::image::format_mm(p.scale_bar_mm),
    );
    s += &format!(
        "lit side: L* {:.2}, a* {:.2}, b* {:.2}  sRGB {}\nthe light falls to a quarter of the lit side {:.3} mm into the shadow\n\nper band:\n",
        p.lit.lab.l,
        p.lit.lab.a,
        p.lit.lab.b,
        p.lit.srgb.hex(),
        p.bleed_mm
    );
    for b in &p.bands {
        s += &format!(
            "  {:<7} reflectance {:.4}  mean free path {:.4} mm  quarter level {:.3} mm into the shadow\n",
            b.band, b.reflectance, b.mean_free_path_mm, b.bleed_mm
        );
    }
    s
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
