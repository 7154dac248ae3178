//! Logic queries: compiled once into a plan, evaluated many times against a [`FactBase`].
//!
//! The language (one S-expression; several forms are read as their conjunction):
//!
//! | form | meaning |
//! |---|---|
//! | `(at robot ?place)` | a pattern: a predicate, then symbols, numbers, strings and variables |
//! | `?x`, `?_`, `_` | a variable; `?_` and `_` are anonymous (each occurrence its own) |
//! | `(and q ...)` | every conjunct, in the order written (the author controls the join order) |
//! | `(or q ...)` | each branch in turn; solutions of the first branch come first |
//! | `(not q ...)` | negation as failure: true when the conjunction has no solution |
//! | `(< a b)` `(<= a b)` `(> a b)` `(>= a b)` | numeric comparisons (false on non-numbers) |
//! | `(= a b)` `(/= a b)` | equality of any terms; numbers compare by value (`5` = `5.0`) |
//! | `(+ a ...)` `(- a b)` `(- a)` `(* a ...)` `(/ a b)` | arithmetic inside comparisons and `bind` |
//! | `(bind ?x expr)` | binds `?x` to a computed value (checks it when `?x` is bound) |
//! | `(count ?n q ...)` | `?n` is the number of solutions of the conjunction |
//! | `(true)` `(false)` | always, never |
//!
//! Comparisons and `bind` run as soon as the variables they read are bound, wherever they are
//! written in their conjunction; patterns, `not`, `or` and `count` run where they are written.
//! Inside `not` and `count`, a variable bound before is read, and any other is local to it; a
//! local variable may not appear outside (negation binds nothing). Every solution binds every
//! variable that appears outside `not` and `count`; a query where one might stay unbound is
//! refused when compiled. Solutions come in a deterministic order: nested loops over the facts in
//! insertion order.
//!
//! A pattern whose first argument is a constant, or a variable bound by then, reads only the
//! facts of that (predicate, first argument). Otherwise, when another argument is bound by then
//! (a join on a shared variable), the pattern's second visit in one evaluation builds a hash
//! index of the predicate's facts by that argument and every later visit reads only the facts
//! with its value: a join of two large predicates costs their sizes, not their product. An index
//! filters the scan without reordering it, so the solutions' order is the same either way.

use crate::db::{is_variable, FactBase, PredIndex};
use crate::error::{at, read_forms, FactError};
use crate::value::{intern, FastMap, Sym, Value};
use alfa::sexp::{Sexp, SexpKind};
use alfa::source::{SourceMap, Span};
use std::collections::HashMap;
use std::fmt::Write;
use std::rc::Rc;
use std::sync::Arc;

/// Head symbols of the query language, which no fact may use as its predicate.
pub const RESERVED: &[&str] = &[
    "and", "or", "not", "<", "<=", ">", ">=", "=", "/=", "true", "false", "bind", "count",
];

/// The most goals (patterns, comparisons, connectives) one query may hold: evaluation recurses
/// once a goal, so this bounds its stack.
pub const MAX_GOALS: usize = 1024;

/// A pattern on its own, as `retract` takes it: constants, and variables by slot.
#[derive(Clone, Debug)]
pub(crate) struct Pattern {
    pub(crate) pred: Sym,
    pub(crate) args: Vec<Option<Value>>,
    pub(crate) vars: Vec<Option<usize>>,
    pub(crate) slots: usize,
}

/// Reads one pattern (no connectives) for retraction.
pub(crate) fn parse_pattern(form: &Sexp, sources: &SourceMap) -> Result<Pattern, FactError> {
    let mut c = Compiler::new(sources);
    let Goal::Pattern { pred, args } = c.pattern(form)? else {
        return Err(c.bad(
            form.span,
            "a fact pattern such as `(at ?who home-base)`",
            form,
        ));
    };
    let mut consts = Vec::with_capacity(args.len());
    let mut vars = Vec::with_capacity(args.len());
    for t in args.iter() {
        match *t {
            Term::Const(v) => {
                consts.push(Some(v));
                vars.push(None);
            }
            Term::Var(s) => {
                consts.push(None);
                vars.push(Some(s as usize));
            }
        }
    }
    Ok(Pattern {
        pred,
        args: consts,
        vars,
        slots: c.slot_names.len(),
    })
}

#[derive(Clone, Copy, Debug)]
enum Term {
    Const(Value),
    Var(u32),
}

#[derive(Clone, Copy, Debug)]
enum ArOp {
    Add,
    Sub,
    Mul,
    Div,
}

#[derive(Clone, Debug)]
enum Expr {
    Term(Term),
    Neg(Box<Expr>),
    Bin(ArOp, Box<Expr>, Box<Expr>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

#[derive(Clone, Debug)]
enum Goal {
    Pattern { pred: Sym, args: Box<[Term]> },
    Compare { op: CmpOp, a: Expr, b: Expr },
    Bind { slot: u32, expr: Expr },
    Not(Box<[Goal]>),
    Or(Box<[Box<[Goal]>]>),
    Count { target: Term, body: Box<[Goal]> },
    Fail,
}

/// A compiled query.
#[derive(Clone, Debug)]
pub struct Query {
    goals: Box<[Goal]>,
    slots: usize,
    names: Arc<[String]>,
    out: Box<[u32]>,
    text: String,
}

/// Every solution of one evaluation: one row of values per solution, in the order of
/// [`Query::variables`].
#[derive(Clone, Debug)]
pub struct Solutions {
    width: usize,
    rows: usize,
    values: Vec<Value>,
    names: Arc<[String]>,
}

impl Solutions {
    /// Number of solutions.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// True when there is none.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// The variables' names, without `?`.
    pub fn variables(&self) -> &[String] {
        &self.names
    }

    /// The values of solution `i` (empty past the end).
    pub fn row(&self, i: usize) -> &[Value] {
        self.values
            .get(i * self.width..(i + 1) * self.width)
            .unwrap_or(&[])
    }

    /// Every solution in order.
    pub fn iter(&self) -> impl Iterator<Item = &[Value]> {
        (0..self.rows).map(move |i| self.row(i))
    }
}

/// The facts of a predicate by the value of one argument (positions in insertion order), built
/// during one evaluation for a pattern reached again and again with that argument bound.
type ArgIndex = Rc<FastMap<Value, Vec<u32>>>;

/// A predicate with fewer facts than this is scanned, never indexed: the scan is as quick.
const HASH_JOIN_MIN: usize = 16;

struct Env {
    vals: Vec<Option<Value>>,
    trail: Vec<u32>,
    now: f64,
    /// Visits of each (pattern, bound argument) that had to scan its whole predicate.
    visits: FastMap<(usize, usize), u32>,
    /// Argument indexes built for such patterns, for the rest of the evaluation.
    joins: FastMap<(usize, usize), ArgIndex>,
}

impl Env {
    fn new(slots: usize, now: f64) -> Env {
        Env {
            vals: vec![None; slots],
            trail: Vec::with_capacity(slots),
            now,
            visits: FastMap::default(),
            joins: FastMap::default(),
        }
    }

    /// The facts of `index` with `arity` arguments whose argument `pos` is `v`, when that is
    /// worth indexing: a hash join on the bound argument, from the second visit of the pattern
    /// on (the first scans, so a pattern visited once costs no more than before). Filtering by
    /// an index keeps insertion order, so solutions come in the same order as a scan gives.
    fn probe(
        &mut self,
        pattern: usize,
        index: &PredIndex,
        arity: usize,
        pos: usize,
    ) -> Option<ArgIndex> {
        if index.entries.len() < HASH_JOIN_MIN {
            return None;
        }
        let key = (pattern, pos);
        if let Some(built) = self.joins.get(&key) {
            return Some(Rc::clone(built));
        }
        let seen = self.visits.entry(key).or_insert(0);
        *seen += 1;
        if *seen < 2 {
            return None;
        }
        let mut table: FastMap<Value, Vec<u32>> = FastMap::default();
        for (i, e) in index.entries.iter().enumerate() {
            if e.arity as usize == arity {
                if let Some(v) = index.args_of(e).get(pos) {
                    table.entry(*v).or_default().push(i as u32);
                }
            }
        }
        let built = Rc::new(table);
        self.joins.insert(key, Rc::clone(&built));
        Some(built)
    }

    #[inline]
    fn resolve(&self, t: &Term) -> Option<Value> {
        match *t {
            Term::Const(v) => Some(v),
            Term::Var(s) => self.vals.get(s as usize).copied().flatten(),
        }
    }

    #[inline]
    fn value(&self, slot: u32) -> Value {
        self.vals
            .get(slot as usize)
            .copied()
            .flatten()
            .unwrap_or(Value::Int(0))
    }

    #[inline]
    fn undo(&mut self, mark: usize) {
        while self.trail.len() > mark {
            if let Some(s) = self.trail.pop() {
                if let Some(x) = self.vals.get_mut(s as usize) {
                    *x = None;
                }
            }
        }
    }

    /// Matches a term against a value, binding a free variable.
    #[inline]
    fn unify(&mut self, t: &Term, v: Value) -> bool {
        match *t {
            Term::Const(c) => c == v,
            Term::Var(s) => match self.vals.get_mut(s as usize) {
                Some(Some(b)) => *b == v,
                Some(x) => {
                    *x = Some(v);
                    self.trail.push(s);
                    true
                }
                None => false,
            },
        }
    }
}

fn eval(e: &Expr, env: &Env) -> Option<Value> {
    match e {
        Expr::Term(t) => env.resolve(t),
        Expr::Neg(a) => match eval(a, env)? {
            Value::Int(i) => Some(i.checked_neg().map_or(Value::Real(-(i as f64)), Value::Int)),
            Value::Real(r) => Some(Value::Real(-r)),
            _ => None,
        },
        Expr::Bin(op, a, b) => {
            let (x, y) = (eval(a, env)?, eval(b, env)?);
            if let (Value::Int(i), Value::Int(j), false) = (x, y, matches!(op, ArOp::Div)) {
                let exact = match op {
                    ArOp::Add => i.checked_add(j),
                    ArOp::Sub => i.checked_sub(j),
                    _ => i.checked_mul(j),
                };
                if let Some(r) = exact {
                    return Some(Value::Int(r));
                }
            }
            let (p, q) = (x.as_f64()?, y.as_f64()?);
            Some(Value::Real(match op {
                ArOp::Add => p + q,
                ArOp::Sub => p - q,
                ArOp::Mul => p * q,
                ArOp::Div if q == 0.0 => return None,
                ArOp::Div => p / q,
            }))
        }
    }
}

fn compare(op: CmpOp, x: Value, y: Value) -> bool {
    use std::cmp::Ordering::*;
    let ord = match (x, y) {
        (Value::Int(i), Value::Int(j)) => Some(i.cmp(&j)),
        _ => match (x.as_f64(), y.as_f64()) {
            (Some(p), Some(q)) => p.partial_cmp(&q),
            _ => {
                return match op {
                    CmpOp::Eq => x == y,
                    CmpOp::Ne => x != y,
                    _ => false,
                }
            }
        },
    };
    match (op, ord) {
        (_, None) => op == CmpOp::Ne,
        (CmpOp::Lt, Some(o)) => o == Less,
        (CmpOp::Le, Some(o)) => o != Greater,
        (CmpOp::Gt, Some(o)) => o == Greater,
        (CmpOp::Ge, Some(o)) => o != Less,
        (CmpOp::Eq, Some(o)) => o == Equal,
        (CmpOp::Ne, Some(o)) => o != Equal,
    }
}

/// The continuation of a solve: called with every solution; returns false to stop.
type Cont<'k> = dyn FnMut(&mut Env) -> bool + 'k;

fn solve(db: &FactBase, goals: &[Goal], env: &mut Env, k: &mut Cont<'_>) -> bool {
    let Some((goal, rest)) = goals.split_first() else {
        return k(env);
    };
    match goal {
        Goal::Pattern { pred, args } => {
            let Some(index) = db.preds.get(pred) else {
                return true;
            };
            match args.first().and_then(|t| env.resolve(t)) {
                Some(v) => match index.by_first.get(&v) {
                    Some(l) => scan(db, index, l.iter().copied(), &args[1..], 1, rest, env, k),
                    None => true,
                },
                None => {
                    // The first argument is free; a later one bound by an earlier goal is a
                    // join key.
                    let bound = args
                        .iter()
                        .enumerate()
                        .skip(1)
                        .find_map(|(i, t)| env.resolve(t).map(|v| (i, v)));
                    let joined = bound.and_then(|(pos, v)| {
                        let pattern = args.as_ptr() as usize;
                        env.probe(pattern, index, args.len(), pos).map(|t| (t, v))
                    });
                    match joined {
                        Some((table, v)) => match table.get(&v) {
                            Some(l) => scan(db, index, l.iter().copied(), args, 0, rest, env, k),
                            None => true,
                        },
                        None => scan(
                            db,
                            index,
                            0..index.entries.len() as u32,
                            args,
                            0,
                            rest,
                            env,
                            k,
                        ),
                    }
                }
            }
        }
        Goal::Compare { op, a, b } => match (eval(a, env), eval(b, env)) {
            (Some(x), Some(y)) if compare(*op, x, y) => solve(db, rest, env, k),
            _ => true,
        },
        Goal::Bind { slot, expr } => {
            let Some(v) = eval(expr, env) else {
                return true;
            };
            let mark = env.trail.len();
            let go = if env.unify(&Term::Var(*slot), v) {
                solve(db, rest, env, k)
            } else {
                true
            };
            env.undo(mark);
            go
        }
        Goal::Not(body) => {
            if exists(db, body, env) {
                true
            } else {
                solve(db, rest, env, k)
            }
        }
        Goal::Or(branches) => {
            for branch in branches.iter() {
                if !solve(db, branch, env, &mut |e: &mut Env| solve(db, rest, e, k)) {
                    return false;
                }
            }
            true
        }
        Goal::Count { target, body } => {
            let mut n: i64 = 0;
            solve(db, body, env, &mut |_: &mut Env| {
                n += 1;
                true
            });
            let mark = env.trail.len();
            let go = if env.unify(target, Value::Int(n)) {
                solve(db, rest, env, k)
            } else {
                true
            };
            env.undo(mark);
            go
        }
        Goal::Fail => true,
    }
}

/// Tries each entry at `positions` against `args` (the pattern's arguments from `skip` on; the
/// ones before are known to match).
#[allow(clippy::too_many_arguments)]
#[inline]
fn scan(
    db: &FactBase,
    index: &PredIndex,
    positions: impl Iterator<Item = u32>,
    args: &[Term],
    skip: usize,
    rest: &[Goal],
    env: &mut Env,
    k: &mut Cont<'_>,
) -> bool {
    let arity = args.len() + skip;
    for pos in positions {
        let Some(e) = index.entries.get(pos as usize) else {
            continue;
        };
        if e.arity as usize != arity || !e.live(env.now) {
            continue;
        }
        let values = index.args_of(e).get(skip..).unwrap_or(&[]);
        let mark = env.trail.len();
        let matched = args
            .iter()
            .zip(values.iter())
            .all(|(t, v)| env.unify(t, *v));
        if matched && !solve(db, rest, env, k) {
            env.undo(mark);
            return false;
        }
        env.undo(mark);
    }
    true
}

fn exists(db: &FactBase, goals: &[Goal], env: &mut Env) -> bool {
    let mut found = false;
    solve(db, goals, env, &mut |_: &mut Env| {
        found = true;
        false
    });
    found
}

impl Query {
    /// Compiles query text; `filename` names it in errors.
    pub fn compile(text: &str, filename: &str) -> Result<Query, FactError> {
        let (sources, forms) = read_forms(text, filename)?;
        Query::compile_forms(&forms, &sources, text)
    }

    /// Compiles forms already read (a query inside a task schema, say), naming positions
    /// through `sources`; several forms are their conjunction. `text` is kept for printing.
    pub fn compile_forms(
        forms: &[Sexp],
        sources: &SourceMap,
        text: &str,
    ) -> Result<Query, FactError> {
        if forms.is_empty() {
            return Err(FactError::BadForm(at(
                sources,
                Span::default(),
                "expected a query, found nothing",
            )));
        }
        let mut c = Compiler::new(sources);
        let mut bound = Vec::new();
        let goals = c.conjunction(forms, &mut bound)?;
        c.finish(&bound)?;
        // Variables in order of first appearance in the text (comparisons are read first).
        let spans = c.first_span.clone();
        c.order.sort_by_key(|&s| spans[s as usize].start);
        let names: Vec<String> = c
            .order
            .iter()
            .map(|&s| c.slot_names[s as usize].trim_start_matches('?').to_string())
            .collect();
        Ok(Query {
            goals: goals.into_boxed_slice(),
            slots: c.slot_names.len(),
            names: names.into(),
            out: c.order.clone().into_boxed_slice(),
            text: text.to_string(),
        })
    }

    /// The text it was compiled from.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The variables every solution binds, in order of first appearance, without `?`.
    pub fn variables(&self) -> &[String] {
        &self.names
    }

    /// Calls `f` with each solution's values (in the order of [`Query::variables`]) until it
    /// returns false.
    pub fn for_each(&self, db: &FactBase, now: f64, mut f: impl FnMut(&[Value]) -> bool) {
        let mut env = Env::new(self.slots, now);
        let mut row = Vec::with_capacity(self.out.len());
        solve(db, &self.goals, &mut env, &mut |e: &mut Env| {
            row.clear();
            row.extend(self.out.iter().map(|&s| e.value(s)));
            f(&row)
        });
    }

    /// Every solution at `now`.
    pub fn solutions(&self, db: &FactBase, now: f64) -> Solutions {
        let mut env = Env::new(self.slots, now);
        let mut values = Vec::new();
        let mut rows = 0;
        solve(db, &self.goals, &mut env, &mut |e: &mut Env| {
            values.extend(self.out.iter().map(|&s| e.value(s)));
            rows += 1;
            true
        });
        Solutions {
            width: self.out.len(),
            rows,
            values,
            names: self.names.clone(),
        }
    }

    /// Whether the query has a solution at `now` (stops at the first).
    pub fn holds(&self, db: &FactBase, now: f64) -> bool {
        let mut env = Env::new(self.slots, now);
        exists(db, &self.goals, &mut env)
    }

    /// The first solution, if any.
    pub fn first(&self, db: &FactBase, now: f64) -> Option<Vec<Value>> {
        let mut out = None;
        self.for_each(db, now, |row| {
            out = Some(row.to_vec());
            false
        });
        out
    }

    /// Number of solutions.
    pub fn count(&self, db: &FactBase, now: f64) -> usize {
        let mut n = 0;
        self.for_each(db, now, |_| {
            n += 1;
            true
        });
        n
    }

    /// A solution printed as `?x=1 ?y=foo`.
    pub fn format_row(&self, row: &[Value]) -> String {
        let mut out = String::new();
        for (i, (name, v)) in self.names.iter().zip(row).enumerate() {
            if i > 0 {
                out.push(' ');
            }
            let _ = write!(out, "?{name}={v}");
        }
        out
    }
}

/// A comparison or `bind`, waiting for the variables it reads.
struct Pending {
    goal: Goal,
    needs: Vec<u32>,
    binds: Option<u32>,
    span: Span,
}

struct Compiler<'a> {
    sources: &'a SourceMap,
    ids: HashMap<String, u32>,
    slot_names: Vec<String>,
    first_span: Vec<Span>,
    exposed: Vec<bool>,
    order: Vec<u32>,
    depth: usize,
    inner: Vec<(u32, Span)>,
    locals: Vec<(u32, Span)>,
    goals: usize,
}

const QUERY_EXPECTED: &str = "a query: a pattern such as `(at robot ?place)`, or `(and ...)`, `(or ...)`, `(not ...)`, a comparison, `(bind ...)`, `(count ...)`";

impl<'a> Compiler<'a> {
    fn new(sources: &'a SourceMap) -> Compiler<'a> {
        Compiler {
            sources,
            ids: HashMap::new(),
            slot_names: Vec::new(),
            first_span: Vec::new(),
            exposed: Vec::new(),
            order: Vec::new(),
            depth: 0,
            inner: Vec::new(),
            locals: Vec::new(),
            goals: 0,
        }
    }

    fn bad(&self, span: Span, expected: &str, found: &Sexp) -> FactError {
        FactError::BadForm(at(
            self.sources,
            span,
            format!("expected {expected}, found {}", found.describe()),
        ))
    }

    fn new_slot(&mut self, name: &str, span: Span) -> u32 {
        let slot = self.slot_names.len() as u32;
        self.slot_names.push(name.to_string());
        self.first_span.push(span);
        self.exposed.push(false);
        slot
    }

    fn var(&mut self, name: &str, span: Span) -> u32 {
        if name == "_" || name == "?_" || name == "?" {
            return self.new_slot("_", span);
        }
        let slot = match self.ids.get(name) {
            Some(&s) => s,
            None => {
                let s = self.new_slot(name, span);
                self.ids.insert(name.to_string(), s);
                s
            }
        };
        if self.depth == 0 {
            if !self.exposed[slot as usize] {
                self.exposed[slot as usize] = true;
                self.order.push(slot);
            }
            let first = &mut self.first_span[slot as usize];
            if span.start < first.start {
                *first = span;
            }
        } else {
            self.inner.push((slot, span));
        }
        slot
    }

    fn is_anonymous(&self, slot: u32) -> bool {
        self.slot_names[slot as usize] == "_"
    }

    fn unbound(&self, span: Span, message: String) -> FactError {
        FactError::Unbound(at(self.sources, span, message))
    }

    fn finish(&self, bound: &[bool]) -> Result<(), FactError> {
        for &(slot, span) in &self.locals {
            if self.exposed[slot as usize] {
                let name = &self.slot_names[slot as usize];
                return Err(self.unbound(span, format!(
                    "expected `{name}` to be bound before this `(not ...)` or `(count ...)`: nothing binds it yet, and it is used outside too; move the goal that binds it before, or use `?_`"
                )));
            }
        }
        for &slot in &self.order {
            if !bound.get(slot as usize).copied().unwrap_or(false) {
                let name = &self.slot_names[slot as usize];
                return Err(self.unbound(
                    self.first_span[slot as usize],
                    format!("expected `{name}` to be bound in every solution, but only some branches of an `(or ...)` bind it"),
                ));
            }
        }
        Ok(())
    }

    /// Compiles the conjunction of `forms`, given the variables bound before it; on return
    /// `bound` holds those bound after.
    fn conjunction(
        &mut self,
        forms: &[Sexp],
        bound: &mut Vec<bool>,
    ) -> Result<Vec<Goal>, FactError> {
        let mut flat: Vec<&Sexp> = Vec::new();
        let mut stack: Vec<&Sexp> = forms.iter().rev().collect();
        while let Some(f) = stack.pop() {
            match f.head() {
                Some("and") => stack.extend(f.as_list().unwrap_or(&[])[1..].iter().rev()),
                Some("true") if f.as_list().is_some_and(|l| l.len() == 1) => {}
                _ => flat.push(f),
            }
        }
        // Comparisons and binds first, so they can run before the patterns written above them.
        let mut pending: Vec<Pending> = Vec::new();
        let mut generators: Vec<&Sexp> = Vec::new();
        for f in flat {
            self.goals += 1;
            if self.goals > MAX_GOALS {
                return Err(FactError::BadForm(at(
                    self.sources,
                    f.span,
                    format!("expected at most {MAX_GOALS} goals in one query; split it"),
                )));
            }
            match self.filter(f)? {
                Some(p) => pending.push(p),
                None => generators.push(f),
            }
        }
        let mut goals = Vec::new();
        self.flush(&mut pending, bound, &mut goals);
        for f in generators {
            let g = self.generator(f, bound)?;
            goals.push(g);
            self.flush(&mut pending, bound, &mut goals);
        }
        if let Some(p) = pending.first() {
            let missing = p
                .needs
                .iter()
                .find(|&&s| !bound.get(s as usize).copied().unwrap_or(false))
                .map(|&s| self.slot_names[s as usize].clone())
                .unwrap_or_default();
            return Err(self.unbound(p.span, format!(
                "expected `{missing}` to be bound by a pattern of this conjunction, but nothing binds it"
            )));
        }
        Ok(goals)
    }

    fn flush(&self, pending: &mut Vec<Pending>, bound: &mut Vec<bool>, goals: &mut Vec<Goal>) {
        loop {
            let ready = pending.iter().position(|p| {
                p.needs
                    .iter()
                    .all(|&s| bound.get(s as usize).copied().unwrap_or(false))
            });
            let Some(i) = ready else { return };
            let p = pending.remove(i);
            if let Some(s) = p.binds {
                mark(bound, s);
            }
            goals.push(p.goal);
        }
    }

    /// A comparison or bind, or None for a form that generates bindings.
    fn filter(&mut self, form: &Sexp) -> Result<Option<Pending>, FactError> {
        let Some(head) = form.head() else {
            return Ok(None);
        };
        let items = form.as_list().unwrap_or(&[]);
        let op = match head {
            "<" => CmpOp::Lt,
            "<=" => CmpOp::Le,
            ">" => CmpOp::Gt,
            ">=" => CmpOp::Ge,
            "=" => CmpOp::Eq,
            "/=" => CmpOp::Ne,
            "bind" => {
                let [_, target, expr] = items else {
                    return Err(self.arity(form, "`(bind ?x expr)`"));
                };
                let slot = match target.as_symbol() {
                    Some(s) if is_variable(s) => self.var(s, target.span),
                    _ => return Err(self.bad(target.span, "a variable to bind", target)),
                };
                let mut needs = Vec::new();
                let expr = self.expr(expr, false, &mut needs)?;
                return Ok(Some(Pending {
                    goal: Goal::Bind { slot, expr },
                    needs,
                    binds: Some(slot),
                    span: form.span,
                }));
            }
            _ => return Ok(None),
        };
        let [_, a, b] = items else {
            return Err(self.arity(form, &format!("`({head} a b)`, two arguments")));
        };
        let numeric = !matches!(op, CmpOp::Eq | CmpOp::Ne);
        let mut needs = Vec::new();
        let a = self.expr(a, numeric, &mut needs)?;
        let b = self.expr(b, numeric, &mut needs)?;
        Ok(Some(Pending {
            goal: Goal::Compare { op, a, b },
            needs,
            binds: None,
            span: form.span,
        }))
    }

    fn arity(&self, form: &Sexp, expected: &str) -> FactError {
        let n = form.as_list().map_or(0, |l| l.len().saturating_sub(1));
        FactError::BadForm(at(
            self.sources,
            form.span,
            format!("expected {expected}, found {n} argument(s)"),
        ))
    }

    fn expr(&mut self, e: &Sexp, numeric: bool, needs: &mut Vec<u32>) -> Result<Expr, FactError> {
        let number_expected = "a number, a variable or an arithmetic form `(+ - * / ...)`";
        match &e.kind {
            SexpKind::Int(i) => Ok(Expr::Term(Term::Const(Value::Int(*i)))),
            SexpKind::Float(r) => Ok(Expr::Term(Term::Const(Value::Real(*r)))),
            SexpKind::Symbol(s) if is_variable(s) => {
                let slot = self.var(s, e.span);
                if self.is_anonymous(slot) {
                    return Err(self.unbound(
                        e.span,
                        "expected a named variable: an anonymous one is never bound".into(),
                    ));
                }
                needs.push(slot);
                Ok(Expr::Term(Term::Var(slot)))
            }
            SexpKind::Symbol(s) if !numeric => Ok(Expr::Term(Term::Const(Value::Sym(intern(s))))),
            SexpKind::Str(s) if !numeric => Ok(Expr::Term(Term::Const(Value::Str(intern(s))))),
            SexpKind::List(items) => {
                let op = match e.head() {
                    Some("+") => ArOp::Add,
                    Some("-") => ArOp::Sub,
                    Some("*") => ArOp::Mul,
                    Some("/") => ArOp::Div,
                    _ => return Err(self.bad(e.span, number_expected, e)),
                };
                let args = &items[1..];
                let mut parts = Vec::with_capacity(args.len());
                for a in args {
                    parts.push(self.expr(a, true, needs)?);
                }
                let mut parts = parts.into_iter();
                match (op, args.len()) {
                    (ArOp::Sub, 1) => Ok(Expr::Neg(Box::new(
                        parts
                            .next()
                            .unwrap_or(Expr::Term(Term::Const(Value::Int(0)))),
                    ))),
                    (ArOp::Sub | ArOp::Div, 2) | (ArOp::Add | ArOp::Mul, 2..) => {
                        let mut acc = match parts.next() {
                            Some(p) => p,
                            None => return Err(self.arity(e, "two or more arguments")),
                        };
                        for p in parts {
                            acc = Expr::Bin(op, Box::new(acc), Box::new(p));
                        }
                        Ok(acc)
                    }
                    (ArOp::Sub, _) => Err(self.arity(e, "`(- a b)` or `(- a)`")),
                    (ArOp::Div, _) => Err(self.arity(e, "`(/ a b)`")),
                    _ => Err(self.arity(e, "two or more arguments")),
                }
            }
            _ => Err(self.bad(
                e.span,
                if numeric {
                    number_expected
                } else {
                    "a term or an arithmetic form"
                },
                e,
            )),
        }
    }

    fn generator(&mut self, form: &Sexp, bound: &mut Vec<bool>) -> Result<Goal, FactError> {
        let items = form.as_list().unwrap_or(&[]);
        match form.head() {
            Some("or") => {
                let mut branches = Vec::new();
                let mut after: Option<Vec<bool>> = None;
                for branch in &items[1..] {
                    let mut b = bound.clone();
                    let goals = self.conjunction(std::slice::from_ref(branch), &mut b)?;
                    after = Some(match after {
                        None => b,
                        Some(a) => (0..a.len().max(b.len()))
                            .map(|i| {
                                a.get(i).copied().unwrap_or(false)
                                    && b.get(i).copied().unwrap_or(false)
                            })
                            .collect(),
                    });
                    branches.push(goals.into_boxed_slice());
                }
                match after {
                    Some(a) => *bound = a,
                    None => return Ok(Goal::Fail),
                }
                Ok(Goal::Or(branches.into_boxed_slice()))
            }
            Some("not") => {
                if items.len() < 2 {
                    return Err(self.arity(form, "`(not q ...)`, at least one query"));
                }
                Ok(Goal::Not(
                    self.local(&items[1..], bound)?.into_boxed_slice(),
                ))
            }
            Some("count") => {
                if items.len() < 3 {
                    return Err(self.arity(
                        form,
                        "`(count ?n q ...)`, a variable and at least one query",
                    ));
                }
                let t = &items[1];
                let target = match &t.kind {
                    SexpKind::Symbol(s) if is_variable(s) => Term::Var(self.var(s, t.span)),
                    SexpKind::Int(i) => Term::Const(Value::Int(*i)),
                    _ => return Err(self.bad(t.span, "a variable or an integer to count into", t)),
                };
                let body = self.local(&items[2..], bound)?.into_boxed_slice();
                if let Term::Var(s) = target {
                    mark(bound, s);
                }
                Ok(Goal::Count { target, body })
            }
            Some("false") if items.len() == 1 => Ok(Goal::Fail),
            Some(w @ ("true" | "false")) => {
                Err(self.arity(form, &format!("`({w})` with no arguments")))
            }
            _ => {
                let g = self.pattern(form)?;
                if let Goal::Pattern { args, .. } = &g {
                    for t in args.iter() {
                        if let Term::Var(s) = t {
                            mark(bound, *s);
                        }
                    }
                }
                Ok(g)
            }
        }
    }

    /// The body of a `not` or `count`: its own scope for variables not bound before it.
    fn local(&mut self, forms: &[Sexp], bound: &[bool]) -> Result<Vec<Goal>, FactError> {
        let start = self.inner.len();
        self.depth += 1;
        let mut b = bound.to_vec();
        let goals = self.conjunction(forms, &mut b);
        self.depth -= 1;
        let goals = goals?;
        for i in start..self.inner.len() {
            let (slot, span) = self.inner[i];
            if !bound.get(slot as usize).copied().unwrap_or(false) {
                self.locals.push((slot, span));
            }
        }
        if self.depth == 0 {
            self.inner.clear();
        }
        Ok(goals)
    }

    fn pattern(&mut self, form: &Sexp) -> Result<Goal, FactError> {
        let Some(items) = form.as_list().filter(|l| !l.is_empty()) else {
            return Err(self.bad(form.span, QUERY_EXPECTED, form));
        };
        let head = &items[0];
        let pred = match head.as_symbol() {
            Some(s) if is_variable(s) => {
                return Err(self.bad(
                    head.span,
                    "a predicate symbol (predicates cannot be variables)",
                    head,
                ))
            }
            Some(s) if RESERVED.contains(&s) => {
                return Err(self.bad(form.span, QUERY_EXPECTED, form))
            }
            Some(s) => intern(s),
            None => return Err(self.bad(head.span, "a predicate symbol", head)),
        };
        let mut args = Vec::with_capacity(items.len() - 1);
        for a in &items[1..] {
            args.push(match &a.kind {
                SexpKind::Symbol(s) if is_variable(s) => Term::Var(self.var(s, a.span)),
                SexpKind::Symbol(s) => Term::Const(Value::Sym(intern(s))),
                SexpKind::Int(i) => Term::Const(Value::Int(*i)),
                SexpKind::Float(r) => Term::Const(Value::Real(*r)),
                SexpKind::Str(s) => Term::Const(Value::Str(intern(s))),
                _ => {
                    return Err(self.bad(
                        a.span,
                        "a symbol, number, string or variable (facts hold atoms)",
                        a,
                    ))
                }
            });
        }
        Ok(Goal::Pattern {
            pred,
            args: args.into_boxed_slice(),
        })
    }
}

fn mark(bound: &mut Vec<bool>, slot: u32) {
    let i = slot as usize;
    if bound.len() <= i {
        bound.resize(i + 1, false);
    }
    bound[i] = true;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn db(text: &str) -> FactBase {
        let mut db = FactBase::new();
        db.assert_text(text, "<facts>", 0.0, None).unwrap();
        db
    }

    fn rows(db: &FactBase, q: &str) -> Vec<String> {
        let q = Query::compile(q, "<q>").unwrap();
        q.solutions(db, 0.0)
            .iter()
            .map(|r| q.format_row(r))
            .collect()
    }

    fn err(q: &str) -> FactError {
        Query::compile(q, "q.lisp").unwrap_err()
    }

    const WORLD: &str = "(at robot home) (at box hall) (at ball home)
        (rock-count blue 5) (rock-count red 2) (rock-count green 7)
        (door hall home) (door home kitchen) (name robot \"Toto\") (temp 21.5)";

    #[test]
    fn patterns_and_joins() {
        let d = db(WORLD);
        assert_eq!(rows(&d, "(at ?x home)"), ["?x=robot", "?x=ball"]);
        assert_eq!(
            rows(&d, "(and (at ?x ?p) (door ?p ?q))"),
            [
                "?x=robot ?p=home ?q=kitchen",
                "?x=box ?p=hall ?q=home",
                "?x=ball ?p=home ?q=kitchen"
            ]
        );
        assert_eq!(rows(&d, "(at ?x ?x)"), Vec::<String>::new());
        assert_eq!(rows(&d, "(at _ ?p)"), ["?p=home", "?p=hall", "?p=home"]);
        assert_eq!(rows(&d, "(name robot ?n)"), ["?n=\"Toto\""]);
        assert_eq!(rows(&d, "(at robot home)"), [""]);
        assert_eq!(rows(&d, "(at robot)"), Vec::<String>::new());
        assert_eq!(rows(&d, "(unknown-predicate ?x)"), Vec::<String>::new());
    }

    #[test]
    fn comparisons_arithmetic_bind_count() {
        let d = db(WORLD);
        assert_eq!(
            rows(&d, "(and (> ?n 3) (rock-count ?c ?n))"),
            ["?n=5 ?c=blue", "?n=7 ?c=green"]
        );
        assert_eq!(
            rows(&d, "(and (rock-count ?c ?n) (< (+ ?n 1) 4))"),
            ["?c=red ?n=2"]
        );
        assert_eq!(
            rows(&d, "(and (rock-count ?c ?n) (= (* ?n 2) 14.0))"),
            ["?c=green ?n=7"]
        );
        assert_eq!(
            rows(&d, "(and (rock-count ?c ?n) (/= ?c blue) (>= ?n 7))"),
            ["?c=green ?n=7"]
        );
        assert_eq!(
            rows(&d, "(and (temp ?t) (bind ?f (+ (* ?t 1.8) 32)))"),
            ["?t=21.5 ?f=70.7"]
        );
        assert_eq!(
            rows(&d, "(and (rock-count blue ?n) (bind ?m (/ ?n 2)))"),
            ["?n=5 ?m=2.5"]
        );
        assert_eq!(
            rows(&d, "(and (rock-count blue ?n) (bind ?m (- ?n)))"),
            ["?n=5 ?m=-5"]
        );
        assert_eq!(
            rows(&d, "(and (rock-count red ?n) (< (/ ?n 0) 1))"),
            Vec::<String>::new()
        );
        assert_eq!(rows(&d, "(count ?k (at ?_ home))"), ["?k=2"]);
        assert_eq!(
            rows(&d, "(and (at ?x ?p) (count 2 (at ?y ?p)))"),
            ["?x=robot ?p=home", "?x=ball ?p=home"]
        );
        assert_eq!(
            rows(&d, "(and (name ?x ?n) (< ?n 3))"),
            Vec::<String>::new()
        );
        assert_eq!(rows(&d, "(and (true) (false))"), Vec::<String>::new());
        assert_eq!(rows(&d, "(true)"), [""]);
    }

    #[test]
    fn negation_and_disjunction() {
        let d = db(WORLD);
        assert_eq!(
            rows(&d, "(and (at ?x ?p) (not (door ?p kitchen)))"),
            ["?x=box ?p=hall"]
        );
        assert_eq!(rows(&d, "(not (at ?_ kitchen))"), [""]);
        assert_eq!(
            rows(&d, "(and (at ?x ?p) (not (at ?y ?p) (/= ?y ?x)))"),
            ["?x=box ?p=hall"]
        );
        assert_eq!(
            rows(&d, "(or (at ?x hall) (rock-count ?x 2))"),
            ["?x=box", "?x=red"]
        );
        assert_eq!(
            rows(&d, "(and (or (at ?x hall) (at ?x home)) (at ?x ?p))"),
            ["?x=box ?p=hall", "?x=robot ?p=home", "?x=ball ?p=home"]
        );
        assert_eq!(rows(&d, "(or)"), Vec::<String>::new());
    }

    #[test]
    fn lifetimes_and_refresh() {
        let mut d = FactBase::new();
        d.assert_text("(seen door-1)", "<f>", 1.0, Some(2.0))
            .unwrap();
        let q = Query::compile("(seen ?d)", "<q>").unwrap();
        assert!(q.holds(&d, 3.0));
        assert!(!q.holds(&d, 3.5));
        d.assert_text("(seen door-1)", "<f>", 3.0, Some(2.0))
            .unwrap();
        assert!(q.holds(&d, 4.5));
        assert_eq!(q.count(&d, 4.5), 1);
        assert_eq!(q.first(&d, 4.5).unwrap(), vec![Value::sym("door-1")]);
        assert!(q.first(&d, 6.0).is_none());
    }

    #[test]
    fn errors_name_line_column_and_what_was_expected() {
        let e = err("(and (at ?x ?p)\n     (< ?y 3))");
        assert_eq!(e.code(), "unbound_variable");
        let l = e.location().unwrap();
        assert_eq!((l.filename.as_str(), l.line, l.column), ("q.lisp", 2, 6));
        assert!(l.message.contains("?y"), "{}", l.message);
        let e = err("(and (at ?x ?p) (< ?x foo))");
        assert_eq!(e.code(), "bad_form");
        assert_eq!(e.location().unwrap().column, 23);
        assert!(e.message().contains("expected a number"));
        assert_eq!(
            err("(and (not (at ?x home)) (at ?x ?p))").code(),
            "unbound_variable"
        );
        assert_eq!(
            err("(or (at ?x home) (at ?y home))").code(),
            "unbound_variable"
        );
        assert_eq!(err("(< 1 2 3)").code(), "bad_form");
        assert_eq!(err("(?p robot)").code(), "bad_form");
        assert_eq!(err("(at (robot) ?x)").code(), "bad_form");
        assert_eq!(err("(and (at ?x").code(), "syntax");
        assert_eq!(err("").code(), "bad_form");
        assert_eq!(err("foo").code(), "bad_form");
        assert_eq!(err("(bind 3 4)").code(), "bad_form");
        assert_eq!(err("(count ?n)").code(), "bad_form");
        assert_eq!(err("(and (at ?x ?_) (< ?_ 2))").code(), "unbound_variable");
        assert_eq!(err("(true 1)").code(), "bad_form");
        let long = format!("(and {})", "(at ?x ?y) ".repeat(MAX_GOALS + 1));
        assert!(err(&long).message().contains("at most"));
        let fine = format!(
            "(and {})",
            "(at ?x ?y) (not (at ?y ?x)) ".repeat(MAX_GOALS / 3)
        );
        let d = db("(at a b) (at b c)");
        assert_eq!(
            rows(&d, &fine).len(),
            2,
            "the deepest query runs on a test thread's stack"
        );
    }

    #[test]
    fn comparisons_run_as_soon_as_bound() {
        let q = Query::compile("(and (at ?x ?p) (door ?p ?q) (/= ?x box))", "<q>").unwrap();
        assert!(matches!(q.goals[1], Goal::Compare { .. }), "{:?}", q.goals);
        let q = Query::compile("(and (< ?n 3) (rock-count ?c ?n))", "<q>").unwrap();
        assert!(matches!(q.goals[1], Goal::Compare { .. }));
        assert_eq!(q.variables(), ["n", "c"]);
    }

    #[test]
    fn deep_random_queries_never_panic() {
        let d = db(WORLD);
        for text in [
            "(and (at ?x ?p) (or (door ?p ?q) (and (bind ?q ?p))) (not (rock-count ?x ?_)))",
            "(count ?n (count ?m (at ?_ ?_)))",
            "(and (rock-count ?c ?n) (bind ?n 5))",
            "(and (rock-count ?c ?n) (= ?c \"blue\"))",
            "(and (at ?x ?p) (= ?p home) (bind ?y (* 9223372036854775807 2)))",
        ] {
            let q = Query::compile(text, "<q>").unwrap();
            let _ = q.solutions(&d, 0.0);
        }
        assert_eq!(
            rows(&d, "(and (rock-count ?c ?n) (bind ?n 5))"),
            ["?c=blue ?n=5"]
        );
    }

    #[test]
    fn hash_joins_give_the_nested_loops_answers_in_their_order() {
        // p(i, i mod 7) and q(i mod 5, i mod 7): joined on the second argument, which no
        // first-argument index can serve.
        let mut text = String::new();
        for i in 0..300 {
            text.push_str(&format!(
                "(p n{i} k{}) (q m{} k{}) ",
                i % 7,
                i % 5,
                (i * 3) % 7
            ));
        }
        let db = db(&text);
        let got = rows(&db, "(and (p ?x ?y) (q ?z ?y))");
        let p: Vec<(usize, usize)> = (0..300).map(|i| (i, i % 7)).collect();
        // Asserting a fact twice keeps it once, where it was first asserted.
        let mut q: Vec<(usize, usize)> = Vec::new();
        for i in 0..300 {
            if !q.contains(&(i % 5, (i * 3) % 7)) {
                q.push((i % 5, (i * 3) % 7));
            }
        }
        let mut naive = Vec::new();
        for (x, y) in &p {
            for (z, y2) in &q {
                if y == y2 {
                    naive.push(format!("?x=n{x} ?y=k{y} ?z=m{z}"));
                }
            }
        }
        assert_eq!(got.len(), naive.len());
        assert_eq!(got, naive);
    }
}

#[cfg(test)]
mod forms_tests {
    use super::*;

    #[test]
    fn queries_inside_other_files_keep_their_positions() {
        let mut sources = SourceMap::default();
        let text = "(task go\n  :when (and (at robot ?p) (< ?q 1)))";
        let file = sources.add("go.schema", text);
        let forms = alfa::reader::read(file, text).unwrap();
        let when = &forms[0].as_list().unwrap()[3];
        let e = Query::compile_forms(std::slice::from_ref(when), &sources, "").unwrap_err();
        let l = e.location().unwrap();
        assert_eq!(
            (l.filename.as_str(), l.line, l.column),
            ("go.schema", 2, 28)
        );
        assert_eq!(l.span.start as usize, text.find("(< ?q").unwrap());
    }
}
