//! tintlab's appearance editor (paper section 8): the colour of a recipe at a part's
//! thickness ([`appearance`]), colour variations along the CIELab axes (8.2, [`color_steps`]) and
//! translucency variations that keep the colour (8.3, [`translucency`]), each marked unreachable
//! when it leaves the pigments' gamut ([`gamut`]); and the shadow-edge preview of a recipe
//! (8.3, Figures 7 and 9: [`edge`], [`preview`], [`image`]).

pub mod appearance;
pub mod color_steps;
pub mod edge;
pub mod gamut;
pub mod image;
pub mod jacobian;
pub mod preview;
pub mod translucency;
pub mod variations;

pub use appearance::{Appearance, CurrentColor};
pub use color_steps::ColorVariation;
pub use edge::EdgeResponse;
pub use gamut::GamutLimit;
pub use preview::{preview, EdgePreview, RecipeEdges};
pub use translucency::TranslucencyVariation;
pub use variations::{variations, EditOptions, Variations};

/// The colour crate, re-exported so callers (the CLI) can choose illuminant and observer.
pub use tintlab_color;

use thiserror::Error;

/// Everything that can go wrong in the editor; each message says what to fix.
#[derive(Debug, Error)]
pub enum EditError {
    #[error(transparent)]
    Model(#[from] tintlab_model::ModelError),
    #[error(transparent)]
    Color(#[from] tintlab_color::ColorError),
    #[error(transparent)]
    Fit(#[from] tintlab_fit::FitError),
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T> = std::result::Result<T, EditError>;
