//! Re-optimisation of a stuck final mix on the Table 2 plan: the machine asks for it with the
//! poured amounts fixed, the proposal keeps the mass balance and the limits, accepting it makes
//! the part the proposal predicted (checked with the planner's own composition routine from the
//! confirmed masses), the decision survives the weighing note and a resume, and declining goes
//! on with the best rescaling.

mod common;

use common::{plan, pour};
use tintlab_bench::reoptimise::{part_fractions, poured_mix, Role};
use tintlab_bench::{
    propose, Context, Decision, Effect, Event, Key, Machine, Phase, Proposal, ProposalState,
    Recorded, ReoptimiseError, ReoptimiseRequest,
};
use tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_dilution::accuracy;
use tintlab_fit::forward::{default_model, workspace_data_dir, ForwardModel};
use tintlab_model::{PigmentSet, Recipe};

struct Lab {
    model: Box<dyn ForwardModel>,
    set: PigmentSet,
    pipeline: ColorPipeline,
    recipes: Vec<Recipe>,
}

fn lab() -> Lab {
    let data = workspace_data_dir();
    Lab {
        model: default_model(&data).unwrap(),
        set: PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap(),
        pipeline: ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree)
            .unwrap(),
        recipes: Recipe::read_many(&data.join("recipes/papas2013-table2.json")).unwrap(),
    }
}

fn run_proposal(lab: &Lab, req: &ReoptimiseRequest) -> Result<Proposal, ReoptimiseError> {
    let recipe = lab
        .recipes
        .iter()
        .find(|r| Some(&r.name) == req.recipe.as_ref())
        .unwrap();
    propose(
        req,
        &Context {
            model: lab.model.as_ref(),
            set: &lab.set,
            pipeline: &lab.pipeline,
            thickness_mm: recipe.thickness_mm,
            target: None,
        },
    )
}

/// The plan made exactly up to s46, then blue as planned and green 5 g over: stuck.
fn stuck_at_s46() -> (Machine, Box<ReoptimiseRequest>, Vec<Recorded>) {
    let plan = plan();
    let s46 = plan.steps.iter().position(|s| s.id == "s46").unwrap();
    let mut log: Vec<Recorded> = plan.steps[..s46]
        .iter()
        .flat_map(|s| {
            s.inputs.iter().map(move |x| Recorded {
                step_id: s.id.clone(),
                grams: x.grams,
                decision: None,
            })
        })
        .collect();
    let mut m = Machine::resume_recorded(plan, &log).unwrap();
    for (k, extra) in [0.0, 5.0].into_iter().enumerate() {
        let t = m.target_g().unwrap() + extra;
        let e = pour(&mut m, t, extra > 0.0);
        log.push(Recorded {
            step_id: "s46".into(),
            grams: t,
            decision: None,
        });
        if k == 1 {
            let Effect::Reoptimise(req) = e else {
                panic!("no re-optimisation asked: {e:?} {:?}", m.view().notices)
            };
            return (m, req, log);
        }
    }
    unreachable!()
}

#[test]
fn a_stuck_final_mix_is_reoptimised_with_the_poured_amounts_fixed() {
    let lab = lab();
    let (mut m, req, log) = stuck_at_s46();
    assert!(matches!(m.phase(), Phase::Reoptimise { .. }));
    assert_eq!(m.proposal(), &ProposalState::Computing);
    assert_eq!(req.recipe.as_deref(), Some("silicone mixture 1"));
    let roles: Vec<Role> = req.inputs.iter().map(|x| x.role).collect();
    assert_eq!(roles.last(), Some(&Role::Catalyst));
    assert_eq!(req.inputs[5].role, Role::Base);
    assert_eq!(req.inputs[0].weighed_g, Some(log[log.len() - 2].grams));
    assert_eq!(req.inputs[1].weighed_g, Some(log[log.len() - 1].grams));
    assert!(req.inputs[2..].iter().all(|x| x.weighed_g.is_none()));

    let p = run_proposal(&lab, &req).unwrap();
    // Poured amounts stay, the rest is new; mass balance and limits hold.
    assert_eq!(p.targets_g[0], req.inputs[0].weighed_g.unwrap());
    assert_eq!(p.targets_g[1], req.inputs[1].weighed_g.unwrap());
    let part_a: f64 = p.targets_g[..6].iter().sum();
    assert!((p.targets_g[6] - req.catalyst_ratio * part_a).abs() < 1e-6);
    assert!(p.total_proposed_g >= 300.0 - 1e-6 && p.total_proposed_g <= 1000.0);
    for (j, x) in req.inputs.iter().enumerate() {
        if let Some(av) = x.available_g {
            assert!(p.targets_g[j] <= av + 1e-9, "{} over what it holds", x.name);
        }
        assert!(p.targets_g[j] >= 0.0);
    }
    // Green is 6 % over and blue cannot follow, so rescaling (declining) dilutes blue with the
    // whole mix: about 0.6 ΔE00 here. Green barely colours the part, so the optimiser keeps
    // blue's fraction by taking the over-poured mass out of the base: well below 0.1 ΔE00.
    assert!(
        p.delta_e00_vs_plan.proposed < 0.1
            && p.delta_e00_vs_plan.proposed < p.delta_e00_vs_plan.declined / 5.0,
        "{:?}",
        p.delta_e00_vs_plan
    );
    assert!(p.rows[5].proposed_g < p.rows[5].planned_g, "less base");
    assert!(
        ((p.fractions_proposed["blue"] - 7.35e-5) / 7.35e-5).abs()
            < ((p.fractions_declined["blue"] - 7.35e-5) / 7.35e-5).abs()
    );
    assert_eq!(p.delta_e00_vs_plan.planned, 0.0);
    let (f, total) = part_fractions(&req, &p.targets_g);
    assert!((total - p.total_proposed_g).abs() < 1e-9);
    assert_eq!(f, p.fractions_proposed);

    // Accept: the remaining additions take the proposal's amounts; pour them exactly.
    m.handle(Event::Proposal(Ok(Box::new(p.clone()))));
    assert!(matches!(m.proposal(), ProposalState::Ready { .. }));
    assert_eq!(m.view().proposal, m.proposal().clone());
    let taken = match m.handle(Event::Key(Key::AcceptProposal)) {
        Effect::Decided(t) => t,
        e => panic!("the decision is handed to the runner to record at once: {e:?}"),
    };
    assert_eq!(m.phase(), &Phase::Tare);
    assert_eq!(m.target_g(), Some(p.targets_g[2]));
    assert_eq!(taken.step_id, "s46");
    assert_eq!(taken.targets_g, p.targets_g);
    assert_eq!(taken.proposal.as_deref(), Some(&p));
    assert!(matches!(
        &taken.decision,
        Decision::Reoptimised { targets_g, .. } if *targets_g == p.targets_g
    ));
    assert!(!taken.reason.is_empty());
    // Killed right after the key (no weighing since): the recorded decision is replayed.
    let at_key = Machine::resume_decided(plan(), &log, Some(&taken.decision)).unwrap();
    assert_eq!(at_key.phase(), &Phase::Tare);
    assert_eq!(at_key.position(), m.position());
    assert_eq!(at_key.target_g(), m.target_g());
    assert_eq!(at_key.view().additions, m.view().additions);
    let mut decision = None;
    let mut log = log;
    while m.current_step_id().as_deref() == Some("s46") {
        let t = m.target_g().unwrap();
        m.handle(Event::Key(Key::Tare));
        m.handle(Event::Reading {
            grams: t,
            stable: true,
        });
        let Effect::Record(c) = m.handle(Event::Key(Key::Confirm)) else {
            panic!("{:?}", m.view())
        };
        if decision.is_none() {
            decision = c.decision.clone();
            assert!(
                decision.is_some(),
                "the decision travels with the next weighing"
            );
        } else {
            assert_eq!(c.decision, None, "only once");
        }
        log.push(Recorded {
            step_id: "s46".into(),
            grams: t,
            decision: c.decision.clone(),
        });
        assert_eq!(m.handle(Event::Committed), Effect::None, "no new conflict");
    }
    // The part made is the one predicted, by the planner's own composition routine.
    let w = m.weighed().to_vec();
    let s46 = m.plan().steps.iter().position(|s| s.id == "s46").unwrap();
    let made = &accuracy::simulate(m.plan(), |i, j| w[i][j].unwrap_or(0.0))[s46];
    for (pigment, want) in &p.fractions_proposed {
        let got = made[pigment];
        assert!(
            ((got - want) / want).abs() < 1e-9,
            "{pigment}: {got} vs {want}"
        );
    }

    // The note carries the decision exactly, and a resume replays it.
    let d = decision.unwrap();
    let note = d.to_note();
    assert!(note.contains("\u{394}E00"), "{note}");
    assert_eq!(Decision::from_note(&note), Some(d.clone()));
    let replay = Machine::resume_recorded(plan(), &log).unwrap();
    assert_eq!(replay.position(), m.position());
    assert_eq!(replay.weighed(), m.weighed());
    assert_eq!(replay.target_g(), m.target_g());
    assert_eq!(replay.last_confirmed(), m.last_confirmed());
}

#[test]
fn declining_goes_on_with_the_rescaling_and_resume_asks_again() {
    let (m0, req, log) = stuck_at_s46();
    // Resumed right at the stuck step: still stuck, and the preview is asked for again.
    let mut r = Machine::resume_recorded(plan(), &log).unwrap();
    assert!(matches!(r.phase(), Phase::Reoptimise { .. }));
    assert_eq!(r.proposal(), &ProposalState::None);
    match r.request_proposal() {
        Effect::Reoptimise(again) => assert_eq!(again, req),
        e => panic!("{e:?}"),
    }
    assert_eq!(r.request_proposal(), Effect::None, "asked once");
    // Accepting without a proposal is refused with a reason; declining goes on.
    r.handle(Event::Proposal(Err("no pigment set".into())));
    r.handle(Event::Key(Key::AcceptProposal));
    assert!(matches!(r.phase(), Phase::Reoptimise { .. }));
    assert!(r.view().notices.last().unwrap().contains("no pigment set"));
    match r.handle(Event::Key(Key::Decline)) {
        Effect::Decided(t) => {
            assert!(matches!(t.decision, Decision::Declined { .. }));
            assert_eq!(t.proposal, None, "none was ready");
            assert_eq!(t.targets_g[2], req.inputs[2].declined_g);
        }
        e => panic!("{e:?}"),
    }
    assert_eq!(r.phase(), &Phase::Tare);
    assert_eq!(r.target_g(), Some(req.inputs[2].declined_g));
    let _ = m0;
    // The rest of the step is poured to the declined targets without asking again.
    let mut first = true;
    while r.current_step_id().as_deref() == Some("s46") {
        let t = r.target_g().unwrap();
        r.handle(Event::Key(Key::Tare));
        r.handle(Event::Reading {
            grams: t,
            stable: true,
        });
        let Effect::Record(c) = r.handle(Event::Key(Key::Confirm)) else {
            panic!("{:?}", r.view())
        };
        if first {
            let note = c.decision.as_ref().unwrap().to_note();
            assert!(
                matches!(Decision::from_note(&note), Some(Decision::Declined { .. })),
                "{note}"
            );
            first = false;
        }
        assert_eq!(r.handle(Event::Committed), Effect::None);
    }
}

#[test]
fn a_dilution_cannot_be_reoptimised() {
    let (_, req, _) = stuck_at_s46();
    let mut dil = (*req).clone();
    dil.recipe = None;
    match poured_mix(&dil) {
        Err(ReoptimiseError::NotApplicable(m)) => assert!(m.contains("dilution"), "{m}"),
        other => panic!("{other:?}"),
    }
    let mut late = (*req).clone();
    let n = late.inputs.len();
    late.inputs[n - 1].weighed_g = Some(27.0);
    assert!(matches!(
        poured_mix(&late),
        Err(ReoptimiseError::NotApplicable(_))
    ));
}

#[test]
fn the_preview_reports_the_colour_against_a_measured_target() {
    // The planned part "measured" through the forward model (noise-free) as the target: the
    // planned part is then ~0 away from it (its single-material fit reproduces it) and the
    // other two about as far as from the plan.
    let lab = lab();
    let (_, req, _) = stuck_at_s46();
    let recipe = lab
        .recipes
        .iter()
        .find(|r| r.name == "silicone mixture 1")
        .unwrap();
    let mix = lab.set.mix(&req.planned_fractions).unwrap();
    let slabs = tintlab_fit::synth::slabs_of(&mix, recipe.thickness_mm, lab.set.eta);
    let spec = tintlab_fit::synth::MeasureSpec {
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        ..Default::default()
    };
    let target = tintlab_fit::synth::measure_by_model(
        "target: silicone mixture 1",
        &slabs,
        lab.model.as_ref(),
        &spec,
    )
    .unwrap();
    let p = propose(
        &req,
        &Context {
            model: lab.model.as_ref(),
            set: &lab.set,
            pipeline: &lab.pipeline,
            thickness_mm: recipe.thickness_mm,
            target: Some(&target),
        },
    )
    .unwrap();
    let t = p.delta_e00_vs_target.unwrap();
    assert!(t.planned < 0.05, "{t:?}");
    assert!(
        (t.proposed - p.delta_e00_vs_plan.proposed).abs() < 0.05,
        "{t:?}"
    );
}
