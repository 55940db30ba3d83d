//! Properties of the replica comparison (`correct`): the measured-vs-measured distance
//! of eq. 7 / 9 is zero between a measurement and itself, blind to the profile's unknown scale
//! (only shapes are compared, eq. 9's mean normalisation), and its reflectance term is exactly
//! the squared reflectance difference, for random mixtures and thicknesses.

use std::collections::BTreeMap;

use proptest::prelude::*;
use tintlab_fit::correct::measured_distance;
use tintlab_fit::forward::{QdTotalReflectance, QdWithTable};
use tintlab_fit::synth::{measure_by_model, slabs_of, MeasureSpec};
use tintlab_model::{PigmentSet, BANDS};

fn table1() -> PigmentSet {
    PigmentSet::read(
        &tintlab_fit::forward::workspace_data_dir().join("pigments/papas2013-table1.json"),
    )
    .unwrap()
}

proptest! {
    #[test]
    fn distance_is_zero_to_itself_and_blind_to_profile_scale(
        white in 0.0005f64..0.01,
        red in 0.0f64..0.001,
        thickness_mm in 2.0f64..30.0,
        scale in 1e-3f64..1e3,
        drho in -0.05f64..0.05,
        seed in 0u64..1000,
    ) {
        let set = table1();
        let model = QdWithTable::new(QdTotalReflectance::default());
        let f: BTreeMap<String, f64> = [("white".to_string(), white), ("red".to_string(), red)].into();
        let slabs = slabs_of(&set.mix(&f).unwrap(), Some(thickness_mm), set.eta);
        let m = measure_by_model("m", &slabs, &model, &MeasureSpec { seed, ..Default::default() }).unwrap();
        for (_, d) in measured_distance(&m, &m).unwrap() {
            prop_assert!(d.total().abs() < 1e-24, "{d:?}");
        }
        let mut other = m.clone();
        for b in BANDS {
            let band = other.bands.get_mut(&b).unwrap();
            band.profile.value.iter_mut().for_each(|v| *v *= scale);
            band.reflectance = (band.reflectance + drho).max(0.0);
        }
        for (b, d) in measured_distance(&m, &other).unwrap() {
            prop_assert!(d.profile < 1e-20, "{b}: scale {scale} gave E {}", d.profile);
            let want = (other.band(b).reflectance - m.band(b).reflectance).powi(2);
            prop_assert!((d.reflectance - want).abs() <= 1e-15, "{b}: {} vs {want}", d.reflectance);
        }
    }
}
