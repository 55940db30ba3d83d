//! The workflow state machine: one addition at a time, tare, pour, confirm, record, next.
//! It holds the current targets (recomputed after every confirmed addition), the live reading,
//! and the confirmed masses; the runner feeds it [`Event`]s and carries out its [`Effect`]s.

use std::collections::BTreeMap;

use serde::Serialize;
use tintlab_dilution::{Plan, SourceKind, StepKind};

use crate::recompute::{is_catalyst, retarget, Actuals};
use crate::reoptimise::{Proposal, ReoptimiseRequest, RequestInput, Role};
use crate::view::{AdditionView, Band, View};

/// A key the technician (or a script) presses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Key {
    /// The container is on the pan: tare the balance.
    Tare,
    /// Confirm the addition (only inside tolerance on a stable reading).
    Confirm,
    /// Confirm outside tolerance or unstable, knowingly; the record says so.
    Override,
    /// Decline re-optimisation when the recipe's ratios cannot be restored: go on with the best
    /// rescaling (the deviation is accepted). Same as [`Key::Decline`].
    Accept,
    /// Decline re-optimisation (accept the deviation).
    Decline,
    /// Take the re-optimised remaining amounts of the proposal shown.
    AcceptProposal,
}

/// What the technician chose when a step's ratios could not be restored. The runner records it
/// at once as its own row ([`Effect::Decided`]), and it also travels with the next confirmed
/// addition of the step (the runner writes it into that weighing's note, which is how databases
/// from before the decision table carry it), so a resumed run replays it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "decision", rename_all = "snake_case")]
pub enum Decision {
    /// The re-optimised amounts: the new target of every input of the step, g.
    Reoptimised {
        targets_g: Vec<f64>,
        summary: String,
    },
    /// The deviation accepted (the best rescaling).
    Declined { summary: String },
}

const TARGETS_TAG: &str = "targets_g=[";

impl Decision {
    pub fn summary(&self) -> &str {
        match self {
            Decision::Reoptimised { summary, .. } | Decision::Declined { summary } => summary,
        }
    }

    /// The text for the weighing's note: the summary, and for a re-optimisation the targets in
    /// full precision (Rust prints the shortest decimal that reads back to the same f64).
    pub fn to_note(&self) -> String {
        match self {
            Decision::Reoptimised { targets_g, summary } => {
                let list: Vec<String> = targets_g.iter().map(|g| g.to_string()).collect();
                format!("{summary}; {TARGETS_TAG}{}]", list.join(","))
            }
            Decision::Declined { summary } => summary.clone(),
        }
    }

    /// The decision a note carries, if any (notes written by [`Decision::to_note`]).
    pub fn from_note(note: &str) -> Option<Decision> {
        if let Some(at) = note.find(TARGETS_TAG) {
            let rest = &note[at + TARGETS_TAG.len()..];
            let list = &rest[..rest.find(']')?];
            let targets_g: Option<Vec<f64>> = list
                .split(',')
                .map(|t| {
                    t.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|g| g.is_finite() && *g >= 0.0)
                })
                .collect();
            let head = &note[..at];
            let summary = head.strip_suffix("; ").unwrap_or(head).to_string();
            return Some(Decision::Reoptimised {
                targets_g: targets_g?,
                summary,
            });
        }
        note.contains(DECLINED_TAG).then(|| Decision::Declined {
            summary: note.to_string(),
        })
    }
}

const DECLINED_TAG: &str = "re-optimisation declined";

/// One recorded weighing, as a resumed run replays it.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    pub step_id: String,
    pub grams: f64,
    /// The decision recorded with it (see [`Decision`]).
    pub decision: Option<Decision>,
}

/// Where the re-optimisation of a stuck step stands.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum ProposalState {
    /// Not asked for (no stuck step, or just resumed: [`Machine::request_proposal`]).
    None,
    /// The runner is computing it.
    Computing,
    Ready {
        proposal: Box<Proposal>,
    },
    /// Re-optimisation is not possible here; the reason says why (declining is the way on).
    Unavailable {
        reason: String,
    },
}

/// What the machine consumes.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A reading of the net mass on the pan, g, and whether it is stable.
    Reading {
        grams: f64,
        stable: bool,
    },
    /// The balance cannot give a reading (disconnected, not grams, overload, never stable...).
    Fault(String),
    Key(Key),
    /// The runner committed the weighing the last [`Effect::Record`] asked for.
    Committed,
    /// The runner could not record it (the reason is shown; the addition stays open).
    RecordFailed(String),
    /// The re-optimisation the last [`Effect::Reoptimise`] asked for, or why there is none.
    Proposal(Result<Box<Proposal>, String>),
}

/// What the runner must do after an event.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    None,
    /// Tare the balance now.
    Tare,
    /// Write this weighing in one transaction, then send [`Event::Committed`].
    Record(Confirmed),
    /// Re-optimise this step ([`crate::reoptimise::propose`]), then send [`Event::Proposal`].
    Reoptimise(Box<ReoptimiseRequest>),
    /// A decision on a stuck step was taken: record it now (nothing to send back; the machine
    /// already goes on with the decided targets).
    Decided(Box<Taken>),
}

/// A decision as taken at the bench, with what the technician saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Taken {
    pub step_id: String,
    /// Why the step's ratios could not be restored.
    pub reason: String,
    pub decision: Decision,
    /// The step's target of every input from now on, g.
    pub targets_g: Vec<f64>,
    /// The proposal shown when the key was pressed, if one was ready.
    pub proposal: Option<Box<Proposal>>,
}

/// A confirmed addition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Confirmed {
    pub step_index: usize,
    pub step_id: String,
    pub input_index: usize,
    /// The container filled (the step's label).
    pub container_label: String,
    /// The plan's `Input::from` and its kind.
    pub from: String,
    pub source: SourceKind,
    pub target_g: f64,
    pub actual_g: f64,
    pub stable: bool,
    /// Confirmed outside tolerance or unstable by an explicit override.
    pub overridden: bool,
    /// The last addition of its step.
    pub completes_step: bool,
    /// The decision taken in this step before this addition, to record with it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decision: Option<Decision>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum Phase {
    /// Place the container and tare.
    Tare,
    /// Pour; the live reading is compared with the band.
    Pour,
    /// A balance fault; resumes at the paused phase on the next good reading.
    Paused {
        message: String,
        resume_tared: bool,
    },
    /// Waiting for the runner to commit the confirmed weighing.
    Recording,
    /// The step's ratios cannot be restored: re-optimise the recipe with the poured amounts
    /// fixed, or accept the deviation (`Key::Accept`).
    Reoptimise {
        step_id: String,
        reason: String,
    },
    Done,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MachineError {
    #[error("the plan has no steps")]
    EmptyPlan,
    #[error("recorded weighing {index} is for step {got}, but the plan is at step {expected}: the database does not follow this plan's order; check `tintlab bench status`")]
    OutOfOrder {
        index: usize,
        got: String,
        expected: String,
    },
    #[error("recorded weighing {index} for step {step} is not a finite positive mass ({grams} g)")]
    BadMass {
        index: usize,
        step: String,
        grams: f64,
    },
}

/// The bench workflow over one plan.
#[derive(Debug, Clone)]
pub struct Machine {
    plan: Plan,
    /// The plan with each decided step's amounts replaced by the decided ones (what the
    /// recomputation restores from then on).
    reference: Plan,
    /// Steps whose amounts were decided (re-optimised or deviation accepted).
    decided: Vec<bool>,
    proposal: ProposalState,
    /// Decided, not yet recorded with an addition.
    decision: Option<Decision>,
    tolerance_g: f64,
    /// Current target of every input of every step, g.
    targets: Vec<Vec<f64>>,
    weighed: Vec<Vec<Option<f64>>>,
    /// Pigment fractions of every step's result: actual once made, planned before.
    fractions: Vec<BTreeMap<String, f64>>,
    step: usize,
    input: usize,
    phase: Phase,
    live: Option<(f64, bool)>,
    pending: Option<Confirmed>,
    last_confirmed: Option<Confirmed>,
    notices: Vec<String>,
}

impl Machine {
    pub fn new(plan: Plan) -> Result<Machine, MachineError> {
        if plan.steps.is_empty() {
            return Err(MachineError::EmptyPlan);
        }
        let targets = plan
            .steps
            .iter()
            .map(|s| s.inputs.iter().map(|x| x.grams).collect())
            .collect();
        let weighed = plan
            .steps
            .iter()
            .map(|s| vec![None; s.inputs.len()])
            .collect();
        let fractions = plan.steps.iter().map(|s| s.fractions.clone()).collect();
        let tolerance_g = plan.rules.balance_accuracy_g;
        let decided = vec![false; plan.steps.len()];
        let mut m = Machine {
            reference: plan.clone(),
            plan,
            decided,
            proposal: ProposalState::None,
            decision: None,
            tolerance_g,
            targets,
            weighed,
            fractions,
            step: 0,
            input: 0,
            phase: Phase::Tare,
            live: None,
            pending: None,
            last_confirmed: None,
            notices: Vec::new(),
        };
        m.skip_empty();
        Ok(m)
    }

    /// A machine at the point where the recorded weighings (step id and actual grams, oldest
    /// first) leave it, recomputing exactly as it did live (stuck steps: declined).
    pub fn resume(plan: Plan, recorded: &[(String, f64)]) -> Result<Machine, MachineError> {
        let list: Vec<Recorded> = recorded
            .iter()
            .map(|(step_id, grams)| Recorded {
                step_id: step_id.clone(),
                grams: *grams,
                decision: None,
            })
            .collect();
        Self::resume_recorded(plan, &list)
    }

    /// As [`Machine::resume`], replaying the decisions recorded with the weighings: a stuck step
    /// followed by a weighing that carries a re-optimisation takes its amounts, otherwise the
    /// deviation was accepted. A stuck step after the last weighing stays stuck (call
    /// [`Machine::request_proposal`]).
    pub fn resume_recorded(plan: Plan, recorded: &[Recorded]) -> Result<Machine, MachineError> {
        Self::resume_decided(plan, recorded, None)
    }

    /// As [`Machine::resume_recorded`], and then, when the plan is stuck after the last weighing,
    /// the decision taken there (`trailing`, recorded when its key was pressed) is replayed too.
    pub fn resume_decided(
        plan: Plan,
        recorded: &[Recorded],
        trailing: Option<&Decision>,
    ) -> Result<Machine, MachineError> {
        let mut m = Machine::new(plan)?;
        for (index, r) in recorded.iter().enumerate() {
            if matches!(m.phase, Phase::Reoptimise { .. }) {
                m.replay_decision(r.decision.as_ref());
            }
            let expected = m.current_step_id().unwrap_or_default();
            if r.step_id != expected {
                return Err(MachineError::OutOfOrder {
                    index,
                    got: r.step_id.clone(),
                    expected,
                });
            }
            if !(r.grams.is_finite() && r.grams > 0.0) {
                return Err(MachineError::BadMass {
                    index,
                    step: r.step_id.clone(),
                    grams: r.grams,
                });
            }
            let mut c = m.confirmation(r.grams, true, false);
            c.decision = m.decision.clone();
            m.pending = Some(c);
            m.phase = Phase::Recording;
            m.handle(Event::Committed);
        }
        if matches!(m.phase, Phase::Reoptimise { .. }) {
            m.proposal = ProposalState::None;
            if let Some(d) = trailing {
                m.replay_decision(Some(d));
            }
        }
        Ok(m)
    }

    /// Take a recorded decision at a stuck step (none recorded: the deviation was accepted).
    fn replay_decision(&mut self, d: Option<&Decision>) {
        match d {
            Some(Decision::Reoptimised { targets_g, summary })
                if targets_g.len() == self.targets[self.step].len() =>
            {
                self.decide(
                    targets_g.clone(),
                    Decision::Reoptimised {
                        targets_g: targets_g.clone(),
                        summary: summary.clone(),
                    },
                );
            }
            Some(d) => self.decline(Some(d.summary().to_string())),
            None => self.decline(None),
        }
    }

    /// The decision just taken at the stuck step `step_id`, for the runner to record.
    fn taken(&self, step_id: String, reason: String, proposal: ProposalState) -> Effect {
        let Some(decision) = self.decision.clone() else {
            return Effect::None;
        };
        Effect::Decided(Box::new(Taken {
            step_id,
            reason,
            decision,
            targets_g: self.targets[self.step].clone(),
            proposal: match proposal {
                ProposalState::Ready { proposal } => Some(proposal),
                _ => None,
            },
        }))
    }

    /// When stuck without a proposal (just resumed): ask the runner for one.
    pub fn request_proposal(&mut self) -> Effect {
        match (&self.phase, &self.proposal) {
            (Phase::Reoptimise { reason, .. }, ProposalState::None) => {
                let req = self.request(reason.clone());
                self.proposal = ProposalState::Computing;
                Effect::Reoptimise(Box::new(req))
            }
            _ => Effect::None,
        }
    }

    pub fn proposal(&self) -> &ProposalState {
        &self.proposal
    }

    /// How many notices the machine has given (a key that was refused adds one).
    pub fn notice_count(&self) -> usize {
        self.notices.len()
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    pub fn phase(&self) -> &Phase {
        &self.phase
    }

    pub fn is_done(&self) -> bool {
        self.phase == Phase::Done
    }

    pub fn current_step_id(&self) -> Option<String> {
        (!self.is_done()).then(|| self.plan.steps[self.step].id.clone())
    }

    /// (step index, input index) of the addition in progress.
    pub fn position(&self) -> Option<(usize, usize)> {
        (!self.is_done()).then_some((self.step, self.input))
    }

    /// The target of the current addition, g.
    pub fn target_g(&self) -> Option<f64> {
        (!self.is_done()).then(|| self.targets[self.step][self.input])
    }

    pub fn tolerance_g(&self) -> f64 {
        self.tolerance_g
    }

    /// Actual pigment fractions of every step made so far (planned for the rest).
    pub fn step_fractions(&self) -> &[BTreeMap<String, f64>] {
        &self.fractions
    }

    /// Confirmed masses, per step and input.
    pub fn weighed(&self) -> &[Vec<Option<f64>>] {
        &self.weighed
    }

    pub fn last_confirmed(&self) -> Option<&Confirmed> {
        self.last_confirmed.as_ref()
    }

    pub fn done_steps(&self) -> usize {
        self.weighed
            .iter()
            .filter(|w| w.iter().all(Option::is_some))
            .count()
    }

    fn band(&self) -> Option<Band> {
        let (g, _) = self.live?;
        Some(Band::of(g, self.target_g()?, self.tolerance_g))
    }

    fn confirmation(&self, actual_g: f64, stable: bool, overridden: bool) -> Confirmed {
        let step = &self.plan.steps[self.step];
        let input = &step.inputs[self.input];
        Confirmed {
            step_index: self.step,
            step_id: step.id.clone(),
            input_index: self.input,
            container_label: step.label.clone(),
            from: input.from.clone(),
            source: input.source,
            target_g: self.targets[self.step][self.input],
            actual_g,
            stable,
            overridden,
            completes_step: self.input + 1 == step.inputs.len(),
            decision: None,
        }
    }

    /// Feed one event; returns what the runner must do.
    pub fn handle(&mut self, event: Event) -> Effect {
        match (event, self.phase.clone()) {
            (_, Phase::Done) => Effect::None,
            (Event::Reading { grams, stable }, phase) => {
                if !grams.is_finite() {
                    return self.handle(Event::Fault(format!(
                        "the balance gave a reading that is not a number ({grams})"
                    )));
                }
                self.live = Some((grams, stable));
                if let Phase::Paused { resume_tared, .. } = phase {
                    self.notices.push("balance reading again: resumed".into());
                    self.phase = if resume_tared {
                        Phase::Pour
                    } else {
                        Phase::Tare
                    };
                }
                Effect::None
            }
            (Event::Fault(message), Phase::Tare | Phase::Pour) => {
                let resume_tared = self.phase == Phase::Pour;
                self.live = None;
                self.phase = Phase::Paused {
                    message,
                    resume_tared,
                };
                Effect::None
            }
            (Event::Fault(message), Phase::Paused { resume_tared, .. }) => {
                self.phase = Phase::Paused {
                    message,
                    resume_tared,
                };
                Effect::None
            }
            (Event::Fault(_), _) => Effect::None,
            (Event::Key(Key::Tare), Phase::Tare | Phase::Pour) => {
                self.live = None;
                self.phase = Phase::Pour;
                Effect::Tare
            }
            (Event::Key(k @ (Key::Confirm | Key::Override)), Phase::Pour) => {
                let Some((grams, stable)) = self.live else {
                    self.notices
                        .push("no reading yet: wait for the balance".into());
                    return Effect::None;
                };
                let inside = self.band() == Some(Band::Inside);
                if k == Key::Confirm && !(inside && stable) {
                    self.notices.push(if inside {
                        "not stable yet: wait for the reading to settle, or override".into()
                    } else {
                        format!(
                            "{grams:.3} g is outside {:.3} +- {:.3} g: pour or remove, or override",
                            self.target_g().unwrap_or(0.0),
                            self.tolerance_g
                        )
                    });
                    return Effect::None;
                }
                if grams.is_nan() || grams <= 0.0 {
                    self.notices.push(format!(
                        "{grams:.3} g cannot be recorded: nothing was added"
                    ));
                    return Effect::None;
                }
                let mut c = self.confirmation(grams, stable, !(inside && stable));
                c.decision = self.decision.clone();
                self.pending = Some(c.clone());
                self.phase = Phase::Recording;
                Effect::Record(c)
            }
            (Event::Committed, Phase::Recording) => {
                let c = self
                    .pending
                    .take()
                    .expect("a pending weighing while recording");
                self.apply(c)
            }
            (Event::RecordFailed(reason), Phase::Recording) => {
                self.pending = None;
                self.notices.push(format!("not recorded: {reason}"));
                self.phase = Phase::Pour;
                Effect::None
            }
            (Event::Key(Key::Accept | Key::Decline), Phase::Reoptimise { step_id, reason }) => {
                let shown = self.proposal.clone();
                self.decline(None);
                self.taken(step_id, reason, shown)
            }
            (Event::Key(Key::AcceptProposal), Phase::Reoptimise { step_id, reason }) => {
                let shown = self.proposal.clone();
                match shown.clone() {
                    ProposalState::Ready { proposal } => {
                        let d = &proposal.delta_e00_vs_plan;
                        let mut summary = format!(
                            "re-optimised {} at {}: accepted, predicted \u{394}E00 {:.2} against the planned part ({:.2} if declined), part {:.2} g",
                            proposal.recipe, proposal.step_id, d.proposed, d.declined, proposal.total_proposed_g
                        );
                        if let (Some(t), Some(name)) = (&proposal.delta_e00_vs_target, &proposal.target) {
                            summary.push_str(&format!(
                                "; against {name}: {:.2} (planned {:.2})",
                                t.proposed, t.planned
                            ));
                        }
                        let targets = proposal.targets_g.clone();
                        self.decide(
                            targets.clone(),
                            Decision::Reoptimised {
                                targets_g: targets,
                                summary,
                            },
                        );
                        return self.taken(step_id, reason, shown);
                    }
                    other => self.notices.push(match other {
                        ProposalState::Computing => {
                            "the re-optimisation is still being computed; wait for the preview, or decline".into()
                        }
                        ProposalState::Unavailable { reason } => {
                            format!("no re-optimised recipe to accept ({reason}); decline to go on")
                        }
                        _ => "no re-optimised recipe to accept".into(),
                    }),
                }
                Effect::None
            }
            (Event::Proposal(result), Phase::Reoptimise { .. }) => {
                self.proposal = match result {
                    Ok(p) if p.step_index == self.step => ProposalState::Ready { proposal: p },
                    Ok(_) => return Effect::None,
                    Err(reason) => ProposalState::Unavailable { reason },
                };
                Effect::None
            }
            _ => Effect::None,
        }
    }

    fn apply(&mut self, c: Confirmed) -> Effect {
        self.weighed[c.step_index][c.input_index] = Some(c.actual_g);
        if c.decision.is_some() {
            self.decision = None;
        }
        let off = (c.actual_g - c.target_g).abs() > self.tolerance_g;
        if off {
            self.notices.push(format!(
                "{} {}: {:.3} g poured against {:.3} g ({:+.3} g)",
                c.step_id,
                c.from,
                c.actual_g,
                c.target_g,
                c.actual_g - c.target_g
            ));
        }
        self.last_confirmed = Some(c);
        self.live = None;
        if self.input + 1 < self.plan.steps[self.step].inputs.len() {
            self.input += 1;
            self.phase = Phase::Tare;
            self.retarget_current(off)
        } else {
            self.finish_step()
        }
    }

    /// The step goes on with these amounts (weighed inputs: their actual mass); recomputations
    /// from now on restore them, with the sources' actual fractions as the step's plan.
    fn decide(&mut self, targets_g: Vec<f64>, decision: Decision) {
        let i = self.step;
        for (x, t) in self.reference.steps[i].inputs.iter_mut().zip(&targets_g) {
            x.grams = *t;
        }
        self.reference.steps[i].total_grams = targets_g.iter().sum();
        self.targets[i] = targets_g;
        self.decided[i] = true;
        self.notices.push(decision.summary().to_string());
        self.decision = Some(decision);
        self.proposal = ProposalState::None;
        self.phase = Phase::Tare;
    }

    /// Go on with the best rescaling (the targets the machine set when it got stuck).
    fn decline(&mut self, summary: Option<String>) {
        let i = self.step;
        let summary = summary.unwrap_or_else(|| {
            let mut s = format!(
                "{DECLINED_TAG} at {}: deviation accepted, continuing with the best restorable targets",
                self.plan.steps[i].id
            );
            if let ProposalState::Ready { proposal } = &self.proposal {
                s.push_str(&format!(
                    " (predicted \u{394}E00 {:.2} against the planned part; re-optimised: {:.2})",
                    proposal.delta_e00_vs_plan.declined, proposal.delta_e00_vs_plan.proposed
                ));
            }
            s
        });
        let targets = self.targets[i].clone();
        self.decide(targets, Decision::Declined { summary });
    }

    /// The stuck step as data for the re-optimisation.
    fn request(&self, reason: String) -> ReoptimiseRequest {
        let i = self.step;
        let step = &self.plan.steps[i];
        let reference = &self.reference.steps[i];
        let avail = self.available();
        let inputs: Vec<RequestInput> = step
            .inputs
            .iter()
            .enumerate()
            .map(|(j, x)| {
                let fractions = self.source_fractions(i, j);
                let role = if is_catalyst(&self.plan, &x.from, x.source) {
                    Role::Catalyst
                } else if fractions.values().all(|c| *c <= 0.0) {
                    Role::Base
                } else {
                    Role::Pigment
                };
                RequestInput {
                    name: self.plan.source_name(x),
                    role,
                    fractions,
                    weighed_g: self.weighed[i][j],
                    planned_g: reference.inputs[j].grams,
                    declined_g: self.targets[i][j],
                    available_g: avail[j],
                }
            })
            .collect();
        let part_a: f64 = inputs
            .iter()
            .filter(|x| x.role != Role::Catalyst)
            .map(|x| x.planned_g)
            .sum();
        let cat: f64 = inputs
            .iter()
            .filter(|x| x.role == Role::Catalyst)
            .map(|x| x.planned_g)
            .sum();
        ReoptimiseRequest {
            step_index: i,
            step_id: step.id.clone(),
            label: step.label.clone(),
            recipe: match step.kind {
                StepKind::FinalMix => {
                    Some(step.recipe.clone().unwrap_or_else(|| step.label.clone()))
                }
                _ => None,
            },
            reason,
            inputs,
            planned_fractions: step.fractions.clone(),
            catalyst_ratio: if part_a > 0.0 { cat / part_a } else { 0.0 },
            min_total_g: step.total_grams * (1.0 - 1e-9),
            max_total_g: self.plan.rules.max_container_g,
            max_total_fraction: self.plan.rules.max_total_fraction,
        }
    }

    fn finish_step(&mut self) -> Effect {
        let i = self.step;
        let step = &self.plan.steps[i];
        let mut pigment_g: BTreeMap<String, f64> = BTreeMap::new();
        let mut total = 0.0;
        for j in 0..step.inputs.len() {
            let m = self.weighed[i][j].unwrap_or(0.0);
            total += m;
            for (p, c) in self.source_fractions(i, j) {
                *pigment_g.entry(p).or_default() += m * c;
            }
        }
        self.fractions[i] = pigment_g
            .into_iter()
            .map(|(p, g)| (p, if total > 0.0 { g / total } else { 0.0 }))
            .collect();
        self.step += 1;
        self.input = 0;
        self.skip_empty();
        if self.step >= self.plan.steps.len() {
            self.phase = Phase::Done;
            Effect::None
        } else {
            self.phase = Phase::Tare;
            self.retarget_current(false)
        }
    }

    fn skip_empty(&mut self) {
        while self.step < self.plan.steps.len() && self.plan.steps[self.step].inputs.is_empty() {
            self.step += 1;
        }
        if self.step >= self.plan.steps.len() {
            self.phase = Phase::Done;
        }
    }

    fn source_fractions(&self, i: usize, j: usize) -> BTreeMap<String, f64> {
        let input = &self.plan.steps[i].inputs[j];
        match input.source {
            SourceKind::Step => self
                .plan
                .steps
                .iter()
                .position(|s| s.id == input.from)
                .map(|k| self.fractions[k].clone())
                .unwrap_or_default(),
            _ => self
                .plan
                .source_fractions(input)
                .cloned()
                .unwrap_or_default(),
        }
    }

    /// Grams the source of input j of the current step can still give to it.
    fn available(&self) -> Vec<Option<f64>> {
        let i = self.step;
        let step = &self.plan.steps[i];
        step.inputs
            .iter()
            .enumerate()
            .map(|(j, input)| {
                if input.source != SourceKind::Step {
                    return None;
                }
                let s = self.plan.steps.iter().position(|x| x.id == input.from)?;
                let made: f64 = self.weighed[s].iter().flatten().sum();
                let mut left = made;
                for (k, st) in self.plan.steps.iter().enumerate() {
                    for (l, x) in st.inputs.iter().enumerate() {
                        if x.source != SourceKind::Step || x.from != input.from || (k, l) == (i, j)
                        {
                            continue;
                        }
                        left -= self.weighed[k][l].unwrap_or(if k >= i {
                            self.targets[k][l]
                        } else {
                            0.0
                        });
                    }
                }
                Some(left.max(0.0))
            })
            .collect()
    }

    fn retarget_current(&mut self, after_off: bool) -> Effect {
        let i = self.step;
        let before = self.targets[i].clone();
        let avail = self.available();
        let own: Option<Vec<BTreeMap<String, f64>>> = self.decided[i].then(|| {
            (0..self.plan.steps[i].inputs.len())
                .map(|j| self.source_fractions(i, j))
                .collect()
        });
        let result = retarget(
            &self.reference,
            i,
            &Actuals {
                weighed_g: &self.weighed[i],
                step_fractions: &self.fractions,
                available_g: &avail,
                sigma_g: self.tolerance_g,
                planned_source_fractions: own.as_deref(),
            },
        );
        let step_id = self.plan.steps[i].id.clone();
        match result {
            Ok(r) => {
                self.targets[i] = r.targets_g;
                let changed = before
                    .iter()
                    .zip(&self.targets[i])
                    .skip(self.input)
                    .any(|(a, b)| (a - b).abs() > self.tolerance_g);
                if after_off || changed {
                    let list: Vec<String> = self.plan.steps[i]
                        .inputs
                        .iter()
                        .zip(&self.targets[i])
                        .skip(self.input)
                        .map(|(x, t)| format!("{} {t:.3} g", x.from))
                        .collect();
                    self.notices.push(format!(
                        "{step_id} recomputed (scale {:.4}): {}",
                        r.scale,
                        list.join(", ")
                    ));
                }
                Effect::None
            }
            Err(u) => {
                self.targets[i] = u.fallback.targets_g.clone();
                self.notices.push(format!(
                    "{step_id}: ratios cannot be restored: {}",
                    u.reason
                ));
                self.phase = Phase::Reoptimise {
                    step_id,
                    reason: u.reason.clone(),
                };
                let req = self.request(u.reason);
                self.proposal = ProposalState::Computing;
                Effect::Reoptimise(Box::new(req))
            }
        }
    }

    /// The screen's snapshot.
    pub fn view(&self) -> View {
        let done = self.is_done();
        let step = (!done).then(|| &self.plan.steps[self.step]);
        let input = step.map(|s| &s.inputs[self.input]);
        let band = self.band();
        let stable = self.live.map(|l| l.1).unwrap_or(false);
        let can_confirm = self.phase == Phase::Pour && band == Some(Band::Inside) && stable;
        let instruction = match (&self.phase, step, input) {
            (Phase::Done, _, _) => "plan complete".to_string(),
            (Phase::Tare, Some(s), Some(x)) => {
                if self.input == 0 {
                    format!("place an empty container for {} on the pan and tare", s.label)
                } else {
                    format!("place {} on the pan and tare before adding {}", s.label, self.plan.source_name(x))
                }
            }
            (Phase::Pour, Some(_), Some(x)) => format!(
                "add {} to {:.3} g (+- {:.3} g)",
                self.plan.source_name(x),
                self.targets[self.step][self.input],
                self.tolerance_g
            ),
            (Phase::Paused { message, .. }, _, _) => format!("paused: {message}; the step resumes when the balance reads again"),
            (Phase::Recording, _, _) => "recording the weighing".to_string(),
            (Phase::Reoptimise { reason, .. }, _, _) => format!(
                "the recipe's ratios cannot be restored ({reason}): re-optimise the recipe with the poured amounts fixed, or accept the deviation"
            ),
            _ => String::new(),
        };
        let additions = step
            .map(|s| {
                s.inputs
                    .iter()
                    .enumerate()
                    .map(|(j, x)| AdditionView {
                        name: self.plan.source_name(x),
                        target_g: self.targets[self.step][j],
                        planned_g: x.grams,
                        weighed_g: self.weighed[self.step][j],
                        current: j == self.input,
                    })
                    .collect()
            })
            .unwrap_or_default();
        View {
            phase: self.phase.clone(),
            additions,
            proposal: match self.phase {
                Phase::Reoptimise { .. } => self.proposal.clone(),
                _ => ProposalState::None,
            },
            done_steps: self.done_steps(),
            total_steps: self.plan.steps.len(),
            step_index: step.map(|_| self.step),
            step_id: step.map(|s| s.id.clone()),
            container_label: step.map(|s| s.label.clone()),
            addition_index: step.map(|_| self.input),
            additions_in_step: step.map(|s| s.inputs.len()),
            source_name: input.map(|x| self.plan.source_name(x)),
            target_g: self.target_g(),
            tolerance_g: self.tolerance_g,
            live_g: self.live.map(|l| l.0),
            live_stable: stable,
            band,
            can_confirm,
            instruction,
            last_confirmed: self.last_confirmed.clone(),
            notices: self.notices.iter().rev().take(8).rev().cloned().collect(),
        }
    }
}
