//! Scheduling: the straight-line code of every unit is reordered by dataflow level, and within a
//! level by opcode, so the runtime executes long runs of one instruction kind. The interpreter's
//! dispatch then predicts well, which is most of what separates it from a hand-written loop.
//!
//! Reordering is sound because a cycle is a circuit: an instruction only has to follow the
//! instructions that write its operands, and the writes whose order matters (several `SET`s of
//! one variable, several drives of one module into one prioritized channel) keep their order.
//! Maximum and minimum drives commute, so they need no order among themselves.

use crate::ir::{Instr, Lowered, Slot};
use std::collections::HashMap;

/// An opcode's rank, to group a level's instructions by kind.
pub(crate) fn opcode(i: &Instr) -> u8 {
    use Instr::*;
    match i {
        Copy { .. } => 0,
        Neg { .. } => 1,
        Not { .. } => 2,
        Abs { .. } => 3,
        Signum { .. } => 4,
        Floor { .. } => 5,
        Ceiling { .. } => 6,
        Round { .. } => 7,
        Truncate { .. } => 8,
        Sqrt { .. } => 9,
        Exp { .. } => 10,
        Log { .. } => 11,
        Sin { .. } => 12,
        Cos { .. } => 13,
        Tan { .. } => 14,
        Asin { .. } => 15,
        Acos { .. } => 16,
        Atan { .. } => 17,
        Add { .. } => 18,
        Sub { .. } => 19,
        Mul { .. } => 20,
        Div { .. } => 21,
        Mod { .. } => 22,
        Min { .. } => 23,
        Max { .. } => 24,
        Expt { .. } => 25,
        Atan2 { .. } => 26,
        Lt { .. } => 27,
        Gt { .. } => 28,
        Le { .. } => 29,
        Ge { .. } => 30,
        Eq { .. } => 31,
        Ne { .. } => 32,
        And { .. } => 33,
        Or { .. } => 34,
        Xor { .. } => 35,
        Affine { .. } => 36,
        Select { .. } => 37,
        ClampIndex { .. } => 38,
        Index { .. } => 39,
        DriveMax { .. } => 40,
        DriveMin { .. } => 41,
        DriveSlot { .. } => 42,
        Set { .. } => 43,
    }
}

/// The slots an instruction reads, and the slots it writes whose write order matters.
fn reads_and_ordered_writes(i: &Instr, affine: &[(Slot, f64)]) -> (Vec<Slot>, Vec<Slot>) {
    match *i {
        Instr::Affine { dst, start, len } => {
            let terms = &affine[start as usize..(start + len) as usize];
            (terms.iter().map(|t| t.0).collect(), vec![dst])
        }
        // The bundle's elements are channel outputs, written by no instruction.
        Instr::Index { dst, idx, .. } => (vec![idx], vec![dst]),
        // Commutative accumulations: their accumulator orders nothing.
        Instr::DriveMax { v, g, .. } | Instr::DriveMin { v, g, .. } => (vec![v, g], vec![]),
        Instr::DriveSlot { acc, v, g } => (vec![v, g], vec![acc, acc + 1]),
        Instr::Set { dst, v, g } => (vec![v, g], vec![dst]),
        _ => {
            let slots = i.slots();
            (slots[1..].to_vec(), vec![slots[0]])
        }
    }
}

/// Every unit's instructions (probes left out), stably sorted by (level, opcode): an
/// instruction's level is one more than the level of the last writer of anything it reads or
/// of a slot whose write order it must keep.
pub fn schedule(l: &Lowered) -> Vec<Instr> {
    let mut level_of_writer: HashMap<Slot, u32> = HashMap::new();
    let mut keyed: Vec<(u32, u8, usize, Instr)> = Vec::new();
    for unit in &l.units {
        for instr in &l.code[unit.code.clone()] {
            let (reads, writes) = reads_and_ordered_writes(instr, &l.affine);
            let level = reads
                .iter()
                .chain(&writes)
                .filter_map(|s| level_of_writer.get(s))
                .map(|lv| lv + 1)
                .max()
                .unwrap_or(0);
            for w in writes {
                level_of_writer.insert(w, level);
            }
            keyed.push((level, opcode(instr), keyed.len(), *instr));
        }
    }
    keyed.sort_by_key(|&(level, op, position, _)| (level, op, position));
    keyed.into_iter().map(|k| k.3).collect()
}

/// The runs of one opcode in scheduled code, as ranges: the runtime dispatches once a run and
/// then loops over its instructions, as a hand-written loop over one node kind does.
pub fn runs(code: &[Instr]) -> Vec<std::ops::Range<usize>> {
    let mut out: Vec<std::ops::Range<usize>> = Vec::new();
    for (k, instr) in code.iter().enumerate() {
        match out.last_mut() {
            Some(run) if opcode(&code[run.start]) == opcode(instr) => run.end = k + 1,
            _ => out.push(k..k + 1),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_cover_the_code_in_order_one_opcode_each() {
        let code = [
            Instr::Add { dst: 3, a: 0, b: 1 },
            Instr::Add { dst: 4, a: 1, b: 2 },
            Instr::Mul { dst: 5, a: 3, b: 4 },
            Instr::Add { dst: 6, a: 5, b: 5 },
        ];
        assert_eq!(runs(&code), vec![0..2, 2..3, 3..4]);
        assert!(runs(&[]).is_empty());
    }
}
