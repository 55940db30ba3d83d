//! One pigment's dilution ladder for the whole batch: levels c_k = c_master / factor^k, each made
//! from the level above plus base, and which container serves each consumer. Evaluation runs
//! bottom-up (paper section 9: "a simple script using a bottom-up approach"): the deepest level's
//! draws decide how much of it to make, which becomes a draw on the level above, and so on up to
//! the master batch. Draws at one level are packed first into matching shelf containers, then into
//! as few new containers as the largest container allows (first fit, largest draw first), so an
//! intermediate needed by several parts is made once.

use crate::Rules;

/// How one final mix gets this pigment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Choice {
    /// Draw `share_at(level)` grams straight from ladder level `level` (0 = master batch).
    Level(u32),
    /// Draw `share_g` from an exact-ratio dilution made for this mix of `draw_g` from ladder level
    /// `level` plus `total_g - draw_g` of base.
    Exact {
        level: u32,
        draw_g: f64,
        total_g: f64,
        share_g: f64,
    },
}

impl Choice {
    pub(crate) fn level(&self) -> u32 {
        match *self {
            Choice::Level(k) | Choice::Exact { level: k, .. } => k,
        }
    }
}

/// A final mix that needs `pigment_g` of the pigment.
#[derive(Debug, Clone)]
pub(crate) struct Consumer {
    pub mix: usize,
    pub pigment_g: f64,
    /// Shallowest level whose share is at least the minimum addition.
    pub k_min: u32,
}

/// A usable shelf container at ladder level `level`.
#[derive(Debug, Clone)]
pub(crate) struct Slot {
    pub stock: usize,
    pub level: u32,
    /// Largest total draw, g (its mass less the loss allowance).
    pub usable_g: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Place {
    Master,
    Box(usize),
}

/// A container at one ladder level: new (made by this plan) or a shelf slot.
#[derive(Debug, Clone)]
pub(crate) struct LevelBox {
    pub level: u32,
    pub slot: Option<usize>,
    /// Sum of the draws it serves, g.
    pub load_g: f64,
    /// Mass made, g (new containers only).
    pub total_g: f64,
    /// Where a new container's parent dilution comes from.
    pub parent: Option<Place>,
}

/// The evaluated ladder: containers, where each consumer draws, and the cost.
#[derive(Debug, Clone)]
pub(crate) struct Built {
    pub boxes: Vec<LevelBox>,
    pub consumer_place: Vec<Place>,
    pub weighings: usize,
    pub waste_g: f64,
}

pub(crate) struct Ladder<'r> {
    pub rules: &'r Rules,
    pub consumers: Vec<Consumer>,
    pub slots: Vec<Slot>,
}

#[derive(Clone, Copy)]
enum Item {
    Consumer(usize),
    Child(usize),
}

impl<'r> Ladder<'r> {
    pub(crate) fn concentration(rules: &Rules, level: u32) -> f64 {
        rules.master_fraction / rules.dilution_factor.powi(level as i32)
    }

    pub(crate) fn share_g(rules: &Rules, pigment_g: f64, level: u32) -> f64 {
        pigment_g / Self::concentration(rules, level)
    }

    /// Shallowest level whose share weighs at least the minimum addition.
    pub(crate) fn k_min(rules: &Rules, pigment_g: f64) -> u32 {
        let enough =
            |k: u32| Self::share_g(rules, pigment_g, k) >= rules.min_addition_g * (1.0 - 1e-12);
        let guess = (rules.min_addition_g * rules.master_fraction / pigment_g).ln()
            / rules.dilution_factor.ln();
        let mut k = guess.ceil().clamp(0.0, 200.0) as u32;
        while !enough(k) {
            k += 1;
        }
        while k > 0 && enough(k - 1) {
            k -= 1;
        }
        k
    }

    /// Draw of consumer `i` on its source level under `choice`, g.
    pub(crate) fn draw_g(&self, i: usize, choice: &Choice) -> f64 {
        match *choice {
            Choice::Level(k) => Self::share_g(self.rules, self.consumers[i].pigment_g, k),
            Choice::Exact { draw_g, .. } => draw_g,
        }
    }

    /// Build the ladder bottom-up for these choices. Err when a draw exceeds what one container
    /// can serve.
    pub(crate) fn evaluate(&self, choices: &[Choice]) -> Result<Built, String> {
        let rules = self.rules;
        let new_capacity = rules.servable_g(rules.max_container_g);
        let kmax = choices.iter().map(Choice::level).max().unwrap_or(0);
        let mut boxes: Vec<LevelBox> = Vec::new();
        let mut consumer_place = vec![Place::Master; choices.len()];
        let mut weighings = 0usize;
        let mut waste_g = 0.0;
        for c in choices {
            if let Choice::Exact {
                total_g, share_g, ..
            } = *c
            {
                weighings += 2;
                waste_g += total_g - share_g;
            }
        }
        // Children of level k+1 waiting for a parent at level k.
        let mut pending: Vec<usize> = Vec::new();
        let mut items: Vec<(Item, f64)> = Vec::new();
        for k in (1..=kmax).rev() {
            items.clear();
            for (i, c) in choices.iter().enumerate() {
                if c.level() == k {
                    items.push((Item::Consumer(i), self.draw_g(i, c)));
                }
            }
            for &b in &pending {
                items.push((Item::Child(b), boxes[b].total_g / rules.dilution_factor));
            }
            pending.clear();
            if items.is_empty() {
                continue;
            }
            items.sort_by(|a, b| b.1.total_cmp(&a.1));
            let first_box = boxes.len();
            for (s, slot) in self.slots.iter().enumerate() {
                if slot.level == k {
                    boxes.push(LevelBox {
                        level: k,
                        slot: Some(s),
                        load_g: 0.0,
                        total_g: 0.0,
                        parent: None,
                    });
                }
            }
            for &(item, g) in &items {
                let capacity = |b: &LevelBox| match b.slot {
                    Some(s) => self.slots[s].usable_g,
                    None => new_capacity,
                };
                let found = (first_box..boxes.len())
                    .find(|&b| boxes[b].load_g + g <= capacity(&boxes[b]) * (1.0 + 1e-12));
                let b = match found {
                    Some(b) => b,
                    None => {
                        if g > new_capacity {
                            return Err(format!(
                                "a draw of {g:.2} g from one dilution exceeds what a {} g container can serve; raise max_container_g",
                                rules.max_container_g
                            ));
                        }
                        boxes.push(LevelBox {
                            level: k,
                            slot: None,
                            load_g: 0.0,
                            total_g: 0.0,
                            parent: None,
                        });
                        boxes.len() - 1
                    }
                };
                boxes[b].load_g += g;
                match item {
                    Item::Consumer(i) => consumer_place[i] = Place::Box(b),
                    Item::Child(c) => boxes[c].parent = Some(Place::Box(b)),
                }
            }
            for (b, bx) in boxes.iter_mut().enumerate().skip(first_box) {
                if bx.slot.is_none() {
                    bx.total_g = rules
                        .with_allowance_g(bx.load_g)
                        .max(rules.min_step_total_g());
                    weighings += 2;
                    waste_g += bx.total_g - bx.load_g;
                    pending.push(b);
                }
            }
        }
        for &b in &pending {
            boxes[b].parent = Some(Place::Master);
        }
        // Level-0 consumers draw from the master batch, already Place::Master.
        Ok(Built {
            boxes,
            consumer_place,
            weighings,
            waste_g,
        })
    }
}
