//! The fact base: ground facts with time stamps and lifetimes, indexed by predicate and by
//! (predicate, first argument), kept in insertion order.
//!
//! A fact asserted at time `t` with lifetime `l` is live at `now` while `now <= t + l`; a stale
//! fact never matches a query but stays stored until [`FactBase::expire`] drops it. Asserting a
//! fact that is already stored refreshes its time stamp and lifetime and keeps its place in the
//! order. Retracted facts leave holes that are compacted away once they outnumber the live ones.
//!
//! A query's answer at `now` depends only on the stored facts and on which of them are live, so
//! [`FactBase::generation`] (bumped by every change that can alter some answer) and
//! [`FactBase::next_expiry`] (the next instant a fact goes stale) tell a caller that re-asks the
//! same query whether its answer can have changed, without asking it. [`FactBase::generation_of`]
//! does the same for a query that reads only some predicates, so that a reader of boulders is not
//! sent back to them by every change of the robot's position.

use crate::error::{at, read_forms, FactError};
use crate::query::{parse_pattern, Pattern, RESERVED};
use crate::value::{intern, FastMap, Sym, Value};
use alfa::sexp::{Sexp, SexpKind};
use alfa::source::SourceMap;
use std::collections::BTreeMap;
use std::fmt;

/// One stored fact.
#[derive(Clone, Debug)]
pub struct Fact {
    /// The predicate (the head symbol).
    pub pred: Sym,
    /// The arguments.
    pub args: Box<[Value]>,
    /// The simulated time it was last asserted.
    pub time: f64,
    /// How long it stays live after `time`; `None` for ever.
    pub lifetime: Option<f64>,
    pub(crate) expires: f64,
}

impl Fact {
    /// Whether the fact is live (not stale) at `now`.
    #[inline]
    pub fn live(&self, now: f64) -> bool {
        now <= self.expires
    }
}

impl fmt::Display for Fact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}", self.pred.name())?;
        for a in self.args.iter() {
            write!(f, " {a}")?;
        }
        f.write_str(")")
    }
}

/// One fact as the matcher reads it: where its arguments lie in its predicate's arena, and
/// until when it is live. A removed fact has a NaN expiry, so no time finds it live.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry {
    pub(crate) expires: f64,
    pub(crate) start: u32,
    pub(crate) arity: u32,
    pub(crate) id: u32,
}

impl Entry {
    #[inline]
    pub(crate) fn live(&self, now: f64) -> bool {
        now <= self.expires
    }
}

/// The facts of one predicate, stored together so a scan reads memory in order: the entries
/// in insertion order, their arguments in one arena, and the entries by first argument.
#[derive(Default, Debug, Clone)]
pub(crate) struct PredIndex {
    pub(crate) entries: Vec<Entry>,
    pub(crate) args: Vec<Value>,
    pub(crate) by_first: FastMap<Value, Vec<u32>>,
    /// The base's generation at this predicate's last change.
    pub(crate) changed: u64,
}

impl PredIndex {
    /// The arguments of an entry.
    #[inline]
    pub(crate) fn args_of(&self, e: &Entry) -> &[Value] {
        self.args
            .get(e.start as usize..(e.start + e.arity) as usize)
            .unwrap_or(&[])
    }
}

/// Where a stored fact lives: in the global order, and as an entry of its predicate.
#[derive(Clone, Debug)]
struct Stored {
    fact: Fact,
    pos: u32,
}

/// The database.
#[derive(Default, Debug, Clone)]
pub struct FactBase {
    facts: Vec<Option<Stored>>,
    live: usize,
    lookup: FastMap<(Sym, Box<[Value]>), u32>,
    pub(crate) preds: FastMap<Sym, PredIndex>,
    generation: u64,
    /// The generation of the last `clear`: what [`FactBase::generation_of`] says for a
    /// predicate with no index (no fact stored).
    cleared: u64,
    /// The finite expiries of the stored facts (key: [`expiry_key`]), with how many share each.
    expiries: BTreeMap<u64, u32>,
}

/// A finite expiry as a key whose unsigned order is the numbers' order (-0 read as 0).
fn expiry_key(expires: f64) -> u64 {
    let bits = (expires + 0.0).to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    }
}

fn key_expiry(key: u64) -> f64 {
    f64::from_bits(if key >> 63 == 1 {
        key & !(1 << 63)
    } else {
        !key
    })
}

fn expiry(time: f64, lifetime: Option<f64>) -> f64 {
    match lifetime {
        Some(l) => time + l,
        None => f64::INFINITY,
    }
}

impl FactBase {
    /// An empty database.
    pub fn new() -> FactBase {
        FactBase::default()
    }

    /// Number of stored facts, stale ones included.
    pub fn len(&self) -> usize {
        self.live
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// Drops every fact.
    pub fn clear(&mut self) {
        let generation = self.generation + 1;
        *self = FactBase::default();
        self.generation = generation;
        self.cleared = generation;
    }

    /// A number that changes whenever a change of the stored facts can alter the answer of some
    /// query at some time: a new fact, a refresh that moves a fact's expiry, a removal. While it
    /// stays the same, a query's answer changes only when time passes a [`next_expiry`].
    ///
    /// [`next_expiry`]: FactBase::next_expiry
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// A number that changes whenever a change of the stored facts of one of `preds` can alter
    /// the answer of a query that reads only those predicates (the largest of their last
    /// changes' [`generation`]s): while it stays the same, such a query's answer changes only
    /// when time passes a [`next_expiry`]. Changes of other predicates leave it as it is.
    ///
    /// [`generation`]: FactBase::generation
    /// [`next_expiry`]: FactBase::next_expiry
    pub fn generation_of(&self, preds: &[Sym]) -> u64 {
        preds
            .iter()
            .map(|p| self.preds.get(p).map_or(self.cleared, |i| i.changed))
            .fold(self.cleared, u64::max)
    }

    /// The earliest expiry at or after `now` of a stored fact (infinity when none will expire):
    /// with no change of [`generation`], every query has at each time in `now..=next_expiry(now)`
    /// the answer it has at `now`.
    ///
    /// [`generation`]: FactBase::generation
    pub fn next_expiry(&self, now: f64) -> f64 {
        if now.is_nan() {
            return f64::NEG_INFINITY;
        }
        self.expiries
            .range(expiry_key(now)..)
            .next()
            .map_or(f64::INFINITY, |(&k, _)| key_expiry(k))
    }

    fn add_expiry(&mut self, expires: f64) {
        if expires.is_finite() {
            *self.expiries.entry(expiry_key(expires)).or_default() += 1;
        }
    }

    fn drop_expiry(&mut self, expires: f64) {
        if !expires.is_finite() {
            return;
        }
        let key = expiry_key(expires);
        if let Some(n) = self.expiries.get_mut(&key) {
            *n -= 1;
            if *n == 0 {
                self.expiries.remove(&key);
            }
        }
    }

    /// Asserts `pred(args...)` at `time`; returns true when the fact is new, false when an
    /// existing one was refreshed. A reserved predicate is refused.
    pub fn assert(
        &mut self,
        pred: Sym,
        args: Vec<Value>,
        time: f64,
        lifetime: Option<f64>,
    ) -> Result<bool, FactError> {
        let name = pred.name();
        if RESERVED.contains(&&*name) {
            return Err(FactError::BadTerm(format!(
                "`{name}` is a word of the query language and cannot be a fact's predicate"
            )));
        }
        if lifetime.is_some_and(|l| l.is_nan() || l < 0.0) || !time.is_finite() {
            return Err(FactError::BadTerm(
                "a time stamp must be a finite number and a lifetime a number >= 0".into(),
            ));
        }
        if args.len() >= u32::MAX as usize {
            return Err(FactError::BadTerm("a fact has too many arguments".into()));
        }
        Ok(self.assert_unchecked(pred, args.into_boxed_slice(), time, lifetime))
    }

    fn assert_unchecked(
        &mut self,
        pred: Sym,
        args: Box<[Value]>,
        time: f64,
        lifetime: Option<f64>,
    ) -> bool {
        let expires = expiry(time, lifetime);
        let key = (pred, args);
        if let Some(&id) = self.lookup.get(&key) {
            if let Some(Some(stored)) = self.facts.get_mut(id as usize) {
                let old = stored.fact.expires;
                stored.fact.time = time;
                stored.fact.lifetime = lifetime;
                stored.fact.expires = expires;
                if let Some(e) = self
                    .preds
                    .get_mut(&pred)
                    .and_then(|i| i.entries.get_mut(stored.pos as usize))
                {
                    e.expires = expires;
                }
                // Answers read only liveness: a refresh that keeps the expiry changes none.
                if old.to_bits() != expires.to_bits() {
                    self.generation += 1;
                    if let Some(i) = self.preds.get_mut(&pred) {
                        i.changed = self.generation;
                    }
                    self.drop_expiry(old);
                    self.add_expiry(expires);
                }
                return false;
            }
        }
        let id = self.facts.len() as u32;
        let (pred, args) = key;
        self.generation += 1;
        let index = self.preds.entry(pred).or_default();
        index.changed = self.generation;
        let pos = index.entries.len() as u32;
        index.entries.push(Entry {
            expires,
            start: index.args.len() as u32,
            arity: args.len() as u32,
            id,
        });
        index.args.extend_from_slice(&args);
        if let Some(first) = args.first() {
            index.by_first.entry(*first).or_default().push(pos);
        }
        self.lookup.insert((pred, args.clone()), id);
        self.facts.push(Some(Stored {
            fact: Fact {
                pred,
                args,
                time,
                lifetime,
                expires,
            },
            pos,
        }));
        self.live += 1;
        self.add_expiry(expires);
        true
    }

    /// Asserts every fact written in `text` (one or more ground forms such as
    /// `(at robot home-base)`); returns how many were read.
    pub fn assert_text(
        &mut self,
        text: &str,
        filename: &str,
        time: f64,
        lifetime: Option<f64>,
    ) -> Result<usize, FactError> {
        let (sources, forms) = read_forms(text, filename)?;
        let mut parsed = Vec::with_capacity(forms.len());
        for form in &forms {
            parsed.push(parse_fact(form, &sources)?);
        }
        let n = parsed.len();
        for (pred, args) in parsed {
            self.assert(pred, args, time, lifetime)?;
        }
        Ok(n)
    }

    /// Removes one fact; returns whether it was stored.
    pub fn retract(&mut self, pred: Sym, args: &[Value]) -> bool {
        let key = (pred, args.to_vec().into_boxed_slice());
        match self.lookup.get(&key) {
            Some(&id) => {
                self.remove_ids(&[id]);
                true
            }
            None => false,
        }
    }

    /// Removes every fact, live or stale, matching the pattern written in `text`
    /// (`(at ?who home-base)`); returns how many.
    pub fn retract_text(&mut self, text: &str, filename: &str) -> Result<usize, FactError> {
        let (sources, forms) = read_forms(text, filename)?;
        let [form] = forms.as_slice() else {
            let span = forms.get(1).map(|f| f.span).unwrap_or_default();
            return Err(FactError::BadForm(at(
                &sources,
                span,
                format!(
                    "expected one fact pattern such as `(at ?who home-base)`, found {} forms",
                    forms.len()
                ),
            )));
        };
        let pattern = parse_pattern(form, &sources)?;
        let ids = self.matching(&pattern);
        self.remove_ids(&ids);
        Ok(ids.len())
    }

    /// The ids of every stored fact that matches `pattern`, stale or not.
    fn matching(&self, pattern: &Pattern) -> Vec<u32> {
        let mut out = Vec::new();
        let Some(index) = self.preds.get(&pattern.pred) else {
            return out;
        };
        let all: Vec<u32>;
        let positions: &[u32] = match pattern.args.first() {
            Some(Some(v)) => match index.by_first.get(v) {
                Some(l) => l,
                None => return out,
            },
            _ => {
                all = (0..index.entries.len() as u32).collect();
                &all
            }
        };
        let mut slots: Vec<Option<Value>> = vec![None; pattern.slots];
        for &pos in positions {
            let Some(e) = index.entries.get(pos as usize) else {
                continue;
            };
            if !e.live(f64::NEG_INFINITY) || e.arity as usize != pattern.args.len() {
                continue;
            }
            slots.iter_mut().for_each(|s| *s = None);
            let ok = pattern
                .args
                .iter()
                .zip(pattern.vars.iter())
                .zip(index.args_of(e).iter())
                .all(|((c, var), v)| match (c, var) {
                    (Some(c), _) => c == v,
                    (None, Some(slot)) => match slots.get_mut(*slot) {
                        Some(Some(b)) => b == v,
                        Some(s) => {
                            *s = Some(*v);
                            true
                        }
                        None => false,
                    },
                    (None, None) => true,
                });
            if ok {
                out.push(e.id);
            }
        }
        out
    }

    fn remove_ids(&mut self, ids: &[u32]) {
        for &id in ids {
            let Some(slot) = self.facts.get_mut(id as usize) else {
                continue;
            };
            if let Some(stored) = slot.take() {
                self.generation += 1;
                let expires = stored.fact.expires;
                if let Some(i) = self.preds.get_mut(&stored.fact.pred) {
                    i.changed = self.generation;
                    if let Some(e) = i.entries.get_mut(stored.pos as usize) {
                        e.expires = f64::NAN;
                    }
                }
                self.lookup.remove(&(stored.fact.pred, stored.fact.args));
                self.live -= 1;
                self.drop_expiry(expires);
            }
        }
        self.compact_if_sparse();
    }

    /// Drops every fact that is stale at `now`; returns how many.
    pub fn expire(&mut self, now: f64) -> usize {
        let ids: Vec<u32> = self
            .iter()
            .filter(|(_, f)| !f.live(now))
            .map(|(id, _)| id)
            .collect();
        self.remove_ids(&ids);
        ids.len()
    }

    fn iter(&self) -> impl Iterator<Item = (u32, &Fact)> {
        self.facts
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.as_ref().map(|s| (i as u32, &s.fact)))
    }

    /// Every stored fact in insertion order; only the live ones when `now` is given.
    pub fn facts(&self, now: Option<f64>) -> impl Iterator<Item = &Fact> {
        self.iter()
            .map(|(_, f)| f)
            .filter(move |f| now.is_none_or(|t| f.live(t)))
    }

    fn compact_if_sparse(&mut self) {
        let holes = self.facts.len() - self.live;
        if holes < 64 || holes < self.live {
            return;
        }
        let old = std::mem::take(&mut self.facts);
        // A compaction changes no answer: each predicate keeps the generation of its last
        // change. One it drops has no facts left, and `cleared` stands for it as for any predicate without facts.
        let changed: FastMap<Sym, u64> = self.preds.iter().map(|(p, i)| (*p, i.changed)).collect();
        self.lookup.clear();
        self.preds.clear();
        self.expiries.clear();
        self.live = 0;
        for s in old.into_iter().flatten() {
            let f = s.fact;
            self.assert_unchecked(f.pred, f.args, f.time, f.lifetime);
        }
        for (pred, index) in self.preds.iter_mut() {
            if let Some(&at) = changed.get(pred) {
                index.changed = at;
            }
        }
    }
}

/// Reads one ground fact form: a predicate symbol followed by symbols, numbers and strings.
pub(crate) fn parse_fact(form: &Sexp, sources: &SourceMap) -> Result<(Sym, Vec<Value>), FactError> {
    let bad = |s: &Sexp, what: &str| {
        FactError::BadForm(at(
            sources,
            s.span,
            format!("expected {what}, found {}", s.describe()),
        ))
    };
    let Some(items) = form.as_list() else {
        return Err(bad(form, "a fact such as `(at robot home-base)`"));
    };
    let Some((head, rest)) = items.split_first() else {
        return Err(bad(form, "a fact such as `(at robot home-base)`"));
    };
    let pred = match &head.kind {
        SexpKind::Symbol(s) if is_variable(s) => {
            return Err(FactError::NotGround(at(
                sources,
                head.span,
                format!("expected a predicate symbol, found the variable `{s}`: a fact is ground"),
            )))
        }
        SexpKind::Symbol(s) if RESERVED.contains(&s.as_str()) => {
            return Err(FactError::Reserved(at(
                sources,
                head.span,
                format!("expected a predicate, found `{s}`, a word of the query language"),
            )))
        }
        SexpKind::Symbol(s) => intern(s),
        _ => return Err(bad(head, "a predicate symbol")),
    };
    let mut args = Vec::with_capacity(rest.len());
    for item in rest {
        args.push(match &item.kind {
            SexpKind::Symbol(s) if is_variable(s) => {
                return Err(FactError::NotGround(at(
                    sources,
                    item.span,
                    format!("expected a symbol, number or string, found the variable `{s}`: a fact is ground"),
                )))
            }
            SexpKind::Symbol(s) => Value::Sym(intern(s)),
            SexpKind::Int(i) => Value::Int(*i),
            SexpKind::Float(r) => Value::Real(*r),
            SexpKind::Str(s) => Value::Str(intern(s)),
            _ => return Err(bad(item, "a symbol, number or string")),
        });
    }
    Ok((pred, args))
}

/// Whether a symbol is a variable: `?x`, `?_`, or `_`.
pub(crate) fn is_variable(s: &str) -> bool {
    s.starts_with('?') || s == "_"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assert_refresh_retract_expire() {
        let mut db = FactBase::new();
        assert_eq!(
            db.assert_text("(at robot home) (at box hall)", "<t>", 0.0, Some(5.0))
                .unwrap(),
            2
        );
        db.assert_text("(at robot home)", "<t>", 10.0, Some(5.0))
            .unwrap();
        assert_eq!(db.len(), 2);
        let live: Vec<String> = db.facts(Some(12.0)).map(|f| f.to_string()).collect();
        assert_eq!(live, ["(at robot home)"]);
        assert_eq!(db.expire(12.0), 1);
        assert_eq!(db.len(), 1);
        assert_eq!(db.retract_text("(at ?x ?x)", "<t>").unwrap(), 0);
        assert_eq!(db.retract_text("(at ?x _)", "<t>").unwrap(), 1);
        assert!(db.is_empty());
    }

    #[test]
    fn bad_facts_name_their_place() {
        let mut db = FactBase::new();
        let e = db
            .assert_text("(at robot)\n(at ?x home)", "f.facts", 0.0, None)
            .unwrap_err();
        assert_eq!(e.code(), "not_ground");
        let l = e.location().unwrap();
        assert_eq!((l.line, l.column), (2, 5));
        let e = db.assert_text("(and a b)", "f", 0.0, None).unwrap_err();
        assert_eq!(e.code(), "reserved_predicate");
        let e = db.assert_text("(at (x) b)", "f", 0.0, None).unwrap_err();
        assert_eq!(e.code(), "bad_form");
        assert_eq!(e.location().unwrap().column, 5);
        let e = db.assert_text("(at b", "f", 0.0, None).unwrap_err();
        assert_eq!(e.code(), "syntax");
        assert!(db.is_empty(), "a failed text asserts nothing");
    }

    #[test]
    fn generation_and_next_expiry_follow_every_change() {
        let mut db = FactBase::new();
        let g0 = db.generation();
        assert_eq!(db.next_expiry(0.0), f64::INFINITY);
        db.assert_text("(a 1) (b 2)", "<t>", 0.0, Some(5.0))
            .unwrap();
        db.assert_text("(c 3)", "<t>", 0.0, None).unwrap();
        let g1 = db.generation();
        assert!(g1 > g0);
        assert_eq!(db.next_expiry(-1.0), 5.0);
        assert_eq!(db.next_expiry(5.0), 5.0, "a fact is live at its expiry");
        assert_eq!(db.next_expiry(5.5), f64::INFINITY);
        db.assert_text("(c 3)", "<t>", 3.0, None).unwrap();
        assert_eq!(
            db.generation(),
            g1,
            "a refresh that keeps the expiry changes no answer"
        );
        db.assert_text("(a 1)", "<t>", 3.0, Some(5.0)).unwrap();
        let g2 = db.generation();
        assert!(g2 > g1);
        assert_eq!(db.next_expiry(0.0), 5.0, "(b 2) still expires at 5");
        assert_eq!(db.next_expiry(6.0), 8.0);
        assert_eq!(db.expire(6.0), 1);
        assert!(db.generation() > g2);
        assert_eq!(db.next_expiry(0.0), 8.0);
        assert_eq!(db.retract_text("(a ?_)", "<t>").unwrap(), 1);
        assert_eq!(db.next_expiry(0.0), f64::INFINITY);
        let g3 = db.generation();
        assert_eq!(db.retract_text("(a ?_)", "<t>").unwrap(), 0);
        assert_eq!(db.generation(), g3, "removing nothing changes nothing");
        db.clear();
        assert!(db.generation() > g3, "clear keeps the count going");
        db.assert_text("(z 0)", "<t>", -0.0, Some(-0.0)).unwrap();
        assert_eq!(db.next_expiry(0.0), 0.0, "-0 expiries are found from 0");
        assert_eq!(db.next_expiry(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn generation_of_moves_with_its_predicates_only() {
        let mut db = FactBase::new();
        let (boulder, robot) = (intern("boulder"), intern("robot-at"));
        let g0 = db.generation_of(&[boulder]);
        db.assert_text("(boulder b1 1 2 0.5)", "<t>", 0.0, None)
            .unwrap();
        let g1 = db.generation_of(&[boulder]);
        assert!(g1 > g0, "a new fact is a change of its predicate");
        for i in 0..200 {
            db.retract_text("(robot-at ?_ ?_)", "<t>").unwrap();
            db.assert_text(&format!("(robot-at {i} 0)"), "<t>", f64::from(i), None)
                .unwrap();
        }
        assert_eq!(
            db.generation_of(&[boulder]),
            g1,
            "another predicate's changes (and the compactions they bring) leave it"
        );
        assert!(
            db.generation_of(&[boulder, robot]) > g1,
            "the largest of the two"
        );
        db.assert_text("(boulder b1 1 2 0.5)", "<t>", 5.0, None)
            .unwrap();
        assert_eq!(
            db.generation_of(&[boulder]),
            g1,
            "a refresh that changes no answer"
        );
        db.assert_text("(boulder b1 1 2 0.5)", "<t>", 5.0, Some(1.0))
            .unwrap();
        let g2 = db.generation_of(&[boulder]);
        assert!(g2 > g1, "a refresh that moves the expiry");
        assert_eq!(db.expire(10.0), 1);
        let g3 = db.generation_of(&[boulder]);
        assert!(g3 > g2, "an expired fact dropped");
        db.assert_text("(boulder b2 0 0 1)", "<t>", 0.0, None)
            .unwrap();
        db.clear();
        let g4 = db.generation_of(&[boulder]);
        assert!(g4 > g3, "clear changes every predicate");
        assert_eq!(db.generation_of(&[intern("never-asserted")]), g4);
        assert_eq!(db.generation_of(&[]), g4);
    }

    #[test]
    fn compaction_keeps_expiries() {
        let mut db = FactBase::new();
        for i in 0..300 {
            db.assert(intern("n"), vec![Value::Int(i)], 0.0, Some(i as f64))
                .unwrap();
        }
        for i in 0..250 {
            assert!(db.retract(intern("n"), &[Value::Int(i)]));
        }
        assert_eq!(db.next_expiry(0.0), 250.0);
        assert_eq!(db.next_expiry(299.5), f64::INFINITY);
    }

    #[test]
    fn compaction_keeps_order() {
        let mut db = FactBase::new();
        for i in 0..300 {
            db.assert(intern("n"), vec![Value::Int(i)], 0.0, None)
                .unwrap();
        }
        for i in (0..300).filter(|i| i % 3 != 0) {
            assert!(db.retract(intern("n"), &[Value::Int(i)]));
        }
        assert_eq!(db.len(), 100);
        assert!(db.facts.len() < 300, "holes were compacted");
        let order: Vec<String> = db.facts(None).map(|f| f.to_string()).collect();
        assert_eq!(order[1], "(n 3)");
    }
}
