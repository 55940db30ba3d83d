//! The editor's variations on Papas et al. 2013 Table 1 pigments and Table 2 recipes, with the
//! paper's forward model (QD + shipped Monte Carlo tables): colour steps land on their Lab
//! target, translucency steps keep the colour and change the mean free path.

use tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::{variations, Appearance, EditOptions, GamutLimit, Variations};
use tintlab_fit::forward::{default_model, workspace_data_dir};
use tintlab_model::{PigmentSet, Recipe};

fn run(recipe_file: &str, opts: &EditOptions) -> Variations {
    let data = workspace_data_dir();
    let set = PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
    let recipe: Recipe = tintlab_model::read_json(
        &data.join("recipes/papas2013-table2").join(recipe_file),
        "recipe",
    )
    .unwrap();
    let model = default_model(&data).unwrap();
    assert!(
        model.name().contains("mc-table"),
        "tests need the shipped tables: {}",
        model.name()
    );
    let pipeline =
        ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let app = Appearance::new(&set, model.as_ref(), &pipeline, recipe.thickness_mm).unwrap();
    variations(&app, &recipe, opts).unwrap()
}

const RECIPES: [&str; 3] = [
    "white-chocolate.json",
    "silicone-mixture-1.json",
    "red-soap.json",
];

/// Each reachable colour step moves Lab by the requested Delta E within 10 % along its axis, the
/// other axes by less than a quarter of that; white chocolate reaches all six.
#[test]
fn color_steps_land_on_their_axis() {
    for step in [2.0, 5.0] {
        let opts = EditOptions {
            step,
            ..EditOptions::default()
        };
        for f in RECIPES {
            let v = run(f, &opts);
            let l0 = v.current.lab.to_array();
            let mut reached = 0;
            for c in &v.color {
                let Some(lab) = c.lab else {
                    assert!(
                        !c.reachable && c.limit.is_some(),
                        "{f} {}{}: no Lab but no limit",
                        c.axis,
                        c.sign
                    );
                    continue;
                };
                reached += 1;
                let k = ["L", "a", "b"].iter().position(|a| *a == c.axis).unwrap();
                let s = if c.sign == "+" { 1.0 } else { -1.0 };
                let d: Vec<f64> = lab.to_array().iter().zip(&l0).map(|(a, b)| a - b).collect();
                assert!(
                    (s * d[k] - step).abs() <= 0.1 * step,
                    "{f} {}{}: moved {:.3} along the axis, wanted {step}",
                    c.axis,
                    c.sign,
                    d[k]
                );
                for (j, dj) in d.iter().enumerate() {
                    if j != k {
                        assert!(
                            dj.abs() < 0.25 * step,
                            "{f} {}{}: off-axis {j} moved {dj:.3}",
                            c.axis,
                            c.sign
                        );
                    }
                }
                assert!(c.fractions.values().all(|&x| x >= -1e-12));
                assert!(c.fractions.values().sum::<f64>() <= 0.05);
            }
            if f == "white-chocolate.json" && step == 2.0 {
                assert_eq!(
                    reached, 6,
                    "white chocolate: all six colour steps are inside the gamut"
                );
            }
            assert!(
                reached >= 3,
                "{f}: only {reached} colour steps reachable at {step}"
            );
        }
    }
}

/// Each reachable translucency step keeps Delta E00 <= 0.5 (the default limit); T (+-20 % mean
/// extinction) changes some band's mean free path by more than 10 %; S and R keep the mean
/// extinction and change some band's mean free path by at least the options' smallest change
/// (0.5 %), and a step that changes it less says "no room" with the change it would make.
#[test]
fn translucency_steps_keep_the_colour() {
    let opts = EditOptions::default();
    let (mut t_reached, mut no_room) = (0, 0);
    for f in RECIPES {
        let v = run(f, &opts);
        for t in &v.translucency {
            if !t.reachable {
                assert!(
                    t.limit.is_some(),
                    "{f} {}{}: unreachable without a limit",
                    t.axis,
                    t.sign
                );
                if let Some(GamutLimit::NoRoom {
                    mean_free_path_change,
                    min_change,
                }) = &t.limit
                {
                    no_room += 1;
                    assert_eq!(*min_change, opts.min_mean_free_path_change);
                    assert!(
                        *mean_free_path_change < *min_change,
                        "{f} {}{}: no room, yet the mean free path changes {:.2} %",
                        t.axis,
                        t.sign,
                        100.0 * mean_free_path_change
                    );
                    assert!(t.lab.is_none() && t.mean_free_path_mm.is_none());
                }
                continue;
            }
            let de = t.delta_e.unwrap();
            assert!(
                de <= opts.max_delta_e2000,
                "{f} {}{}: Delta E00 {de}",
                t.axis,
                t.sign
            );
            let m = t.mean_free_path_change.unwrap();
            let st = t.mean_sigma_t_change.unwrap();
            if t.axis == "T" {
                t_reached += 1;
                assert!(
                    m > 0.10,
                    "{f} T{}: mean free path changed only {:.1} %",
                    t.sign,
                    100.0 * m
                );
                assert!(
                    st.abs() > 0.15,
                    "{f} T{}: mean extinction changed only {:.1} %",
                    t.sign,
                    100.0 * st
                );
            } else {
                assert!(
                    m >= opts.min_mean_free_path_change,
                    "{f} {}{}: shown as a variation, yet the mean free path changes only {:.3} %",
                    t.axis,
                    t.sign,
                    100.0 * m
                );
                assert!(
                    st.abs() < 0.01,
                    "{f} {}{}: the mean extinction changed {:.2} %",
                    t.axis,
                    t.sign,
                    100.0 * st
                );
            }
            println!(
                "{f} {}{}: Delta E00 {de:.4}, mean free path up to {:.2} %, <sigma_t> {:+.2} %",
                t.axis,
                t.sign,
                100.0 * m,
                100.0 * st
            );
        }
    }
    assert!(t_reached >= 3, "only {t_reached} T steps reachable");
    // Silicone mixture 1's S-, R+ and R- move the mean free path by well under 0.5 %.
    assert!(no_room >= 1, "no step reported as no room");
}

#[test]
fn unknown_pigment_is_a_clear_error() {
    let data = workspace_data_dir();
    let set = PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
    let model = default_model(&data).unwrap();
    let pipeline =
        ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let app = Appearance::new(&set, model.as_ref(), &pipeline, Some(10.0)).unwrap();
    let recipe = Recipe {
        name: "x".into(),
        thickness_mm: Some(10.0),
        fractions: [("purple".to_string(), 0.001)].into_iter().collect(),
    };
    let e = variations(&app, &recipe, &EditOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("purple"), "{e}");
}
