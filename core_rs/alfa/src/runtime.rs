//! The runtime: one instance of a lowered program, stepped one cycle at a time or in batches.

use crate::ast::Type;
use crate::ir::{Instr, Lowered, Slot, Update};
use std::collections::HashMap;
use std::fmt;
use std::sync::Arc;

/// A value read from a channel or state variable.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A BIT.
    Bit(bool),
    /// A DIGITAL.
    Digital(i64),
    /// An ANALOG.
    Analog(f64),
    /// A bundle: its elements in row-major order, its dimensions, and its element type.
    Bundle(Vec<f64>, Vec<usize>, Type),
}

/// What can go wrong when the outside world talks to a runtime.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum RuntimeError {
    /// No channel, interface, state variable or module has this name.
    UnknownName {
        /// What was asked for.
        name: String,
        /// What kind of thing was expected.
        expected: &'static str,
        /// Close names that do exist.
        suggestions: Vec<String>,
    },
    /// The channel exists but is not of the kind the call needs.
    WrongKind {
        /// The channel.
        name: String,
        /// Its kind.
        kind: &'static str,
        /// What the call needs.
        expected: &'static str,
    },
    /// A value that does not fit the channel's type.
    BadValue {
        /// The channel.
        name: String,
        /// What was wrong.
        message: String,
    },
}

impl fmt::Display for RuntimeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RuntimeError::UnknownName {
                name,
                expected,
                suggestions,
            } => {
                write!(f, "no {expected} named `{name}`")?;
                if !suggestions.is_empty() {
                    write!(
                        f,
                        "; did you mean {}?",
                        suggestions
                            .iter()
                            .map(|s| format!("`{s}`"))
                            .collect::<Vec<_>>()
                            .join(" or ")
                    )?;
                }
                Ok(())
            }
            RuntimeError::WrongKind {
                name,
                kind,
                expected,
            } => {
                write!(f, "`{name}` is a {kind} channel, not {expected}")
            }
            RuntimeError::BadValue { name, message } => {
                write!(f, "bad value for `{name}`: {message}")
            }
        }
    }
}

impl std::error::Error for RuntimeError {}

/// Name lookups shared by every instance of one program.
#[derive(Debug)]
pub struct Symbols {
    channels: HashMap<String, usize>,
    interfaces: HashMap<String, usize>,
    state: HashMap<String, usize>,
    modules: HashMap<String, usize>,
}

impl Symbols {
    /// Builds the tables for a lowered program.
    pub fn new(l: &Lowered) -> Symbols {
        let mut interfaces = HashMap::new();
        for (i, c) in l.channels.iter().enumerate() {
            if let Some(s) = &c.interface {
                interfaces.insert(s.clone(), i);
            }
            if let Some(s) = &c.actuator {
                interfaces.entry(s.clone()).or_insert(i);
            }
        }
        Symbols {
            channels: l
                .channels
                .iter()
                .enumerate()
                .map(|(i, c)| (c.name.clone(), i))
                .collect(),
            interfaces,
            state: l
                .state_vars
                .iter()
                .enumerate()
                .map(|(i, s)| (s.name.clone(), i))
                .collect(),
            modules: l
                .modules
                .iter()
                .enumerate()
                .map(|(i, m)| (m.0.clone(), i))
                .collect(),
        }
    }
}

fn suggestions<'a>(name: &str, names: impl Iterator<Item = &'a String>) -> Vec<String> {
    crate::names::closest(name, names.map(String::as_str))
}

/// Turns an outside value into the slot representation of `ty`'s scalars.
fn normalise(name: &str, ty: &Type, v: f64) -> Result<f64, RuntimeError> {
    let scalar = match ty {
        Type::Bundle { elem, .. } => elem.as_ref(),
        t => t,
    };
    match scalar {
        Type::Bit => Ok(if v != 0.0 { 1.0 } else { 0.0 }),
        Type::Digital if v.is_finite() && v.fract() == 0.0 => Ok(v),
        Type::Digital => Err(RuntimeError::BadValue {
            name: name.to_string(),
            message: format!("it is digital, so it takes integers, not {v}"),
        }),
        _ => Ok(v),
    }
}

/// One running instance of a program.
#[derive(Clone, Debug)]
pub struct Runtime {
    program: Arc<Lowered>,
    symbols: Arc<Symbols>,
    mem: Vec<f64>,
    cycles: u64,
    scratch: Vec<f64>,
    /// The scheduled code's runs of one opcode ([`crate::schedule::runs`]).
    runs: Vec<std::ops::Range<usize>>,
}

impl Runtime {
    /// A fresh instance: every channel at its default, every state variable at its initial value.
    pub fn new(program: Arc<Lowered>, symbols: Arc<Symbols>) -> Runtime {
        assert!(
            program.validate(),
            "a lowered program's slots lie inside its memory"
        );
        Runtime {
            mem: program.memory.clone(),
            runs: crate::schedule::runs(&program.scheduled),
            program,
            symbols,
            cycles: 0,
            scratch: Vec::new(),
        }
    }

    /// The program this instance runs.
    pub fn program(&self) -> &Lowered {
        &self.program
    }

    /// Cycles run so far.
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    fn channel(&self, name: &str) -> Result<usize, RuntimeError> {
        let lower = name.to_lowercase();
        self.symbols
            .channels
            .get(&lower)
            .or_else(|| self.symbols.interfaces.get(name))
            .copied()
            .ok_or_else(|| RuntimeError::UnknownName {
                name: name.to_string(),
                expected: "channel or interface",
                suggestions: suggestions(&lower, self.symbols.channels.keys()),
            })
    }

    /// Finds a sensor channel by its name or interface string.
    pub fn sensor_index(&self, name: &str) -> Result<usize, RuntimeError> {
        let i = self.channel(name)?;
        let c = &self.program.channels[i];
        if c.kind != "sensor" {
            return Err(RuntimeError::WrongKind {
                name: c.name.clone(),
                kind: c.kind,
                expected: "a sensor (use set_parameter for parameter channels)",
            });
        }
        Ok(i)
    }

    /// Supplies a sensor's value (every element of a bundle, row-major), latched by the next cycle.
    pub fn set_sensor(&mut self, name: &str, values: &[f64]) -> Result<(), RuntimeError> {
        let i = self.sensor_index(name)?;
        self.write_channel(i, values)
    }

    /// Sets a parameter channel, which holds the value until it is set again.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), RuntimeError> {
        let i = self.channel(name)?;
        let c = &self.program.channels[i];
        if c.kind != "parameter" {
            return Err(RuntimeError::WrongKind {
                name: c.name.clone(),
                kind: c.kind,
                expected: "a parameter (declare it with `:parameter default`)",
            });
        }
        self.write_channel(i, &[value])
    }

    /// The index of the channel bound to an interface string (sensor or actuator), if any.
    pub fn interface_index(&self, interface: &str) -> Option<usize> {
        self.symbols.interfaces.get(interface).copied()
    }

    /// Writes a sensor channel by index, normalising the values to its type; for simulators
    /// that bind channels once and write them every cycle.
    pub fn write_sensor(&mut self, i: usize, values: &[f64]) -> Result<(), RuntimeError> {
        self.write_channel(i, values)
    }

    /// A channel's current output (its first element for a bundle), by index.
    pub fn output(&self, i: usize) -> f64 {
        self.mem[self.program.channels[i].out as usize]
    }

    fn write_channel(&mut self, i: usize, values: &[f64]) -> Result<(), RuntimeError> {
        let c = &self.program.channels[i];
        let n = c.ty.slots();
        if values.len() != n {
            return Err(RuntimeError::BadValue {
                name: c.name.clone(),
                message: format!(
                    "it is a {} and takes {n} value(s), found {}",
                    c.ty,
                    values.len()
                ),
            });
        }
        let out = c.out as usize;
        for (k, &v) in values.iter().enumerate() {
            let v = normalise(&c.name, &c.ty, v)?;
            self.mem[out + k] = v;
        }
        Ok(())
    }

    fn module(&self, name: &str) -> Result<usize, RuntimeError> {
        self.symbols
            .modules
            .get(&name.to_lowercase())
            .copied()
            .ok_or_else(|| RuntimeError::UnknownName {
                name: name.to_string(),
                expected: "module",
                suggestions: suggestions(&name.to_lowercase(), self.symbols.modules.keys()),
            })
    }

    /// Connects a module from the next cycle on.
    pub fn enable(&mut self, module: &str) -> Result<(), RuntimeError> {
        let m = self.module(module)?;
        self.mem[self.program.modules[m].1 as usize] = 1.0;
        Ok(())
    }

    /// Disconnects a module from the next cycle on; its state holds.
    pub fn disable(&mut self, module: &str) -> Result<(), RuntimeError> {
        let m = self.module(module)?;
        self.mem[self.program.modules[m].1 as usize] = 0.0;
        Ok(())
    }

    /// Whether a module is connected.
    pub fn is_enabled(&self, module: &str) -> Result<bool, RuntimeError> {
        let m = self.module(module)?;
        Ok(self.mem[self.program.modules[m].1 as usize] != 0.0)
    }

    fn value(ty: &Type, mem: &[f64], slot: usize) -> Value {
        match ty {
            Type::Bit => Value::Bit(mem[slot] != 0.0),
            Type::Digital => Value::Digital(mem[slot] as i64),
            Type::Analog => Value::Analog(mem[slot]),
            Type::Bundle { dims, elem } => Value::Bundle(
                mem[slot..slot + ty.slots()].to_vec(),
                dims.clone(),
                (**elem).clone(),
            ),
        }
    }

    /// Reads a channel (by name or interface) or a state variable (`module.variable`).
    pub fn read(&self, name: &str) -> Result<Value, RuntimeError> {
        if let Ok(i) = self.channel(name) {
            let c = &self.program.channels[i];
            return Ok(Self::value(&c.ty, &self.mem, c.out as usize));
        }
        let lower = name.to_lowercase();
        if let Some(&s) = self.symbols.state.get(&lower) {
            let v = &self.program.state_vars[s];
            return Ok(Self::value(&v.ty, &self.mem, v.slot as usize));
        }
        if let Some(probe) = self.program.probes.iter().find(|p| p.name == lower) {
            // Evaluate the type's value expression on a scratch copy: reading changes nothing.
            let mut scratch = self.mem.clone();
            execute(
                &self.program.code[probe.code.clone()],
                &mut scratch,
                &self.program.affine,
            );
            return Ok(Self::value(&probe.ty, &scratch, probe.slot as usize));
        }
        let prefix = format!("{lower}.");
        let parts: Vec<String> = self
            .symbols
            .state
            .keys()
            .filter(|k| k.starts_with(&prefix))
            .cloned()
            .collect();
        let mut sugg = if parts.is_empty() {
            let mut names: Vec<&String> = self.symbols.channels.keys().collect();
            names.extend(self.symbols.state.keys());
            suggestions(&lower, names.into_iter())
        } else {
            parts
        };
        sugg.sort();
        sugg.truncate(4);
        Err(RuntimeError::UnknownName {
            name: name.to_string(),
            expected: "channel, interface or state variable (module.variable)",
            suggestions: sugg,
        })
    }

    /// Runs one cycle at clock time `now` (seconds).
    pub fn step(&mut self, now: f64) {
        let p = &*self.program;
        let mem = &mut self.mem[..];
        mem[p.clock as usize] = now;
        mem[p.acc.clone()].copy_from_slice(&p.acc_init);
        mem.copy_within(p.state.clone(), p.next_state.start);
        for run in &self.runs {
            execute_run(&p.scheduled[run.clone()], mem, &p.affine);
        }
        for u in &p.updates {
            update(u, mem, &mut self.scratch);
        }
        mem.copy_within(p.next_state.clone(), p.state.start);
        self.cycles += 1;
    }

    /// Runs one cycle per entry of `times`. `inputs` pairs a sensor (its index, from
    /// [`Runtime::sensor_index`]) with its values, `times.len() * slots` of them, already
    /// normalised; after each cycle the outputs of `outputs`' channels are appended.
    pub fn run(
        &mut self,
        inputs: &[(usize, &[f64])],
        times: &[f64],
        outputs: &mut [(usize, Vec<f64>)],
    ) {
        let feeds: Vec<(usize, usize, &[f64])> = inputs
            .iter()
            .map(|&(i, data)| {
                let c = &self.program.channels[i];
                (c.out as usize, c.ty.slots(), data)
            })
            .collect();
        let sinks: Vec<(usize, usize)> = outputs
            .iter()
            .map(|(i, _)| {
                let c = &self.program.channels[*i];
                (c.out as usize, c.ty.slots())
            })
            .collect();
        for (k, &now) in times.iter().enumerate() {
            for &(out, n, data) in &feeds {
                self.mem[out..out + n].copy_from_slice(&data[k * n..(k + 1) * n]);
            }
            self.step(now);
            for ((out, n), (_, buf)) in sinks.iter().zip(outputs.iter_mut()) {
                buf.extend_from_slice(&self.mem[*out..*out + *n]);
            }
        }
    }

    /// Checks and normalises one sensor's batch of values.
    pub fn normalise_batch(&self, sensor: usize, values: &mut [f64]) -> Result<(), RuntimeError> {
        let c = &self.program.channels[sensor];
        for v in values.iter_mut() {
            *v = normalise(&c.name, &c.ty, *v)?;
        }
        Ok(())
    }
}

fn bit(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// `if c != 0.0 { a } else { b }` without a branch (a bit mask, so NaNs pass unchanged).
#[inline(always)]
fn pick(c: f64, a: f64, b: f64) -> f64 {
    let mask = u64::from(c != 0.0).wrapping_neg();
    f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

/// The larger of two values, commutative bit for bit: `+0.0` beats `-0.0` and a NaN loses, so a
/// maximum channel's output never depends on the order of its inputs.
#[inline(always)]
pub fn maximum(a: f64, b: f64) -> f64 {
    if a == b {
        f64::from_bits(a.to_bits() & b.to_bits())
    } else {
        a.max(b)
    }
}

/// The smaller of two values, commutative bit for bit: `-0.0` beats `+0.0` and a NaN loses.
#[inline(always)]
pub fn minimum(a: f64, b: f64) -> f64 {
    if a == b {
        f64::from_bits(a.to_bits() | b.to_bits())
    } else {
        a.min(b)
    }
}

/// Lisp's `mod`: the result has the sign of the divisor.
fn floor_mod(a: f64, b: f64) -> f64 {
    a - b * (a / b).floor()
}

fn signum(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Runs straight-line code over memory `m`.
///
/// # Panics
/// Never on a validated program ([`Lowered::validate`]); on any other a slot out of range panics
/// rather than reads stray memory.
#[inline(always)]
pub(crate) fn execute(code: &[Instr], m: &mut [f64], affine: &[(Slot, f64)]) {
    let n = m.len();
    macro_rules! r {
        ($s:expr) => {{
            let s = $s as usize;
            debug_assert!(s < n);
            // SAFETY: every slot of a validated program is below the memory size, and callers
            // pass either a runtime's memory (validated in `Runtime::new`) or the lowering's
            // own memory image, which every slot indexes by construction.
            unsafe { *m.get_unchecked(s) }
        }};
    }
    macro_rules! un {
        ($dst:expr, $v:expr) => {{
            let v = $v;
            let s = $dst as usize;
            debug_assert!(s < n);
            // SAFETY: as for `r!`.
            unsafe { *m.get_unchecked_mut(s) = v }
        }};
    }
    for ins in code {
        match *ins {
            Instr::Copy { dst, a } => un!(dst, r!(a)),
            Instr::Neg { dst, a } => un!(dst, -r!(a)),
            Instr::Not { dst, a } => un!(dst, bit(r!(a) == 0.0)),
            Instr::Abs { dst, a } => un!(dst, r!(a).abs()),
            Instr::Signum { dst, a } => un!(dst, signum(r!(a))),
            Instr::Floor { dst, a } => un!(dst, r!(a).floor()),
            Instr::Ceiling { dst, a } => un!(dst, r!(a).ceil()),
            Instr::Round { dst, a } => un!(dst, r!(a).round_ties_even()),
            Instr::Truncate { dst, a } => un!(dst, r!(a).trunc()),
            Instr::Sqrt { dst, a } => un!(dst, r!(a).sqrt()),
            Instr::Exp { dst, a } => un!(dst, r!(a).exp()),
            Instr::Log { dst, a } => un!(dst, r!(a).ln()),
            Instr::Sin { dst, a } => un!(dst, r!(a).sin()),
            Instr::Cos { dst, a } => un!(dst, r!(a).cos()),
            Instr::Tan { dst, a } => un!(dst, r!(a).tan()),
            Instr::Asin { dst, a } => un!(dst, r!(a).asin()),
            Instr::Acos { dst, a } => un!(dst, r!(a).acos()),
            Instr::Atan { dst, a } => un!(dst, r!(a).atan()),
            Instr::Add { dst, a, b } => un!(dst, r!(a) + r!(b)),
            Instr::Sub { dst, a, b } => un!(dst, r!(a) - r!(b)),
            Instr::Mul { dst, a, b } => un!(dst, r!(a) * r!(b)),
            Instr::Div { dst, a, b } => un!(dst, r!(a) / r!(b)),
            Instr::Mod { dst, a, b } => un!(dst, floor_mod(r!(a), r!(b))),
            Instr::Min { dst, a, b } => un!(dst, minimum(r!(a), r!(b))),
            Instr::Max { dst, a, b } => un!(dst, maximum(r!(a), r!(b))),
            Instr::Expt { dst, a, b } => un!(dst, r!(a).powf(r!(b))),
            Instr::Atan2 { dst, a, b } => un!(dst, r!(a).atan2(r!(b))),
            Instr::Lt { dst, a, b } => un!(dst, bit(r!(a) < r!(b))),
            Instr::Gt { dst, a, b } => un!(dst, bit(r!(a) > r!(b))),
            Instr::Le { dst, a, b } => un!(dst, bit(r!(a) <= r!(b))),
            Instr::Ge { dst, a, b } => un!(dst, bit(r!(a) >= r!(b))),
            Instr::Eq { dst, a, b } => un!(dst, bit(r!(a) == r!(b))),
            Instr::Ne { dst, a, b } => un!(dst, bit(r!(a) != r!(b))),
            Instr::And { dst, a, b } => un!(dst, bit(r!(a) != 0.0 && r!(b) != 0.0)),
            Instr::Or { dst, a, b } => un!(dst, bit(r!(a) != 0.0 || r!(b) != 0.0)),
            Instr::Xor { dst, a, b } => un!(dst, bit((r!(a) != 0.0) != (r!(b) != 0.0))),
            Instr::Affine { dst, start, len } => {
                let terms = &affine[start as usize..(start + len) as usize];
                let mut acc = terms[0].1 * r!(terms[0].0);
                for &(x, k) in &terms[1..] {
                    acc += k * r!(x);
                }
                un!(dst, acc)
            }
            Instr::Select { dst, c, a, b } => un!(dst, pick(r!(c), r!(a), r!(b))),
            Instr::ClampIndex { dst, a, hi } => {
                let v = r!(a);
                let v = if v.is_nan() {
                    0.0
                } else {
                    v.floor().clamp(0.0, hi as f64)
                };
                un!(dst, v)
            }
            Instr::Index { dst, base, idx } => {
                let at = base as usize + r!(idx) as usize;
                un!(dst, m.get(at).copied().unwrap_or(0.0))
            }
            // Guards select without branching: a guard follows the sensors, so a branch on it
            // would be mispredicted about as often as the sensors change.
            Instr::DriveMax { acc, v, g } => {
                let old = r!(acc);
                un!(acc, pick(r!(g), maximum(old, r!(v)), old))
            }
            Instr::DriveMin { acc, v, g } => {
                let old = r!(acc);
                un!(acc, pick(r!(g), minimum(old, r!(v)), old))
            }
            Instr::DriveSlot { acc, v, g } => {
                let on = r!(g);
                un!(acc, pick(on, r!(v), r!(acc)));
                un!(acc + 1, pick(on, 1.0, r!(acc + 1)))
            }
            Instr::Set { dst, v, g } => un!(dst, pick(r!(g), r!(v), r!(dst))),
        }
    }
}

/// Runs one run of scheduled code, every instruction of one opcode: one dispatch for the run,
/// then a loop the compiler specializes to that kind (the common kinds; the rest go through
/// [`execute`]). An instruction of another kind in the run would be skipped, which
/// [`crate::schedule::runs`] never builds.
#[inline(always)]
fn execute_run(run: &[Instr], m: &mut [f64], affine: &[(Slot, f64)]) {
    let n = m.len();
    macro_rules! r {
        ($s:expr) => {{
            let s = $s as usize;
            debug_assert!(s < n);
            // SAFETY: as in `execute`: every slot of a validated program is below the memory
            // size, and a runtime's program is validated in `Runtime::new`.
            unsafe { *m.get_unchecked(s) }
        }};
    }
    macro_rules! un {
        ($dst:expr, $v:expr) => {{
            let v = $v;
            let s = $dst as usize;
            debug_assert!(s < n);
            // SAFETY: as for `r!`.
            unsafe { *m.get_unchecked_mut(s) = v }
        }};
    }
    macro_rules! each {
        ($pat:pat => $body:expr) => {
            for ins in run {
                if let $pat = *ins {
                    $body
                }
            }
        };
    }
    let Some(first) = run.first() else {
        return;
    };
    match *first {
        Instr::Copy { .. } => each!(Instr::Copy { dst, a } => un!(dst, r!(a))),
        Instr::Neg { .. } => each!(Instr::Neg { dst, a } => un!(dst, -r!(a))),
        Instr::Not { .. } => each!(Instr::Not { dst, a } => un!(dst, bit(r!(a) == 0.0))),
        Instr::Add { .. } => each!(Instr::Add { dst, a, b } => un!(dst, r!(a) + r!(b))),
        Instr::Sub { .. } => each!(Instr::Sub { dst, a, b } => un!(dst, r!(a) - r!(b))),
        Instr::Mul { .. } => each!(Instr::Mul { dst, a, b } => un!(dst, r!(a) * r!(b))),
        Instr::Div { .. } => each!(Instr::Div { dst, a, b } => un!(dst, r!(a) / r!(b))),
        Instr::Min { .. } => each!(Instr::Min { dst, a, b } => un!(dst, minimum(r!(a), r!(b)))),
        Instr::Max { .. } => each!(Instr::Max { dst, a, b } => un!(dst, maximum(r!(a), r!(b)))),
        Instr::Lt { .. } => each!(Instr::Lt { dst, a, b } => un!(dst, bit(r!(a) < r!(b)))),
        Instr::Gt { .. } => each!(Instr::Gt { dst, a, b } => un!(dst, bit(r!(a) > r!(b)))),
        Instr::Le { .. } => each!(Instr::Le { dst, a, b } => un!(dst, bit(r!(a) <= r!(b)))),
        Instr::Ge { .. } => each!(Instr::Ge { dst, a, b } => un!(dst, bit(r!(a) >= r!(b)))),
        Instr::Eq { .. } => each!(Instr::Eq { dst, a, b } => un!(dst, bit(r!(a) == r!(b)))),
        Instr::Ne { .. } => each!(Instr::Ne { dst, a, b } => un!(dst, bit(r!(a) != r!(b)))),
        // `&` and `|` on the two tests, not `&&` and `||`: both operands are read anyway, and a
        // branch on data would be mispredicted about as often as the data changes.
        Instr::And { .. } => {
            each!(Instr::And { dst, a, b } => un!(dst, bit((r!(a) != 0.0) & (r!(b) != 0.0))))
        }
        Instr::Or { .. } => {
            each!(Instr::Or { dst, a, b } => un!(dst, bit((r!(a) != 0.0) | (r!(b) != 0.0))))
        }
        Instr::Affine { .. } => each!(Instr::Affine { dst, start, len } => {
            let terms = &affine[start as usize..(start + len) as usize];
            let mut acc = 0.0;
            if let Some((&(x0, k0), rest)) = terms.split_first() {
                acc = k0 * r!(x0);
                for &(x, k) in rest {
                    acc += k * r!(x);
                }
            }
            un!(dst, acc)
        }),
        Instr::Select { .. } => {
            each!(Instr::Select { dst, c, a, b } => un!(dst, pick(r!(c), r!(a), r!(b))))
        }
        Instr::DriveMax { .. } => each!(Instr::DriveMax { acc, v, g } => {
            let old = r!(acc);
            un!(acc, pick(r!(g), maximum(old, r!(v)), old))
        }),
        Instr::DriveMin { .. } => each!(Instr::DriveMin { acc, v, g } => {
            let old = r!(acc);
            un!(acc, pick(r!(g), minimum(old, r!(v)), old))
        }),
        Instr::DriveSlot { .. } => each!(Instr::DriveSlot { acc, v, g } => {
            let on = r!(g);
            un!(acc, pick(on, r!(v), r!(acc)));
            un!(acc + 1, pick(on, 1.0, r!(acc + 1)))
        }),
        Instr::Set { .. } => {
            each!(Instr::Set { dst, v, g } => un!(dst, pick(r!(g), r!(v), r!(dst))))
        }
        _ => execute(run, m, affine),
    }
}

fn update(u: &Update, m: &mut [f64], scratch: &mut Vec<f64>) {
    match *u {
        Update::Copy { out, acc } => m[out as usize] = m[acc as usize],
        Update::Average { out, acc, count } => {
            scratch.clear();
            let pairs = &m[acc as usize..(acc + 2 * count) as usize];
            scratch.extend(pairs.chunks_exact(2).filter(|p| p[1] != 0.0).map(|p| p[0]));
            m[out as usize] = canonical_mean(scratch);
        }
        Update::Priority {
            out,
            acc,
            count,
            default,
        } => {
            let pairs = &m[acc as usize..(acc + 2 * count) as usize];
            let winner = pairs
                .chunks_exact(2)
                .rev()
                .find(|p| p[1] != 0.0)
                .map(|p| p[0]);
            m[out as usize] = winner.unwrap_or(default);
        }
    }
}

/// The mean of some inputs, or 0.0 for none, summed in ascending order so that it does not
/// depend on the order the inputs arrived in.
pub fn canonical_mean(values: &mut [f64]) -> f64 {
    match values.len() {
        0 => return 0.0,
        // Addition of two is commutative in IEEE arithmetic: no order to fix.
        1 | 2 => return values.iter().sum::<f64>() / values.len() as f64,
        _ => values.sort_unstable_by(f64::total_cmp),
    }
    values.iter().fold(0.0, |a, v| a + v) / values.len() as f64
}
