//! The C back end: a lowered, scheduled program becomes one freestanding C99 source file and
//! its header, with the semantics of [`crate::runtime::Runtime::step`] bit for bit.
//!
//! The generated code is straight-line: a struct holds every value that lives from one cycle to
//! the next (channel outputs, state, module enable flags), `PREFIX_init` gives it the values the
//! runtime starts from, and `PREFIX_step` runs one cycle in the runtime's order: latch the
//! sensors and the clock, reset the accumulators, copy the state to its next values, run the
//! scheduled code, merge the channels, apply the `SET`s, write the actuators. Temporaries and
//! accumulators are locals of the step function, constants are literals, so the state struct
//! holds only what must persist. No heap, no recursion, no loops, no library beyond `<math.h>`
//! (included only when the program uses one of its functions).

use crate::ast::{Program, Type};
use crate::ir::{Instr, Lowered, Slot, Update};
use crate::source::Span;
use std::collections::{BTreeSet, HashMap};
use std::fmt::{self, Write};

/// The widest averaging channel the back end sorts in straight-line code: its merge is a
/// sorting network of `n * (n - 1) / 2` compare-exchanges, which grows past any small chip's
/// flash beyond this.
pub const MAX_AVERAGE_INPUTS: u32 = 64;

/// C99 guarantees 63 significant characters of an internal identifier; longer names are cut and
/// made unique with their slot number.
const MAX_IDENTIFIER: usize = 63;

/// Options of one C translation, passed as a value.
#[derive(Clone, Debug)]
pub struct COptions {
    /// The prefix of every external name (`PREFIX_step`, `PREFIX_state`); a C identifier.
    pub prefix: String,
}

/// Why a program cannot be translated to C. Every variant that comes from the program carries
/// the span of the construct the back end refuses.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum CError {
    /// The prefix is not a C identifier the program may define.
    BadPrefix {
        /// The prefix asked for.
        prefix: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// An averaging channel with more drive sites than its straight-line merge can hold.
    AverageTooWide {
        /// The channel.
        channel: String,
        /// Where it is defined.
        span: Span,
        /// Its number of drive sites.
        inputs: u32,
    },
    /// A dynamic index into memory that is not a bundle channel's output.
    IndexOutsideBundle {
        /// The channel the index reads, if any channel starts at its base.
        channel: Option<String>,
        /// Where that channel is defined (the program's start when none is).
        span: Span,
    },
}

impl CError {
    /// The stable snake_case code of the error.
    pub fn code(&self) -> &'static str {
        match self {
            CError::BadPrefix { .. } => "c_bad_prefix",
            CError::AverageTooWide { .. } => "c_average_too_wide",
            CError::IndexOutsideBundle { .. } => "c_index_outside_bundle",
        }
    }

    /// The span the error points at, if it comes from the program.
    pub fn span(&self) -> Option<Span> {
        match self {
            CError::BadPrefix { .. } => None,
            CError::AverageTooWide { span, .. } | CError::IndexOutsideBundle { span, .. } => {
                Some(*span)
            }
        }
    }
}

impl fmt::Display for CError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CError::BadPrefix { prefix, reason } => {
                write!(f, "the C prefix `{prefix}` cannot be used: {reason}")
            }
            CError::AverageTooWide {
                channel, inputs, ..
            } => write!(
                f,
                "the averaging channel `{channel}` has {inputs} drive sites; the C back end \
                 merges at most {MAX_AVERAGE_INPUTS} in straight-line code"
            ),
            CError::IndexOutsideBundle { channel, .. } => match channel {
                Some(c) => write!(
                    f,
                    "a dynamic index reads `{c}`, which is not a bundle; the C back end \
                     indexes bundle channels only"
                ),
                None => write!(
                    f,
                    "a dynamic index reads memory outside every channel; the C back end \
                     indexes bundle channels only"
                ),
            },
        }
    }
}

impl std::error::Error for CError {}

/// Where one named value lives in a generated struct: its C field, its first `double`, its width.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// The ALFA name (a channel, `module.variable`, a module, an interface).
    pub name: String,
    /// The C field name.
    pub c_name: String,
    /// Offset in `double`s from the start of the struct.
    pub offset: usize,
    /// Number of `double`s.
    pub width: usize,
}

/// The generated C and the layout of its structs, for drivers and tests.
#[derive(Clone, Debug)]
pub struct CProgram {
    /// The prefix of every external name.
    pub prefix: String,
    /// The header (`PREFIX.h`).
    pub header: String,
    /// The source (`PREFIX.c`), which includes the header.
    pub source: String,
    /// Every channel's output in the state struct, in program order.
    pub channels: Vec<Field>,
    /// Every state variable in the state struct.
    pub state_vars: Vec<Field>,
    /// Every module's enable flag (1.0 connected, 0.0 not) in the state struct.
    pub modules: Vec<Field>,
    /// The sensors struct, one field per sensor channel.
    pub sensors: Vec<Field>,
    /// The actuators struct, one field per actuator channel.
    pub actuators: Vec<Field>,
    /// Size of the state struct in `double`s.
    pub state_doubles: usize,
    /// The `<math.h>` functions the code calls, sorted.
    pub math_functions: Vec<&'static str>,
}

/// Turns an ALFA name into the tail of a C identifier, injectively: lowercase letters and
/// digits stay, `-` becomes `_`, every other character becomes `X` and its code in hex
/// (`X2A` for `*`, `X5F` for `_`), so `X` never appears except to start an escape.
pub fn mangle(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for ch in name.chars() {
        match ch {
            'a'..='z' | '0'..='9' => out.push(ch),
            '-' => out.push('_'),
            _ => {
                let _ = write!(out, "X{:02X}", ch as u32);
            }
        }
    }
    out
}

/// A field name `kind_mangled`, cut to C99's significant length with the slot number appended
/// after `X_`, a sequence no mangled name contains, so cut names never collide.
fn field_name(kind: &str, name: &str, slot: Slot) -> String {
    let full = format!("{kind}_{}", mangle(name));
    if full.len() <= MAX_IDENTIFIER {
        return full;
    }
    let tail = format!("X_{slot}");
    let mut cut = MAX_IDENTIFIER - tail.len();
    while !full.is_char_boundary(cut) {
        cut -= 1;
    }
    format!("{}{tail}", &full[..cut])
}

/// The default prefix for a file: its stem with every character outside ASCII letters and
/// digits made `_`, lowercase, starting with a letter.
pub fn default_prefix(filename: &str) -> String {
    let stem = std::path::Path::new(filename)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("alfa");
    let m: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    let m = if m.is_empty() { "alfa".to_string() } else { m };
    let m = if m.starts_with(|c: char| c.is_ascii_lowercase()) {
        m
    } else {
        format!("alfa_{m}")
    };
    // Cut to what `check_prefix` admits.
    m.chars().take(40).collect()
}

fn check_prefix(prefix: &str) -> Result<(), CError> {
    let bad = |reason| {
        Err(CError::BadPrefix {
            prefix: prefix.to_string(),
            reason,
        })
    };
    let mut chars = prefix.chars();
    match chars.next() {
        None => return bad("it is empty"),
        Some(c) if !(c.is_ascii_alphabetic()) => {
            return bad("a C identifier the program may define starts with a letter")
        }
        _ => {}
    }
    if !prefix
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_')
    {
        return bad("a C identifier holds only ASCII letters, digits and `_`");
    }
    if prefix.len() > 40 {
        return bad("it leaves too few of C99's 63 significant characters for the names after it");
    }
    const KEYWORDS: &[&str] = &[
        "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
        "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
        "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
        "union", "unsigned", "void", "volatile", "while",
    ];
    if KEYWORDS.contains(&prefix) {
        return bad("it is a C keyword");
    }
    Ok(())
}

/// Where a slot's value lives in the generated code.
#[derive(Clone, Debug, PartialEq)]
enum Home {
    /// A field of the state struct (an element of an array field for a bundle).
    State {
        field: String,
        element: Option<usize>,
    },
    /// A local of the step function, written before it is read in every cycle.
    Local,
    /// A value no code writes: a literal.
    Constant(f64),
}

/// A `double` as an exact C literal: hexadecimal for finite values, raw bits for the others.
fn literal(v: f64, prefix: &str) -> String {
    if v == 0.0 {
        return if v.is_sign_negative() { "-0.0" } else { "0.0" }.to_string();
    }
    if !v.is_finite() {
        return format!("{prefix}_from_bits(0x{:016X}ULL)", v.to_bits());
    }
    let bits = v.to_bits();
    let sign = if bits >> 63 == 1 { "-" } else { "" };
    let exponent = ((bits >> 52) & 0x7ff) as i64;
    let mantissa = bits & ((1u64 << 52) - 1);
    if exponent == 0 {
        format!("{sign}0x0.{mantissa:013x}p-1022")
    } else {
        format!("{sign}0x1.{mantissa:013x}p{}", exponent - 1023)
    }
}

/// The slots an instruction reads, in order; the base of an index is read through its bundle.
fn reads(i: &Instr, affine: &[(Slot, f64)]) -> Vec<Slot> {
    match *i {
        Instr::Affine { start, len, .. } => affine[start as usize..(start + len) as usize]
            .iter()
            .map(|t| t.0)
            .collect(),
        Instr::Index { idx, .. } => vec![idx],
        Instr::DriveMax { acc, v, g } | Instr::DriveMin { acc, v, g } => vec![acc, v, g],
        Instr::DriveSlot { acc, v, g } => vec![acc, acc + 1, v, g],
        Instr::Set { dst, v, g } => vec![dst, v, g],
        _ => i.slots()[1..].to_vec(),
    }
}

/// The slots an instruction writes.
fn writes(i: &Instr) -> Vec<Slot> {
    match *i {
        Instr::DriveSlot { acc, .. } => vec![acc, acc + 1],
        Instr::DriveMax { acc, .. } | Instr::DriveMin { acc, .. } => vec![acc],
        _ => vec![i.slots()[0]],
    }
}

struct Emitter<'a> {
    l: &'a Lowered,
    prefix: &'a str,
    homes: Vec<Home>,
    math: BTreeSet<&'static str>,
    /// Channel index by the slot its output starts at.
    channel_at: HashMap<Slot, usize>,
    /// The C field of every channel.
    channel_field: Vec<String>,
}

impl Emitter<'_> {
    fn at(&self, s: Slot) -> String {
        match &self.homes[s as usize] {
            Home::State { field, element } => match element {
                Some(k) => format!("s->{field}[{k}]"),
                None => format!("s->{field}"),
            },
            Home::Local => format!("t{s}"),
            Home::Constant(v) => literal(*v, self.prefix),
        }
    }

    fn call(&mut self, f: &'static str, args: &[String]) -> String {
        self.math.insert(f);
        format!("{f}({})", args.join(", "))
    }

    fn bit(cond: String) -> String {
        format!("({cond}) ? 1.0 : 0.0")
    }

    /// One instruction as C statements.
    fn instr(&mut self, i: &Instr, out: &mut String) -> Result<(), CError> {
        use Instr::*;
        let p = self.prefix;
        let line = |out: &mut String, dst: String, e: String| {
            let _ = writeln!(out, "    {dst} = {e};");
        };
        match *i {
            Copy { dst, a } => line(out, self.at(dst), self.at(a)),
            Neg { dst, a } => line(out, self.at(dst), format!("-{}", self.at(a))),
            Not { dst, a } => line(
                out,
                self.at(dst),
                Self::bit(format!("{} == 0.0", self.at(a))),
            ),
            Abs { dst, a } => {
                let e = self.call("fabs", &[self.at(a)]);
                line(out, self.at(dst), e)
            }
            Signum { dst, a } => line(out, self.at(dst), format!("{p}_signum({})", self.at(a))),
            Floor { dst, a }
            | Ceiling { dst, a }
            | Round { dst, a }
            | Truncate { dst, a }
            | Sqrt { dst, a }
            | Exp { dst, a }
            | Log { dst, a }
            | Sin { dst, a }
            | Cos { dst, a }
            | Tan { dst, a }
            | Asin { dst, a }
            | Acos { dst, a }
            | Atan { dst, a } => {
                let f = match i {
                    Floor { .. } => "floor",
                    Ceiling { .. } => "ceil",
                    // Ties to even, as Rust's `round_ties_even`, in the default rounding mode.
                    Round { .. } => "nearbyint",
                    Truncate { .. } => "trunc",
                    Sqrt { .. } => "sqrt",
                    Exp { .. } => "exp",
                    Log { .. } => "log",
                    Sin { .. } => "sin",
                    Cos { .. } => "cos",
                    Tan { .. } => "tan",
                    Asin { .. } => "asin",
                    Acos { .. } => "acos",
                    _ => "atan",
                };
                let e = self.call(f, &[self.at(a)]);
                line(out, self.at(dst), e)
            }
            Add { dst, a, b } => line(
                out,
                self.at(dst),
                format!("{} + {}", self.at(a), self.at(b)),
            ),
            Sub { dst, a, b } => line(
                out,
                self.at(dst),
                format!("{} - {}", self.at(a), self.at(b)),
            ),
            Mul { dst, a, b } => line(
                out,
                self.at(dst),
                format!("{} * {}", self.at(a), self.at(b)),
            ),
            Div { dst, a, b } => line(
                out,
                self.at(dst),
                format!("{} / {}", self.at(a), self.at(b)),
            ),
            Mod { dst, a, b } => {
                self.math.insert("floor");
                line(
                    out,
                    self.at(dst),
                    format!("{p}_mod({}, {})", self.at(a), self.at(b)),
                )
            }
            Min { dst, a, b } => line(
                out,
                self.at(dst),
                format!("{p}_min({}, {})", self.at(a), self.at(b)),
            ),
            Max { dst, a, b } => line(
                out,
                self.at(dst),
                format!("{p}_max({}, {})", self.at(a), self.at(b)),
            ),
            Expt { dst, a, b } => {
                let e = self.call("pow", &[self.at(a), self.at(b)]);
                line(out, self.at(dst), e)
            }
            Atan2 { dst, a, b } => {
                let e = self.call("atan2", &[self.at(a), self.at(b)]);
                line(out, self.at(dst), e)
            }
            Lt { dst, a, b }
            | Gt { dst, a, b }
            | Le { dst, a, b }
            | Ge { dst, a, b }
            | Eq { dst, a, b }
            | Ne { dst, a, b } => {
                let op = match i {
                    Lt { .. } => "<",
                    Gt { .. } => ">",
                    Le { .. } => "<=",
                    Ge { .. } => ">=",
                    Eq { .. } => "==",
                    _ => "!=",
                };
                line(
                    out,
                    self.at(dst),
                    Self::bit(format!("{} {op} {}", self.at(a), self.at(b))),
                )
            }
            And { dst, a, b } => line(
                out,
                self.at(dst),
                Self::bit(format!("{} != 0.0 && {} != 0.0", self.at(a), self.at(b))),
            ),
            Or { dst, a, b } => line(
                out,
                self.at(dst),
                Self::bit(format!("{} != 0.0 || {} != 0.0", self.at(a), self.at(b))),
            ),
            Xor { dst, a, b } => line(
                out,
                self.at(dst),
                Self::bit(format!(
                    "({} != 0.0) != ({} != 0.0)",
                    self.at(a),
                    self.at(b)
                )),
            ),
            Affine { dst, start, len } => {
                // Summed left to right like the runtime; -ffp-contract=off keeps every product
                // rounded before its addition.
                let terms: Vec<String> = self.l.affine[start as usize..(start + len) as usize]
                    .iter()
                    .map(|&(x, k)| format!("{} * {}", literal(k, p), self.at(x)))
                    .collect();
                line(out, self.at(dst), terms.join(" + "))
            }
            Select { dst, c, a, b } => line(
                out,
                self.at(dst),
                format!("{} != 0.0 ? {} : {}", self.at(c), self.at(a), self.at(b)),
            ),
            ClampIndex { dst, a, hi } => {
                self.math.insert("floor");
                line(
                    out,
                    self.at(dst),
                    format!("{p}_clamp_index({}, {})", self.at(a), literal(hi as f64, p)),
                )
            }
            Index { dst, base, idx } => {
                let Some(&ch) = self.channel_at.get(&base) else {
                    return Err(CError::IndexOutsideBundle {
                        channel: None,
                        span: Span::default(),
                    });
                };
                let size = self.l.channels[ch].ty.slots();
                let field = &self.channel_field[ch];
                let v = self.at(idx);
                // The lowering builds the index from clamped ones, so it lies in the bundle; the
                // test keeps the conversion defined whatever the value, and a NaN or a negative
                // index reads the first element, as the runtime's saturating cast does.
                line(
                    out,
                    self.at(dst),
                    format!(
                        "({v} >= 0.0 && {v} < {size}.0) ? s->{field}[(unsigned int){v}] : s->{field}[0]"
                    ),
                );
            }
            DriveMax { acc, v, g } | DriveMin { acc, v, g } => {
                let f = if matches!(i, DriveMax { .. }) {
                    "max"
                } else {
                    "min"
                };
                let a = self.at(acc);
                line(
                    out,
                    a.clone(),
                    format!("{} != 0.0 ? {p}_{f}({a}, {}) : {a}", self.at(g), self.at(v)),
                )
            }
            DriveSlot { acc, v, g } => {
                let gv = self.at(g);
                let a = self.at(acc);
                let flag = self.at(acc + 1);
                line(
                    out,
                    a.clone(),
                    format!("{gv} != 0.0 ? {} : {a}", self.at(v)),
                );
                line(out, flag.clone(), format!("{gv} != 0.0 ? 1.0 : {flag}"));
            }
            Set { dst, v, g } => {
                let d = self.at(dst);
                line(
                    out,
                    d.clone(),
                    format!("{} != 0.0 ? {} : {d}", self.at(g), self.at(v)),
                )
            }
        }
        Ok(())
    }

    /// One channel merge at the end of the cycle.
    fn update(&mut self, u: &Update, out: &mut String) {
        let p = self.prefix;
        match *u {
            Update::Copy { out: o, acc } => {
                let _ = writeln!(out, "    {} = {};", self.at(o), self.at(acc));
            }
            Update::Priority {
                out: o,
                acc,
                count,
                default,
            } => {
                // The highest listed module that drove wins: later pairs override earlier ones.
                let mut e = literal(default, p);
                for k in 0..count {
                    let v = self.at(acc + 2 * k);
                    let f = self.at(acc + 2 * k + 1);
                    e = format!("{f} != 0.0 ? {v} : ({e})");
                }
                let _ = writeln!(out, "    {} = {e};", self.at(o));
            }
            Update::Average { out: o, acc, count } => {
                let o = self.at(o);
                if count == 0 {
                    let _ = writeln!(out, "    {o} = 0.0;");
                    return;
                }
                let vs: Vec<String> = (0..count).map(|k| self.at(acc + 2 * k)).collect();
                let fs: Vec<String> = (0..count).map(|k| self.at(acc + 2 * k + 1)).collect();
                let _ = writeln!(out, "    {{");
                let n: Vec<String> = fs.iter().map(|f| format!("({f} != 0.0)")).collect();
                let _ = writeln!(out, "        int n = {};", n.join(" + "));
                // One or two inputs: the runtime's `sum`, from -0.0, in the order of the sites.
                let _ = writeln!(out, "        double few = -0.0;");
                for (v, f) in vs.iter().zip(&fs) {
                    let _ = writeln!(out, "        few = {f} != 0.0 ? few + {v} : few;");
                }
                let _ = writeln!(out, "        double mean = n == 0 ? 0.0 : few / (double)n;");
                if count >= 3 {
                    // Three or more: summed from 0.0 in ascending total order, after a sorting
                    // network over every site (inactive sites sort too, and are skipped).
                    for k in 0..count as usize {
                        let _ = writeln!(
                            out,
                            "        unsigned long long k{k} = {p}_order({}); double v{k} = {}; int f{k} = {} != 0.0;",
                            vs[k], vs[k], fs[k]
                        );
                    }
                    let c = count as usize;
                    for i in 0..c {
                        for j in 0..c - 1 - i {
                            let (a, b) = (j, j + 1);
                            let _ = writeln!(
                                out,
                                "        if (k{a} > k{b}) {{ unsigned long long tk = k{a}; double tv = v{a}; int tf = f{a}; k{a} = k{b}; v{a} = v{b}; f{a} = f{b}; k{b} = tk; v{b} = tv; f{b} = tf; }}"
                            );
                        }
                    }
                    let _ = writeln!(out, "        double many = 0.0;");
                    for k in 0..c {
                        let _ = writeln!(out, "        many = f{k} ? many + v{k} : many;");
                    }
                    let _ = writeln!(out, "        if (n >= 3) mean = many / (double)n;");
                }
                let _ = writeln!(out, "        {o} = mean;");
                let _ = writeln!(out, "    }}");
            }
        }
    }
}

/// Translates a lowered program to C. `program` is the checked tree the lowering came from, for
/// the spans of errors.
pub fn to_c(program: &Program, l: &Lowered, options: &COptions) -> Result<CProgram, CError> {
    let prefix = options.prefix.as_str();
    check_prefix(prefix)?;
    for u in &l.updates {
        if let Update::Average { out, count, .. } = *u {
            if count > MAX_AVERAGE_INPUTS {
                let ch = l.channels.iter().position(|c| c.out == out).unwrap_or(0);
                return Err(CError::AverageTooWide {
                    channel: l.channels[ch].name.clone(),
                    span: program.channels.get(ch).map(|c| c.span).unwrap_or_default(),
                    inputs: count,
                });
            }
        }
    }
    let n = l.memory.len();
    // Slots the outside world or the next cycle sees: channel outputs, state, enable flags.
    let mut homes: Vec<Option<Home>> = vec![None; n];
    let mut channel_field = Vec::new();
    let mut channel_at = HashMap::new();
    let mut channels = Vec::new();
    let mut layout: Vec<(Slot, String, usize)> = Vec::new();
    for (i, c) in l.channels.iter().enumerate() {
        let field = field_name("ch", &c.name, c.out);
        let width = c.ty.slots();
        let bundle = matches!(c.ty, Type::Bundle { .. });
        for k in 0..width {
            homes[c.out as usize + k] = Some(Home::State {
                field: field.clone(),
                element: bundle.then_some(k),
            });
        }
        if bundle {
            channel_at.insert(c.out, i);
        }
        layout.push((c.out, field.clone(), width));
        channel_field.push(field.clone());
        channels.push(Field {
            name: c.name.clone(),
            c_name: field,
            offset: 0,
            width,
        });
    }
    let mut state_vars = Vec::new();
    for v in &l.state_vars {
        let field = field_name("st", &v.name, v.slot);
        let width = v.ty.slots();
        let bundle = matches!(v.ty, Type::Bundle { .. });
        for k in 0..width {
            homes[v.slot as usize + k] = Some(Home::State {
                field: field.clone(),
                element: bundle.then_some(k),
            });
        }
        layout.push((v.slot, field.clone(), width));
        state_vars.push(Field {
            name: v.name.clone(),
            c_name: field,
            offset: 0,
            width,
        });
    }
    // State slots no state variable names (none today) still persist.
    for s in l.state.clone() {
        if homes[s].is_none() {
            let field = format!("keep{s}");
            homes[s] = Some(Home::State {
                field: field.clone(),
                element: None,
            });
            layout.push((s as Slot, field, 1));
        }
    }
    let mut modules = Vec::new();
    for (name, slot) in &l.modules {
        let field = field_name("en", name, *slot);
        homes[*slot as usize] = Some(Home::State {
            field: field.clone(),
            element: None,
        });
        layout.push((*slot, field.clone(), 1));
        modules.push(Field {
            name: name.clone(),
            c_name: field,
            offset: 0,
            width: 1,
        });
    }
    // Accumulators and next values are set at the start of every cycle: locals.
    for s in l.acc.clone().chain(l.next_state.clone()) {
        if homes[s].is_none() {
            homes[s] = Some(Home::Local);
        }
    }
    // Every other slot: a local when the cycle writes it before reading it, a struct field when
    // it reads last cycle's value, a literal when nothing writes it.
    let written: BTreeSet<Slot> = l.scheduled.iter().flat_map(writes).collect();
    for i in &l.scheduled {
        for s in reads(i, &l.affine) {
            if homes[s as usize].is_none() {
                homes[s as usize] = Some(if written.contains(&s) {
                    let field = format!("keep{s}");
                    layout.push((s, field.clone(), 1));
                    Home::State {
                        field,
                        element: None,
                    }
                } else {
                    Home::Constant(l.memory[s as usize])
                });
            }
        }
        for s in writes(i) {
            if homes[s as usize].is_none() {
                homes[s as usize] = Some(Home::Local);
            }
        }
    }
    let homes: Vec<Home> = homes
        .into_iter()
        .enumerate()
        .map(|(s, h)| h.unwrap_or(Home::Constant(l.memory[s])))
        .collect();
    // Struct fields in slot order, so a bundle's elements stay together and the layout is
    // deterministic.
    layout.sort_by_key(|f| f.0);
    let mut offsets: HashMap<String, usize> = HashMap::new();
    let mut state_doubles = 0;
    for (_, field, width) in &layout {
        offsets.insert(field.clone(), state_doubles);
        state_doubles += width;
    }
    for f in channels
        .iter_mut()
        .chain(state_vars.iter_mut())
        .chain(modules.iter_mut())
    {
        f.offset = offsets[&f.c_name];
    }

    let mut e = Emitter {
        l,
        prefix,
        homes,
        math: BTreeSet::new(),
        channel_at,
        channel_field,
    };
    for i in &l.scheduled {
        if let Instr::Index { base, .. } = *i {
            if !e.channel_at.contains_key(&base) {
                let ch = l.channels.iter().position(|c| c.out == base);
                return Err(CError::IndexOutsideBundle {
                    channel: ch.map(|c| l.channels[c].name.clone()),
                    span: ch
                        .and_then(|c| program.channels.get(c))
                        .map(|c| c.span)
                        .unwrap_or_default(),
                });
            }
        }
    }

    // The step's body.
    let mut body = String::new();
    let mut sensors = Vec::new();
    let mut actuators = Vec::new();
    let _ = writeln!(body, "    /* Latch the sensors and the clock. */");
    for (i, c) in l.channels.iter().enumerate() {
        if c.kind != "sensor" {
            continue;
        }
        let field = e.channel_field[i].clone();
        let width = c.ty.slots();
        let offset: usize = sensors.iter().map(|f: &Field| f.width).sum();
        let bit = match &c.ty {
            Type::Bundle { elem, .. } => matches!(**elem, Type::Bit),
            t => matches!(t, Type::Bit),
        };
        for k in 0..width {
            let dst = e.at(c.out + k as Slot);
            let src = if matches!(c.ty, Type::Bundle { .. }) {
                format!("in->{field}[{k}]")
            } else {
                format!("in->{field}")
            };
            // A BIT sensor reads any non-zero value as 1, as the runtime's write does.
            let v = if bit {
                format!("{src} != 0.0 ? 1.0 : 0.0")
            } else {
                src
            };
            let _ = writeln!(body, "    {dst} = {v};");
        }
        sensors.push(Field {
            name: c.name.clone(),
            c_name: field,
            offset,
            width,
        });
    }
    let _ = writeln!(body, "    {} = now;", e.at(l.clock));
    let _ = writeln!(
        body,
        "    /* Reset the accumulators; the next state starts as the state. */"
    );
    for (k, s) in l.acc.clone().enumerate() {
        let _ = writeln!(
            body,
            "    {} = {};",
            e.at(s as Slot),
            literal(l.acc_init[k], prefix)
        );
    }
    for (a, b) in l.state.clone().zip(l.next_state.clone()) {
        let _ = writeln!(body, "    {} = {};", e.at(b as Slot), e.at(a as Slot));
    }
    let _ = writeln!(body, "    /* The scheduled code of every unit. */");
    let live = live_instructions(l, &e.homes);
    for (i, _) in l.scheduled.iter().zip(&live).filter(|(_, &on)| on) {
        e.instr(i, &mut body)?;
    }
    let _ = writeln!(body, "    /* Merge the channels. */");
    for u in &l.updates {
        e.update(u, &mut body);
    }
    let _ = writeln!(body, "    /* Apply the SETs. */");
    for (a, b) in l.state.clone().zip(l.next_state.clone()) {
        let _ = writeln!(body, "    {} = {};", e.at(a as Slot), e.at(b as Slot));
    }
    let _ = writeln!(body, "    /* Write the actuators. */");
    for (i, c) in l.channels.iter().enumerate() {
        if c.actuator.is_none() {
            continue;
        }
        let field = e.channel_field[i].clone();
        let width = c.ty.slots();
        let offset: usize = actuators.iter().map(|f: &Field| f.width).sum();
        for k in 0..width {
            let src = e.at(c.out + k as Slot);
            let dst = if matches!(c.ty, Type::Bundle { .. }) {
                format!("out->{field}[{k}]")
            } else {
                format!("out->{field}")
            };
            let _ = writeln!(body, "    {dst} = {src};");
        }
        actuators.push(Field {
            name: c.name.clone(),
            c_name: field,
            offset,
            width,
        });
    }

    // The locals the emitted code touches: accumulators, next values, live temporaries.
    let mut used: BTreeSet<Slot> = l
        .acc
        .clone()
        .chain(l.next_state.clone())
        .map(|s| s as Slot)
        .collect();
    for (i, _) in l.scheduled.iter().zip(&live).filter(|(_, &on)| on) {
        used.extend(writes(i));
        used.extend(reads(i, &l.affine));
    }
    let locals: Vec<Slot> = used
        .into_iter()
        .filter(|&s| e.homes[s as usize] == Home::Local)
        .collect();
    let math: Vec<&'static str> = e.math.iter().copied().collect();

    let header = header_text(
        prefix,
        l,
        &layout,
        &sensors,
        &actuators,
        state_doubles,
        &math,
    );
    let source = source_text(prefix, l, &layout, &locals, &body, &math);
    Ok(CProgram {
        prefix: prefix.to_string(),
        header,
        source,
        channels,
        state_vars,
        modules,
        sensors,
        actuators,
        state_doubles,
        math_functions: math,
    })
}

/// Text safe inside a C comment: no comment delimiters, no trigraphs, no control characters.
fn comment_text(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect::<String>()
        .replace("*/", "* /")
        .replace("/*", "/ *")
        .replace("??", "? ?")
}

fn struct_fields(out: &mut String, fields: impl Iterator<Item = (String, usize, bool, String)>) {
    let mut any = false;
    for (name, width, array, comment) in fields {
        any = true;
        let comment = comment_text(&comment);
        if !array {
            let _ = writeln!(out, "    double {name}; /* {comment} */");
        } else {
            let _ = writeln!(out, "    double {name}[{width}]; /* {comment} */");
        }
    }
    if !any {
        // C99 has no empty structs.
        let _ = writeln!(out, "    double unused; /* the program has none */");
    }
}

fn header_text(
    prefix: &str,
    l: &Lowered,
    layout: &[(Slot, String, usize)],
    sensors: &[Field],
    actuators: &[Field],
    state_doubles: usize,
    math: &[&str],
) -> String {
    let guard = format!("{}_H", prefix.to_uppercase());
    let mut h = String::new();
    let _ = writeln!(
        h,
        "/* Generated by atlantis from an ALFA program: do not edit."
    );
    let _ = writeln!(h, " *");
    let _ = writeln!(
        h,
        " * One instance of the program: {prefix}_init sets a {prefix}_state to the"
    );
    let _ = writeln!(
        h,
        " * values before the first cycle, {prefix}_step runs one cycle. Every value is a"
    );
    let _ = writeln!(
        h,
        " * double (BIT is 0.0 or 1.0, DIGITAL an integral double); bundles are row-major."
    );
    let _ = writeln!(
        h,
        " * A parameter channel or a module's enable flag is set by writing its field."
    );
    let _ = writeln!(
        h,
        " * Compile with -std=c99 -ffp-contract=off and without -ffast-math, for IEEE"
    );
    let _ = writeln!(
        h,
        " * doubles evaluated in double precision, in the default rounding mode."
    );
    if !math.is_empty() {
        let _ = writeln!(h, " * <math.h> functions used: {}.", math.join(", "));
    }
    let _ = writeln!(h, " */");
    let _ = writeln!(h, "#ifndef {guard}\n#define {guard}\n");
    let kinds: HashMap<Slot, String> = l
        .channels
        .iter()
        .map(|c| (c.out, format!("{} channel {} ({})", c.kind, c.name, c.ty)))
        .chain(
            l.state_vars
                .iter()
                .map(|v| (v.slot, format!("state {} ({})", v.name, v.ty))),
        )
        .chain(
            l.modules
                .iter()
                .map(|(m, s)| (*s, format!("module {m} enabled"))),
        )
        .collect();
    let _ = writeln!(h, "/* What persists from one cycle to the next. */");
    let _ = writeln!(h, "typedef struct {prefix}_state {{");
    struct_fields(
        &mut h,
        layout.iter().map(|(slot, f, w)| {
            let c = kinds
                .get(slot)
                .cloned()
                .unwrap_or_else(|| "a value read before it is written".to_string());
            (f.clone(), *w, field_is_array(l, *slot), c)
        }),
    );
    let _ = writeln!(h, "}} {prefix}_state;\n");
    let io = |h: &mut String, what: &str, name: &str, fields: &[Field], l: &Lowered| {
        let _ = writeln!(h, "/* {what} */");
        let _ = writeln!(h, "typedef struct {prefix}_{name} {{");
        struct_fields(
            h,
            fields.iter().map(|f| {
                let ch = l.channels.iter().find(|c| c.name == f.name);
                let iface = ch
                    .and_then(|c| c.interface.clone().or_else(|| c.actuator.clone()))
                    .unwrap_or_default();
                let array = ch.is_some_and(|c| field_is_array(l, c.out));
                (
                    f.c_name.clone(),
                    f.width,
                    array,
                    format!("{} \"{iface}\"", f.name),
                )
            }),
        );
        let _ = writeln!(h, "}} {prefix}_{name};\n");
    };
    io(
        &mut h,
        "The latched sensor values of one cycle.",
        "sensors",
        sensors,
        l,
    );
    io(
        &mut h,
        "The actuator values after a cycle.",
        "actuators",
        actuators,
        l,
    );
    let _ = writeln!(
        h,
        "#define {}_STATE_DOUBLES {state_doubles}\n",
        prefix.to_uppercase()
    );
    let _ = writeln!(h, "void {prefix}_init({prefix}_state *s);");
    let _ = writeln!(
        h,
        "void {prefix}_step({prefix}_state *s, const {prefix}_sensors *in, double now, {prefix}_actuators *out);"
    );
    let _ = writeln!(h, "\n#endif");
    h
}

fn source_text(
    prefix: &str,
    l: &Lowered,
    layout: &[(Slot, String, usize)],
    locals: &[Slot],
    body: &str,
    math: &[&str],
) -> String {
    let p = prefix;
    let mut c = String::new();
    let _ = writeln!(
        c,
        "/* Generated by atlantis from an ALFA program: do not edit. */"
    );
    let _ = writeln!(c, "#include \"{p}.h\"");
    if !math.is_empty() {
        let _ = writeln!(c, "#include <math.h>");
    }
    let _ = writeln!(
        c,
        "\n/* The runtime's arithmetic is IEEE double, each operation rounded on its own: no\n\
         * contraction of a multiply and an add (gcc: -ffp-contract=off; clang obeys the pragma). */\n\
         #if defined(__clang__)\n#pragma STDC FP_CONTRACT OFF\n#endif\n\
         #if defined(__FAST_MATH__)\n#error \"compile without -ffast-math: it changes results\"\n#endif\n\
         #if defined(__FLT_EVAL_METHOD__) && __FLT_EVAL_METHOD__ != 0\n\
         #error \"doubles must be evaluated in double precision (FLT_EVAL_METHOD 0)\"\n#endif\n\
         typedef char {p}_double_is_64_bits[sizeof(double) == 8 ? 1 : -1];\n\
         typedef char {p}_state_is_packed[sizeof({p}_state) == {n} * sizeof(double) ? 1 : -1];\n",
        n = layout.iter().map(|f| f.2).sum::<usize>().max(1)
    );
    let helpers = [
        (
            "from_bits",
            format!(
                "/* A double from its bits, for infinities and NaNs (no literal spells them). */\n\
                 static double {p}_from_bits(unsigned long long bits) {{\n    union {{ unsigned long long u; double d; }} x;\n    x.u = bits;\n    return x.d;\n}}\n"
            ),
        ),
        (
            "order",
            format!(
                "/* A key whose unsigned order is the total order of doubles (-NaN < -inf < -0 < +0 < +inf < NaN). */\n\
                 static unsigned long long {p}_order(double v) {{\n    union {{ unsigned long long u; double d; }} x;\n    x.d = v;\n    return (x.u >> 63) ? ~x.u : (x.u | 0x8000000000000000ULL);\n}}\n"
            ),
        ),
        (
            "max",
            format!(
                "/* The larger value, commutative bit for bit: +0 beats -0, a NaN loses. */\n\
                 static double {p}_max(double a, double b) {{\n    if (a == b) return a == 0.0 ? a + b : a;\n    if (a > b) return a;\n    if (b > a) return b;\n    return a != a ? b : a;\n}}\n"
            ),
        ),
        (
            "min",
            format!(
                "/* The smaller value, commutative bit for bit: -0 beats +0, a NaN loses. */\n\
                 static double {p}_min(double a, double b) {{\n    if (a == b) return a == 0.0 ? -(-a + -b) : a;\n    if (a < b) return a;\n    if (b < a) return b;\n    return a != a ? b : a;\n}}\n"
            ),
        ),
        (
            "mod",
            format!(
                "/* Lisp's mod: the sign of the divisor. */\n\
                 static double {p}_mod(double a, double b) {{\n    return a - b * floor(a / b);\n}}\n"
            ),
        ),
        (
            "signum",
            format!(
                "static double {p}_signum(double a) {{\n    return a > 0.0 ? 1.0 : (a < 0.0 ? -1.0 : 0.0);\n}}\n"
            ),
        ),
        (
            "clamp_index",
            format!(
                "/* A bundle index: floored and kept in 0..hi, a NaN reads element 0. */\n\
                 static double {p}_clamp_index(double v, double hi) {{\n    if (v != v) return 0.0;\n    v = floor(v);\n    if (v < 0.0) v = 0.0;\n    if (v > hi) v = hi;\n    return v;\n}}\n"
            ),
        ),
    ];
    for (name, text) in helpers {
        let needle = format!("{p}_{name}(");
        if body.contains(&needle) {
            let _ = writeln!(c, "{text}");
        }
    }
    let _ = writeln!(c, "void {p}_init({p}_state *s) {{");
    for (slot, field, width) in layout {
        for k in 0..*width {
            let at = if *width > 1 || field_is_array(l, *slot) {
                format!("s->{field}[{k}]")
            } else {
                format!("s->{field}")
            };
            let _ = writeln!(
                c,
                "    {at} = {};",
                literal(l.memory[*slot as usize + k], p)
            );
        }
    }
    if layout.is_empty() {
        let _ = writeln!(c, "    s->unused = 0.0;");
    }
    let _ = writeln!(c, "}}\n");
    let _ = writeln!(
        c,
        "void {p}_step({p}_state *s, const {p}_sensors *in, double now, {p}_actuators *out) {{"
    );
    for chunk in locals.chunks(12) {
        let names: Vec<String> = chunk.iter().map(|s| format!("t{s}")).collect();
        let _ = writeln!(c, "    double {};", names.join(", "));
    }
    let _ = writeln!(c, "    (void)in;\n    (void)out;");
    c.push_str(body);
    let _ = writeln!(c, "}}");
    c
}

/// Which scheduled instructions matter: those that write the state struct, or a local that a
/// later live instruction, a merge or the `SET`s read. The others compute values nobody reads
/// (a LET binding never used); every instruction is pure, so leaving them out changes nothing.
fn live_instructions(l: &Lowered, homes: &[Home]) -> Vec<bool> {
    let mut needed: BTreeSet<Slot> = l
        .acc
        .clone()
        .chain(l.next_state.clone())
        .map(|s| s as Slot)
        .collect();
    let mut live = vec![false; l.scheduled.len()];
    for (k, i) in l.scheduled.iter().enumerate().rev() {
        let matters = writes(i)
            .iter()
            .any(|s| homes[*s as usize] != Home::Local || needed.contains(s));
        if matters {
            live[k] = true;
            needed.extend(reads(i, &l.affine));
        }
    }
    live
}

fn field_is_array(l: &Lowered, slot: Slot) -> bool {
    l.channels
        .iter()
        .any(|c| c.out == slot && matches!(c.ty, Type::Bundle { .. }))
        || l.state_vars
            .iter()
            .any(|v| v.slot == slot && matches!(v.ty, Type::Bundle { .. }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{compile, CompileOptions};
    use std::path::Path;

    fn translate(source: &str) -> Result<CProgram, (CError, Option<crate::source::Location>)> {
        let compiled = compile(
            source,
            "robot.alfa",
            Path::new("."),
            &CompileOptions::default(),
        )
        .expect("the test program compiles");
        compiled.to_c(None)
    }

    const AVOID: &str = r#"
(define-channel range :sensor :analog "_range")
(define-channel bumps :sensor (bundle :bit 3) "_bumps")
(define-channel speed :average :actuator "_speed")
(define-channel turn :maximum 0.0 :actuator "_turn")
(define-module avoid
  (slet ((seen 0))
    (set seen (+ seen 1))
    (drive speed (if (> range 0.5) (sqrt range) 0.0))
    (drive turn (if (aref bumps (floor range)) 1.0 0.0))))
"#;

    #[test]
    fn mangling_keeps_letters_and_escapes_the_rest_injectively() {
        assert_eq!(mangle("left-motor"), "left_motor");
        assert_eq!(mangle("*x*"), "X2AxX2A");
        assert_eq!(mangle("a_b"), "aX5Fb");
        assert_ne!(mangle("a-b"), mangle("a_b"));
        assert_ne!(mangle("A"), mangle("a"));
        let names = ["x", "x-", "x_", "x.y", "x-y", "xX2E", "x.", "x2e"];
        let mangled: BTreeSet<String> = names.iter().map(|n| mangle(n)).collect();
        assert_eq!(mangled.len(), names.len());
        for m in &mangled {
            assert!(
                m.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
                "{m}"
            );
        }
    }

    #[test]
    fn long_names_are_cut_to_c99_length_and_stay_distinct() {
        let long = "a".repeat(80);
        let a = field_name("ch", &long, 7);
        let b = field_name("ch", &long, 8);
        assert!(a.len() <= MAX_IDENTIFIER && b.len() <= MAX_IDENTIFIER);
        assert_ne!(a, b);
        assert!(a.ends_with("X_7"));
        assert_eq!(field_name("ch", "short", 1), "ch_short");
    }

    #[test]
    fn literals_spell_every_double_exactly() {
        assert_eq!(literal(1.5, "p"), "0x1.8000000000000p0");
        assert_eq!(literal(-0.25, "p"), "-0x1.0000000000000p-2");
        assert_eq!(literal(0.0, "p"), "0.0");
        assert_eq!(literal(-0.0, "p"), "-0.0");
        assert_eq!(literal(f64::from_bits(1), "p"), "0x0.0000000000001p-1022");
        assert_eq!(
            literal(f64::INFINITY, "p"),
            "p_from_bits(0x7FF0000000000000ULL)"
        );
        let nan = f64::from_bits(0xFFF8_0000_0000_0001);
        assert_eq!(literal(nan, "p"), "p_from_bits(0xFFF8000000000001ULL)");
    }

    #[test]
    fn the_c_is_straight_line_freestanding_and_names_what_it_uses() {
        let c = translate(AVOID).expect("translates");
        assert_eq!(c.prefix, "robot");
        for banned in ["for (", "while", "goto", "malloc", "stdio", "stdlib"] {
            assert!(!c.source.contains(banned), "{banned} in the source");
            assert!(!c.header.contains(banned), "{banned} in the header");
        }
        assert!(c
            .header
            .contains("void robot_step(robot_state *s, const robot_sensors *in"));
        assert!(c.source.contains("#include <math.h>"));
        assert_eq!(c.math_functions, vec!["floor", "sqrt"]);
        assert!(c.source.contains("sqrt("));
        assert!(!c.source.contains("sin("));
        // The state holds the channels, the state variable and the module flag, nothing else.
        let names: Vec<&str> = c.channels.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            ["current-real-time", "range", "bumps", "speed", "turn"]
        );
        let widths: usize = c.channels.iter().map(|f| f.width).sum::<usize>()
            + c.state_vars.len()
            + c.modules.len();
        assert_eq!(c.state_doubles, widths);
        assert_eq!(c.sensors.len(), 2);
        assert_eq!(
            c.actuators.iter().map(|f| &f.c_name).collect::<Vec<_>>(),
            ["ch_speed", "ch_turn"]
        );
        // A BIT sensor is normalised as the runtime's write normalises it.
        assert!(c.source.contains("in->ch_bumps[2] != 0.0 ? 1.0 : 0.0"));
    }

    #[test]
    fn a_program_without_math_includes_no_header() {
        let c = translate(
            "(define-channel a :sensor :analog \"_a\")\n\
             (define-channel b :maximum 0.0 :actuator \"_b\")\n\
             (define-module m (drive b (+ a 1.0)))",
        )
        .expect("translates");
        assert!(!c.source.contains("<math.h>"));
        assert!(c.math_functions.is_empty());
    }

    #[test]
    fn a_prefix_must_be_a_c_identifier_the_program_may_define() {
        let compiled =
            compile(AVOID, "x.alfa", Path::new("."), &CompileOptions::default()).expect("compiles");
        for bad in ["", "9lives", "_hidden", "a-b", "while", &"p".repeat(41)] {
            let err = compiled.to_c(Some(bad)).expect_err(bad);
            assert_eq!(err.0.code(), "c_bad_prefix", "{bad}");
            assert!(err.1.is_none());
        }
        assert!(compiled.to_c(Some("Motor_2")).is_ok());
        assert_eq!(default_prefix("robots/toto/9-wander.alfa"), "alfa_9_wander");
    }

    #[test]
    fn an_average_too_wide_for_straight_line_code_is_refused_at_its_definition() {
        let drives: String = (0..=MAX_AVERAGE_INPUTS)
            .map(|k| format!("(drive mean {k}.0)"))
            .collect::<Vec<_>>()
            .join(" ");
        let source = format!(
            "(define-channel x :sensor :analog \"_x\")\n\n(define-channel mean :average)\n\
             (define-module m {drives})"
        );
        let (err, at) = translate(&source).expect_err("too wide");
        assert_eq!(err.code(), "c_average_too_wide");
        let at = at.expect("placed");
        assert_eq!((at.filename.as_str(), at.line), ("robot.alfa", 3));
        assert!(err.to_string().contains("`mean` has 65 drive sites"));
    }

    #[test]
    fn a_value_nobody_reads_is_left_out_and_declares_no_local() {
        let c = translate(
            "(define-channel a :sensor :bit \"_a\")\n\
             (define-channel b :maximum 0.0 :actuator \"_b\")\n\
             (define-module m (if a (let ((unused (not a))) (drive b 1.0))))",
        )
        .expect("translates");
        assert!(!c.source.contains("== 0.0 ? 1.0 : 0.0"), "{}", c.source);
        // Every declared local is assigned somewhere below its declaration.
        let decl = c
            .source
            .lines()
            .filter(|l| l.trim_start().starts_with("double t"))
            .flat_map(|l| {
                l.trim()
                    .trim_start_matches("double ")
                    .trim_end_matches(';')
                    .split(", ")
            })
            .map(str::to_string)
            .collect::<Vec<_>>();
        assert!(!decl.is_empty());
        for t in decl {
            assert!(
                c.source.contains(&format!("    {t} = ")),
                "{t} never assigned"
            );
        }
    }

    #[test]
    fn the_same_program_gives_the_same_bytes() {
        let a = translate(AVOID).expect("translates");
        let b = translate(AVOID).expect("translates");
        assert_eq!(a.source, b.source);
        assert_eq!(a.header, b.header);
    }
}
