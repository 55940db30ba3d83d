//! Recipe records (schema 4): a recipe is stored with its target, pigment set, method, model,
//! thickness, part mass, settings, prediction and distance, and read back whole; a corrected one
//! names its parent; bad input (an existing name, an unknown target, set or parent, a pigment
//! the set lacks, a bad thickness) is refused with nothing written; records are append-only and
//! `save_recipe` does not overwrite one.

mod common;
use common::*;
use serde_json::json;
use tintlab_store::*;

fn prepared() -> Lab {
    let mut lab = lab();
    let s = &mut lab.store;
    s.save_target(&json!({"name": "pink", "thickness_mm": 5.0, "bands": {}}))
        .unwrap();
    s.save_pigment_set(
        &json!({"name": "set-a", "pigments": {"white": {}, "red": {}}}),
        "test",
    )
    .unwrap();
    lab
}

fn record(name: &str) -> NewRecipeRecord {
    NewRecipeRecord {
        recipe: json!({"name": name, "thickness_mm": 5.0, "fractions": {"white": 0.002, "red": 0.0001, "blue": 0.0}}),
        target: "pink".into(),
        pigment_set: "set-a".into(),
        parent: None,
        method: RecipeMethod::Local,
        profile_model: "mc".into(),
        thickness_mm: Some(5.0),
        part_mass_g: Some(300.0),
        distance: 1.5e-3,
        prediction: json!({"cielab": [70.0, 10.0, 5.0], "bands": {"red": {"reflectance": 0.4, "mean_free_path_mm": 1.2}}}),
        settings: json!({"max_total_fraction": 0.05, "local_weights": "similarity"}),
    }
}

fn rows(s: &Store) -> (i64, i64) {
    let c = |t: &str| -> i64 {
        s.connection()
            .query_row(&format!("SELECT COUNT(*) FROM {t}"), [], |r| r.get(0))
            .unwrap()
    };
    (c("recipes"), c("recipe_records"))
}

#[test]
fn a_record_is_kept_whole_and_a_correction_names_its_parent() {
    let mut lab = prepared();
    let s = &mut lab.store;
    s.save_recipe_record(&record("pink 1")).unwrap();
    let mut next = record("pink 2");
    next.parent = Some("pink 1".into());
    next.method = RecipeMethod::Correction;
    s.save_recipe_record(&next).unwrap();

    let r = s.recipe_record("pink 1").unwrap().expect("stored");
    let want = record("pink 1");
    assert_eq!(
        (r.name.as_str(), r.target.as_str(), r.pigment_set.as_str()),
        ("pink 1", "pink", "set-a")
    );
    assert_eq!(r.method, RecipeMethod::Local);
    assert_eq!(r.profile_model, "mc");
    assert_eq!((r.thickness_mm, r.part_mass_g), (Some(5.0), Some(300.0)));
    assert_eq!(r.distance, 1.5e-3);
    assert_eq!(r.prediction, want.prediction);
    assert_eq!(r.settings, want.settings);
    assert_eq!(r.recipe, want.recipe);
    assert_eq!(r.parent, None);
    // The plain recipe row is the Recipe JSON (what plan, sheet and edit read).
    assert_eq!(s.recipe("pink 1").unwrap(), want.recipe);

    let c = s.recipe_record("pink 2").unwrap().unwrap();
    assert_eq!(c.parent.as_deref(), Some("pink 1"));
    assert_eq!(c.method, RecipeMethod::Correction);
    let names: Vec<String> = s
        .recipe_records_of("pink")
        .unwrap()
        .into_iter()
        .map(|r| r.name)
        .collect();
    assert_eq!(names, ["pink 1", "pink 2"]);
    assert!(s.recipe_records_of("other").unwrap().is_empty());
    assert_eq!(s.recipe_record("nope").unwrap(), None);
    assert_eq!(s.free_recipe_name("pink 1").unwrap(), "pink 1 v2");
    assert_eq!(s.free_recipe_name("pink 3").unwrap(), "pink 3");
    assert_check_ok(s);
}

#[test]
fn bad_records_are_refused_with_nothing_written() {
    let mut lab = prepared();
    let s = &mut lab.store;
    s.save_recipe_record(&record("pink 1")).unwrap();
    s.save_recipe(&json!({"name": "plain", "fractions": {"red": 0.01}}))
        .unwrap();
    let before = rows(s);
    let mut cases: Vec<(NewRecipeRecord, &str)> = Vec::new();
    cases.push((record("pink 1"), "already has a recipe named 'pink 1'"));
    cases.push((record("plain"), "already has a recipe named 'plain'"));
    let mut r = record("x1");
    r.target = "teal".into();
    cases.push((r, "no target named 'teal'"));
    let mut r = record("x2");
    r.pigment_set = "set-b".into();
    cases.push((r, "no pigment set named 'set-b'"));
    let mut r = record("x3");
    r.recipe["fractions"]["green"] = json!(0.001);
    cases.push((
        r,
        "uses green that the lab's pigment set 'set-a' does not have",
    ));
    let mut r = record("x4");
    r.parent = Some("ghost".into());
    cases.push((r, "no recipe named 'ghost'"));
    let mut r = record("x5");
    r.thickness_mm = Some(0.0);
    cases.push((r, "thickness is 0"));
    let mut r = record("x6");
    r.recipe["fractions"]["red"] = json!(-0.1);
    cases.push((r, "fraction of red is -0.1"));
    let mut r = record("x7");
    r.recipe = json!({"fractions": {}});
    cases.push((r, "needs a \"name\""));
    for (r, want) in cases {
        let e = s.save_recipe_record(&r).unwrap_err().to_string();
        assert!(e.contains(want), "{want}: {e}");
        assert_eq!(rows(s), before, "nothing written for: {want}");
    }
    // A plain save does not overwrite a record, and the SQL refuses around the API.
    let e = s
        .save_recipe(&json!({"name": "pink 1", "fractions": {"red": 0.5}}))
        .unwrap_err()
        .to_string();
    assert!(e.contains("never overwritten"), "{e}");
    for sql in [
        "UPDATE recipe_records SET distance = 0",
        "DELETE FROM recipe_records",
        "UPDATE recipes SET recipe_json = '{}' WHERE name = 'pink 1'",
    ] {
        let e = s.connection().execute(sql, []).unwrap_err().to_string();
        assert!(
            e.contains("append-only") || e.contains("lab record"),
            "{sql}: {e}"
        );
    }
    assert_eq!(
        s.recipe("pink 1").unwrap(),
        record("pink 1").recipe,
        "unchanged"
    );
    assert_check_ok(s);
}
