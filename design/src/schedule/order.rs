//! The order a backend may print a schedule's steps in: the math library's calls first,
//! then each other step just before the first step that reads it, for compilers that
//! allocate registers in statement order.
//!
//! gcc keeps a value in a register (or spills it) from its statement to its last use and
//! does not move statements to shorten that before it allocates registers on x86-64; LLVM
//! does. The schedule binds nodes in id order, which leaves a value computed early and read
//! late live across most of the body. And a call into the math library clobbers every
//! floating-point register, so whatever is live across it is spilled: the calls go first,
//! where little else is live yet. Printed in this order, sixth_order's barrier law's C
//! took 259 ns a call where it took 271, and the f32 commands on the Cortex-M4F 5 to 11%
//! fewer instructions (docs/c.md measures both).

use super::{Code, Schedule, Step, StepValue};
use crate::dag::{Func, Id};
use std::collections::HashMap;

impl Schedule {
    /// The steps' indices in first-use order. First, as the schedule has them, the loads
    /// and parameters (what the function reads, at its top), the steps that call the math
    /// library and the steps those read. Then every other step as late as it can be, just
    /// before the first step printed after it that reads it, the outputs (which nothing
    /// reads) in the schedule's order. Every step still comes after every step it reads.
    ///
    /// The rest is built from its last step to its first: each step goes just before its
    /// earliest reader among those placed, or, read by none, before everything placed.
    pub fn first_use_order(&self) -> Vec<usize> {
        let steps = self.steps();
        let reads = reads(steps);
        let at_top = at_top(steps, &reads);
        let mut readers = vec![Vec::new(); steps.len()];
        for (reader, read) in reads.iter().enumerate() {
            for &r in read {
                readers[r].push(reader);
            }
        }
        let mut list = OrderedList::new(steps.len());
        let mut head = Vec::new();
        for index in (0..steps.len()).rev() {
            if at_top[index] {
                head.push(index);
                continue;
            }
            match list.earliest(&readers[index]) {
                Some(reader) => list.insert_before(index, reader),
                None => list.push_front(index),
            }
        }
        head.reverse();
        head.extend(list.in_order());
        debug_assert_eq!(head.len(), steps.len(), "every step is printed once");
        head
    }
}

/// The code a step computes, if it computes any (a load or a parameter does not).
fn code_of(step: &Step) -> Option<&Code> {
    match &step.value {
        StepValue::Node { code, .. } | StepValue::Alias(code) => Some(code),
        StepValue::Load(_) | StepValue::Parameter(_) => None,
    }
}

/// The indices of the steps each step reads: a node step's by the bound nodes it records,
/// an alias's by the local it names (leaves' loads are at the top anyway and need no
/// reader).
fn reads(steps: &[Step]) -> Vec<Vec<usize>> {
    let index_of_node: HashMap<Id, usize> = (steps.iter().enumerate())
        .filter_map(|(i, step)| match &step.value {
            StepValue::Node { id, .. } => Some((*id, i)),
            _ => None,
        })
        .collect();
    let index_of_local = |name: &str| steps.iter().position(|step| step.local == name);
    (steps.iter().enumerate())
        .map(|(reader, step)| {
            let read: Vec<usize> = match &step.value {
                StepValue::Node { reads, .. } => (reads.iter())
                    .filter_map(|id| index_of_node.get(id).copied())
                    .collect(),
                // An alias is one local (or a constant), and there are a few per body.
                StepValue::Alias(code) => {
                    let mut read = Vec::new();
                    for_each_local(code, &mut |name| read.extend(index_of_local(name)));
                    read
                }
                StepValue::Load(_) | StepValue::Parameter(_) => Vec::new(),
            };
            debug_assert!(
                read.iter().all(|&r| r < reader),
                "a step reads only earlier steps"
            );
            read
        })
        .collect()
}

/// Which steps stay at the top, in the schedule's order: loads, parameters, the steps that
/// call the math library, and every step one of those reads.
fn at_top(steps: &[Step], reads: &[Vec<usize>]) -> Vec<bool> {
    let mut at_top: Vec<bool> = (steps.iter())
        .map(|step| code_of(step).is_none_or(calls_library))
        .collect();
    // Readers come after what they read, so one pass from the end reaches every operand.
    for index in (0..steps.len()).rev() {
        if at_top[index] {
            for &r in &reads[index] {
                at_top[r] = true;
            }
        }
    }
    at_top
}

/// Whether a code tree calls a function of the math library: every smooth function but
/// `sqrt`, which is an instruction, and a real power.
fn calls_library(code: &Code) -> bool {
    match code {
        Code::Local(_) | Code::Literal(_) => false,
        Code::Func(Func::Sqrt, a) | Code::Neg(a) | Code::Powi(a, _) => calls_library(a),
        Code::Func(..) | Code::Powf(..) => true,
        Code::Add(a, b) | Code::Sub(a, b) | Code::Mul(a, b) | Code::Div(a, b) => {
            calls_library(a) || calls_library(b)
        }
        Code::Select(c, a, b) => calls_library(c) || calls_library(a) || calls_library(b),
    }
}

/// Calls `visit` with every local a code tree reads. The trees are shallow
/// (`schedule::MAX_INLINE_DEPTH`), so the recursion is too.
fn for_each_local<'c>(code: &'c Code, visit: &mut impl FnMut(&'c str)) {
    match code {
        Code::Local(name) => visit(name),
        Code::Literal(_) => {}
        Code::Add(a, b) | Code::Sub(a, b) | Code::Mul(a, b) | Code::Div(a, b) => {
            for_each_local(a, visit);
            for_each_local(b, visit);
        }
        Code::Neg(a) | Code::Func(_, a) | Code::Powi(a, _) | Code::Powf(a, _) => {
            for_each_local(a, visit);
        }
        Code::Select(c, a, b) => {
            for_each_local(c, visit);
            for_each_local(a, visit);
            for_each_local(b, visit);
        }
    }
}

/// A list of step indices that takes an insertion before any element, or at the front, and
/// says which of two elements comes first, each in constant time (amortised): every element
/// has a label, and labels grow along the list.
///
/// Invariant: from `HEAD` along `next` to `TAIL`, labels strictly increase.
struct OrderedList {
    next: Vec<usize>,
    prev: Vec<usize>,
    label: Vec<u64>,
    /// Whether each index is in the list.
    placed: Vec<bool>,
    len: usize,
}

/// The sentinels' slots, after the elements' `0..n`.
const HEAD: usize = 0;
const TAIL: usize = 1;

impl OrderedList {
    /// An empty list for the indices `0..n`.
    fn new(n: usize) -> OrderedList {
        let slots = n + 2;
        let mut list = OrderedList {
            next: vec![TAIL; slots],
            prev: vec![HEAD; slots],
            label: vec![0; slots],
            placed: vec![false; slots],
            len: 0,
        };
        list.label[TAIL] = u64::MAX;
        list
    }

    /// The element of `candidates` nearest the front, if any is in the list.
    fn earliest(&self, candidates: &[usize]) -> Option<usize> {
        (candidates.iter().copied())
            .filter(|&c| self.placed[c + 2])
            .min_by_key(|&c| self.label[c + 2])
    }

    fn push_front(&mut self, index: usize) {
        let first = self.next[HEAD];
        self.link_before(index + 2, first);
    }

    fn insert_before(&mut self, index: usize, placed: usize) {
        self.link_before(index + 2, placed + 2);
    }

    /// Links `slot` in just before `at`, relabelling the whole list when no label is left
    /// between `at` and the slot before it.
    fn link_before(&mut self, slot: usize, at: usize) {
        debug_assert!(!self.placed[slot], "each step is placed once");
        if self.label[at] - self.label[self.prev[at]] < 2 {
            self.relabel();
        }
        let before = self.prev[at];
        self.label[slot] = self.label[before] + (self.label[at] - self.label[before]) / 2;
        (self.prev[slot], self.next[slot]) = (before, at);
        self.next[before] = slot;
        self.prev[at] = slot;
        self.placed[slot] = true;
        self.len += 1;
    }

    /// Spaces the labels evenly, leaving room for the element about to be linked.
    fn relabel(&mut self) {
        let spacing = u64::MAX / (self.len as u64 + 2);
        let mut slot = self.next[HEAD];
        let mut label = spacing;
        while slot != TAIL {
            self.label[slot] = label;
            label += spacing;
            slot = self.next[slot];
        }
    }

    /// The indices from the front.
    fn in_order(&self) -> Vec<usize> {
        let mut order = Vec::with_capacity(self.len);
        let mut slot = self.next[HEAD];
        while slot != TAIL {
            order.push(slot - 2);
            slot = self.next[slot];
        }
        order
    }
}

#[cfg(test)]
mod tests {
    use super::{OrderedList, code_of, for_each_local};
    use crate::schedule::{Function, StepValue};
    use crate::signal::LawKind;

    /// On the committed specs' laws, whole and command only: the order is a permutation of
    /// the steps, the loads and parameters first in the schedule's order, and every step
    /// after every step it reads.
    #[test]
    fn the_first_use_order_keeps_every_step_after_what_it_reads() {
        for stem in ["paper", "sixth_order", "third_order_adaptive"] {
            let path = format!("{}/../specs/{stem}.toml", env!("CARGO_MANIFEST_DIR"));
            let text = std::fs::read_to_string(&path).expect("the spec is committed");
            let design = crate::design_from_toml(&text, &path).expect("the spec designs");
            for law in LawKind::ALL {
                for function in [Function::Law(law), Function::Command(law)] {
                    let body = function.schedule(&design).body;
                    let order = body.first_use_order();
                    let steps = body.steps();
                    let mut position = vec![usize::MAX; steps.len()];
                    for (at, &index) in order.iter().enumerate() {
                        assert_eq!(position[index], usize::MAX, "{stem}: step {index} twice");
                        position[index] = at;
                    }
                    assert!(
                        position.iter().all(|&p| p != usize::MAX),
                        "{stem}: a step left out"
                    );
                    let leaves: Vec<usize> = (0..steps.len())
                        .filter(|&i| {
                            matches!(steps[i].value, StepValue::Load(_) | StepValue::Parameter(_))
                        })
                        .collect();
                    assert_eq!(order[..leaves.len()], leaves[..], "{stem}: the loads lead");
                    // What each step reads, by the locals its code names (the order reads
                    // the graph's ids).
                    for (reader, step) in steps.iter().enumerate() {
                        let mut read = Vec::new();
                        if let Some(code) = code_of(step) {
                            for_each_local(code, &mut |name| {
                                read.extend(steps.iter().position(|s| s.local == name));
                            });
                        }
                        for r in read {
                            assert!(
                                position[r] < position[reader],
                                "{stem} {function:?}: {} before {}",
                                steps[reader].local,
                                steps[r].local
                            );
                        }
                    }
                }
            }
        }
    }

    /// The list against a plain vector, inserting where the first-use order does: before
    /// the earliest of some placed elements, or at the front.
    #[test]
    fn the_ordered_list_keeps_a_vectors_order() {
        let n = 3000;
        let mut list = OrderedList::new(n);
        let mut plain: Vec<usize> = Vec::new();
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for index in (0..n).rev() {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let candidates: Vec<usize> = (0..(state >> 61) as usize)
                .map(|k| index + 1 + ((state >> (8 * k)) as usize % 40))
                .filter(|&c| c < n)
                .collect();
            let position = plain.iter().position(|p| candidates.contains(p));
            assert_eq!(
                list.earliest(&candidates),
                position.map(|p| plain[p]),
                "the earliest of {candidates:?}"
            );
            match position {
                Some(p) => {
                    list.insert_before(index, plain[p]);
                    plain.insert(p, index);
                }
                None => {
                    list.push_front(index);
                    plain.insert(0, index);
                }
            }
        }
        assert_eq!(list.in_order(), plain);
    }
}
