//! The colour of a recipe from its five band reflectances (paper section 8.1): one object that
//! holds the illuminant, observer, basis and bands with everything precomputed.

use crate::bands::LedBands;
use crate::basis::ReflectanceBasis;
use crate::colorimetry::{lab_to_xyz, Colorimeter, Lab, Xyz};
use crate::grid::Spectrum;
use crate::reconstruct::{Reconstruction, SpectralReconstructor};
use crate::srgb::{Srgb, SrgbEncoder};
use crate::tables::{Illuminant, Observer};
use crate::ColorError;
use serde::Serialize;

/// Everything the editor shows for one colour.
#[derive(Debug, Clone, Serialize)]
pub struct ColorResult {
    pub xyz: Xyz,
    pub lab: Lab,
    pub srgb: Srgb,
    /// `#rrggbb` after clipping to the sRGB gamut.
    pub hex: String,
    /// True when the reconstructed spectrum had to be held inside [0, 1].
    pub bounded: bool,
    #[serde(skip)]
    pub spectrum: Spectrum,
}

/// bands -> spectrum -> XYZ -> Lab / sRGB under one illuminant and observer.
#[derive(Debug, Clone)]
pub struct ColorPipeline {
    colorimeter: Colorimeter,
    encoder: SrgbEncoder,
    reconstructor: SpectralReconstructor,
}

impl ColorPipeline {
    pub fn new(
        illuminant: Illuminant,
        observer: Observer,
        basis: ReflectanceBasis,
        bands: LedBands,
    ) -> Result<ColorPipeline, ColorError> {
        let colorimeter = Colorimeter::new(illuminant, observer);
        let encoder = SrgbEncoder::new(colorimeter.white());
        let reconstructor = SpectralReconstructor::new(basis, bands)?;
        Ok(ColorPipeline {
            colorimeter,
            encoder,
            reconstructor,
        })
    }

    /// The shipped basis (`data/color/basis_rawtoaces190.json`) and bands (`data/bands.json`).
    pub fn with_defaults(
        illuminant: Illuminant,
        observer: Observer,
    ) -> Result<ColorPipeline, ColorError> {
        ColorPipeline::new(
            illuminant,
            observer,
            ReflectanceBasis::rawtoaces190(),
            LedBands::device_default()?,
        )
    }

    /// Same basis and bands under another illuminant or observer.
    pub fn with_viewing(&self, illuminant: Illuminant, observer: Observer) -> ColorPipeline {
        let colorimeter = Colorimeter::new(illuminant, observer);
        let encoder = SrgbEncoder::new(colorimeter.white());
        ColorPipeline {
            colorimeter,
            encoder,
            reconstructor: self.reconstructor.clone(),
        }
    }

    pub fn illuminant(&self) -> Illuminant {
        self.colorimeter.illuminant()
    }
    pub fn observer(&self) -> Observer {
        self.colorimeter.observer()
    }
    /// The reference white (perfect diffuser, Y = 100) that Lab is relative to.
    pub fn white(&self) -> Xyz {
        self.colorimeter.white()
    }
    pub fn reconstructor(&self) -> &SpectralReconstructor {
        &self.reconstructor
    }

    /// Band reflectances (in `tintlab_model::BANDS` order) -> spectrum within [0, 1].
    pub fn spectrum_from_bands(&self, band_values: &[f64; 5]) -> Result<Spectrum, ColorError> {
        self.reconstructor.spectrum(band_values)
    }

    pub fn reconstruct(&self, band_values: &[f64; 5]) -> Result<Reconstruction, ColorError> {
        self.reconstructor.reconstruct(band_values)
    }

    /// CIELab of five band reflectances: the editor's inner loop.
    pub fn lab_from_bands(&self, band_values: &[f64; 5]) -> Result<Lab, ColorError> {
        Ok(self
            .colorimeter
            .lab(&self.spectrum_from_bands(band_values)?))
    }

    pub fn xyz_from_bands(&self, band_values: &[f64; 5]) -> Result<Xyz, ColorError> {
        Ok(self
            .colorimeter
            .xyz(&self.spectrum_from_bands(band_values)?))
    }

    pub fn srgb_from_bands(&self, band_values: &[f64; 5]) -> Result<Srgb, ColorError> {
        Ok(self.srgb(self.xyz_from_bands(band_values)?))
    }

    /// XYZ, Lab, sRGB and the spectrum of five band reflectances.
    pub fn color_from_bands(&self, band_values: &[f64; 5]) -> Result<ColorResult, ColorError> {
        let r = self.reconstructor.reconstruct(band_values)?;
        let mut c = self.color_from_spectrum(&r.spectrum);
        c.bounded = r.bounded;
        Ok(c)
    }

    pub fn xyz_from_spectrum(&self, reflectance: &Spectrum) -> Xyz {
        self.colorimeter.xyz(reflectance)
    }

    pub fn lab_from_spectrum(&self, reflectance: &Spectrum) -> Lab {
        self.colorimeter.lab(reflectance)
    }

    pub fn color_from_spectrum(&self, reflectance: &Spectrum) -> ColorResult {
        let xyz = self.colorimeter.xyz(reflectance);
        let lab = crate::colorimetry::xyz_to_lab(xyz, self.white());
        let srgb = self.srgb(xyz);
        ColorResult {
            xyz,
            lab,
            hex: srgb.hex(),
            srgb,
            bounded: false,
            spectrum: *reflectance,
        }
    }

    /// sRGB of tristimulus values computed under this pipeline's illuminant (Bradford-adapted).
    pub fn srgb(&self, xyz: Xyz) -> Srgb {
        self.encoder.srgb(xyz)
    }

    /// sRGB of a Lab colour relative to this pipeline's white.
    pub fn srgb_from_lab(&self, lab: Lab) -> Srgb {
        self.encoder.srgb(lab_to_xyz(lab, self.white()))
    }
}
