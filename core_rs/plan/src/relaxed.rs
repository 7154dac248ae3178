//! The fuel-free relaxation of the task planner's problem, solved by dynamic programming.
//!
//! A situation is the place the robot is at, the rocks still wanted per group (a colour and a
//! destination), the rocks aboard per destination and the stock left in each quarry that can
//! run short (keyed as no more than its groups still want: no plan takes more there). Its steps
//! are the exact search's, a collect taken one rock at a time: go to a quarry other than the
//! one it is at and take a rock of a group its colour serves (the travel and a collect), take
//! one more where it is (free: the collect is paid), deliver at a site other than the one it is
//! at (every rock aboard for it, the travel and a delivery), go home (unload every rock for home
//! and refuel; free from the start where the start is home and nothing is unloaded). The plan
//! is done when nothing is aboard and every colour is either wanted no more or out of stock (so
//! it has delivered the most it can), and it then ends at home.
//!
//! Fuel is the one rule left out. So every plan of the problem is a walk of this relaxation of
//! the same cost or more (a collect of k rocks is k takes at one collect's cost), and the least
//! cost of finishing from a situation is at most what any plan from it still takes. At a
//! quarry, the value allows taking more there, which the search's step after a collect does
//! not: so it is at most the search's, a bound all the same.

use std::fmt;

/// A quarry the search may collect at: its place, the groups its colour serves, and its
/// stock where it can run short (None: it holds all that is wanted of its colour).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Quarry {
    /// Index into the places.
    pub place: usize,
    /// The groups (indices) its rocks can be for.
    pub groups: Vec<usize>,
    /// The rocks it holds at the root, where that may be less than is wanted.
    pub stock: Option<u32>,
}

/// The problem as the search sees it at its root.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// Seconds of travel between places (a square table).
    pub travel: Vec<Vec<u32>>,
    /// The start's place index (the robot's position at the root).
    pub start: usize,
    /// The home base's place index.
    pub home: usize,
    /// The quarries with a colour still wanted.
    pub quarries: Vec<Quarry>,
    /// The delivery sites in use: (place index, destination index).
    pub sites: Vec<(usize, usize)>,
    /// Each group's destination index.
    pub group_dest: Vec<usize>,
    /// Each group's colour (any numbering).
    pub group_colour: Vec<usize>,
    /// The home base's destination index.
    pub home_dest: usize,
    /// How many destinations there are (the sites in use and home).
    pub dests: usize,
    /// Rocks the robot holds at once.
    pub storage: u32,
    /// Seconds of a collect, a delivery and an unload with refuel at home.
    pub collect: u32,
    pub deliver: u32,
    pub refuel: u32,
    /// The rocks still wanted per group at the root: no situation wants more.
    pub need: Vec<u32>,
}

/// Why a relaxation cannot be built or read. Never a panic.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum RelaxError {
    /// The problem's tables disagree: what is wrong, by name.
    Shape(String),
    /// A situation asked for lies outside the root's ranges: which value, and its range.
    OutOfRange { what: String, value: u32, most: u32 },
    /// The situations do not fit a 64-bit key, or more than the limit were reached.
    TooLarge { states: u64, limit: u64 },
    /// The probe set by `Relaxation::stop_when` asked to stop (a Ctrl-C, for the binding).
    Interrupted,
}

impl fmt::Display for RelaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RelaxError::Shape(what) => write!(f, "relaxation: {what}"),
            RelaxError::OutOfRange { what, value, most } => {
                write!(f, "relaxation: {what} is {value}, expected at most {most}")
            }
            RelaxError::TooLarge { states, limit } => write!(
                f,
                "relaxation: {states} situations or more, beyond the limit of {limit}"
            ),
            RelaxError::Interrupted => write!(f, "relaxation: interrupted"),
        }
    }
}

impl std::error::Error for RelaxError {}

/// The remembered values: an open-addressed table of packed situations, each slot its key
/// (plus one: 0 is an empty slot), value and exactness side by side, so that a look-up is one
/// cache line where a general map reads a control byte and an entry apart. The programme is
/// bound by these look-ups (some 90% of its time at 10 orders).
struct Memo {
    slots: Vec<(u64, u32, bool)>,
    len: usize,
}

impl Memo {
    fn new() -> Self {
        Memo {
            slots: vec![(0, 0, false); 1 << 10],
            len: 0,
        }
    }

    fn slot(&self, key: u64) -> usize {
        // splitmix64's finaliser: the packed keys are dense in their low digits
        let mut x = key.wrapping_add(0x9E37_79B9_7F4A_7C15);
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (x ^ (x >> 31)) as usize & (self.slots.len() - 1)
    }

    /// Ask the processor to bring a key's slot into the cache, so that the look-ups of a
    /// situation's children wait for memory together rather than one after another.
    fn prefetch(&self, key: u64) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let slot: *const (u64, u32, bool) = &self.slots[self.slot(key)];
            // SAFETY: a prefetch is a hint that reads nothing and cannot fault; the address
            // is of a slot of the table, and every x86_64 processor has SSE.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(slot.cast::<i8>()) };
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = key;
    }

    fn get(&self, key: u64) -> Option<(u32, bool)> {
        let stored = key + 1;
        let mask = self.slots.len() - 1;
        let mut i = self.slot(key);
        loop {
            let (k, v, exact) = self.slots[i];
            if k == stored {
                return Some((v, exact));
            }
            if k == 0 {
                return None;
            }
            i = (i + 1) & mask;
        }
    }

    fn insert(&mut self, key: u64, value: (u32, bool)) {
        // at most 70% full: linear probing stays short
        if (self.len + 1) * 10 > self.slots.len() * 7 {
            self.grow(self.slots.len() * 2);
        }
        let stored = key + 1;
        let mask = self.slots.len() - 1;
        let mut i = self.slot(key);
        loop {
            let k = self.slots[i].0;
            if k == stored || k == 0 {
                if k == 0 {
                    self.len += 1;
                }
                self.slots[i] = (stored, value.0, value.1);
                return;
            }
            i = (i + 1) & mask;
        }
    }

    fn grow(&mut self, size: usize) {
        let old = std::mem::replace(&mut self.slots, vec![(0, 0, false); size]);
        self.len = 0;
        for (k, v, exact) in old {
            if k != 0 {
                self.insert(k - 1, (v, exact));
            }
        }
    }

    /// Room for ``n`` situations without growing.
    fn reserve(&mut self, n: usize) {
        let size = (n * 10 / 7 + 1).next_power_of_two();
        if size > self.slots.len() {
            self.grow(size);
        }
    }

    fn len(&self) -> usize {
        self.len
    }

    fn clear(&mut self) {
        *self = Memo::new();
    }
}

/// No way to finish (a colour wanted that no quarry serves while stock lasts).
pub const UNREACHABLE: u32 = u32::MAX;

/// One situation, unpacked; the search below changes it in place and puts it back.
struct Situation {
    at: usize,
    need: Vec<u32>,
    load: Vec<u32>,
    stock: Vec<u32>,
}

/// What a situation's children have shown so far: the least exact value, and the least of
/// the lower bounds of those whose search was cut at the budget.
struct Found {
    exact: u64,
    bound: u64,
}

/// A projection of the problem onto some of its groups and destinations: a smaller
/// relaxation, solved exactly, whose value is at most the whole one's (its heuristic).
struct Projection {
    relaxation: Relaxation,
    /// The whole problem's group for each of the projection's.
    groups: Vec<usize>,
    /// Whether each destination's rocks aboard are kept (the others are dropped).
    dests: Vec<bool>,
}

/// The relaxation's values, computed on demand and remembered for every situation reached.
pub struct Relaxation {
    p: Problem,
    /// Weight of each digit of the packed key: the place is digit 0 (weight 1).
    need_weight: Vec<u64>,
    load_weight: Vec<u64>,
    stock_weight: Vec<u64>,
    /// Per colour: its groups, its quarries, and whether every one of them can run short.
    colours: Vec<(Vec<usize>, Vec<usize>, bool)>,
    /// Each situation's value and whether it is exact (else a lower bound: its search was
    /// cut at a budget).
    memo: Memo,
    projections: Vec<Projection>,
    limit: usize,
    full: bool,
    /// When to give up as if past the limit (None: only the count of situations).
    stop_at: Option<std::time::Instant>,
    /// Asked when the clock is read: true stops the programme (the binding's Ctrl-C check,
    /// since a programme of millions of situations would otherwise outlast the user's patience).
    stop_probe: Option<Box<dyn FnMut() -> bool + Send>>,
    interrupted: bool,
    /// The stocks a collect clamped (quarry, stock before), restored after its child.
    clamped: Vec<(usize, u32)>,
    /// The children of the situations being expanded, a stack: (step, key, seconds, what
    /// the memo held for it).
    children: Vec<Pending>,
    /// Whether stocks beyond what their groups want are keyed as that (off only in a test
    /// that holds it to the unclamped programme).
    saturate: bool,
}

fn check(ok: bool, what: &str) -> Result<(), RelaxError> {
    if ok {
        Ok(())
    } else {
        Err(RelaxError::Shape(what.to_string()))
    }
}

fn clamp(v: u64) -> u32 {
    v.min(u64::from(UNREACHABLE - 1)) as u32
}

impl Relaxation {
    /// Check the problem's tables and lay out the packed key; at most ``limit`` situations
    /// are remembered (past it, a value asked for is refused, never wrong). Travel times
    /// should be the shortest ways between places (the triangle inequality is what lets a
    /// projection skip a stop).
    pub fn new(p: Problem, limit: usize) -> Result<Self, RelaxError> {
        Self::guided(p, limit, true)
    }

    /// The same, with the projections as its heuristic or (``projections`` false) without.
    pub fn guided(p: Problem, limit: usize, projections: bool) -> Result<Self, RelaxError> {
        let mut r = Self::bare(p, limit)?;
        if projections {
            r.projections = r.project(limit)?;
        }
        r.memo.reserve(limit.min(1 << 16));
        Ok(r)
    }

    fn bare(p: Problem, limit: usize) -> Result<Self, RelaxError> {
        let n = p.travel.len();
        check(n > 0, "no places")?;
        check(
            p.travel.iter().all(|row| row.len() == n),
            "the travel table is not square",
        )?;
        check(p.start < n && p.home < n, "start or home is not a place")?;
        check(
            p.dests > 0 && p.home_dest < p.dests,
            "home is not a destination",
        )?;
        let groups = p.need.len();
        check(
            p.group_dest.len() == groups && p.group_colour.len() == groups,
            "the groups' destinations, colours and needs differ in number",
        )?;
        check(
            p.group_dest.iter().all(|&d| d < p.dests),
            "a group's destination is out of range",
        )?;
        check(
            p.sites
                .iter()
                .all(|&(place, d)| place < n && d < p.dests && d != p.home_dest),
            "a site is not a place or not a destination other than home",
        )?;
        for q in &p.quarries {
            check(q.place < n, "a quarry is not a place")?;
            check(
                q.groups.iter().all(|&g| g < groups),
                "a quarry serves a group out of range",
            )?;
        }
        check(p.storage > 0, "a storage of no rocks")?;
        // digits: place, need per group, load per destination, stock per quarry that runs short
        let mut weight: u64 = n as u64;
        let mut grow = |radix: u32| -> Result<u64, RelaxError> {
            let w = weight;
            weight = weight
                .checked_mul(u64::from(radix) + 1)
                .ok_or(RelaxError::TooLarge {
                    states: u64::MAX,
                    limit: limit as u64,
                })?;
            Ok(w)
        };
        let need_weight = p
            .need
            .iter()
            .map(|&k| grow(k))
            .collect::<Result<Vec<_>, _>>()?;
        let load_weight = (0..p.dests)
            .map(|_| grow(p.storage))
            .collect::<Result<Vec<_>, _>>()?;
        let stock_weight = p
            .quarries
            .iter()
            .map(|q| grow(q.stock.unwrap_or(0)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut colours: Vec<(Vec<usize>, Vec<usize>, bool)> = Vec::new();
        let mut ids: Vec<usize> = p.group_colour.clone();
        ids.sort_unstable();
        ids.dedup();
        for &c in &ids {
            let gs: Vec<usize> = (0..groups).filter(|&g| p.group_colour[g] == c).collect();
            let qs: Vec<usize> = (0..p.quarries.len())
                .filter(|&qi| p.quarries[qi].groups.iter().any(|g| gs.contains(g)))
                .collect();
            let bounded = qs.iter().all(|&qi| p.quarries[qi].stock.is_some());
            colours.push((gs, qs, bounded));
        }
        Ok(Relaxation {
            p,
            need_weight,
            load_weight,
            stock_weight,
            colours,
            memo: Memo::new(),
            projections: Vec::new(),
            limit,
            full: false,
            stop_at: None,
            stop_probe: None,
            interrupted: false,
            clamped: Vec::new(),
            children: Vec::new(),
            saturate: true,
        })
    }

    /// The projections onto the rocks for home and onto the rocks for the sites, each keeping
    /// only the colours in full supply. Dropping rocks wanted or aboard only makes finishing
    /// cheaper: a plan for the whole, with its collects of dropped rocks left out (and a stop
    /// with nothing left to do skipped, which the triangle inequality makes no dearer, and
    /// two collects at one quarry made one: the second's rocks are free takes there), is a
    /// plan for the projection; every colour kept must be wanted no more when the whole plan
    /// is done, as in the projection.
    fn project(&self, limit: usize) -> Result<Vec<Projection>, RelaxError> {
        let p = &self.p;
        let mut full_supply = vec![false; p.need.len()];
        for (gs, qs, bounded) in &self.colours {
            let wanted: u32 = gs.iter().map(|&g| p.need[g]).sum();
            let have: u32 = qs.iter().filter_map(|&qi| p.quarries[qi].stock).sum();
            let full = !*bounded || have >= wanted;
            for &g in gs {
                full_supply[g] = full;
            }
        }
        let mut out = Vec::new();
        for home_side in [true, false] {
            let dests: Vec<bool> = (0..p.dests)
                .map(|d| (d == p.home_dest) == home_side)
                .collect();
            let groups: Vec<usize> = (0..p.need.len())
                .filter(|&g| dests[p.group_dest[g]] && full_supply[g] && p.need[g] > 0)
                .collect();
            if groups.is_empty() || groups.len() == p.need.len() && dests.iter().all(|&k| k) {
                continue;
            }
            let renumber = |g: usize| groups.iter().position(|&h| h == g);
            let sub = Problem {
                travel: p.travel.clone(),
                start: p.start,
                home: p.home,
                quarries: p
                    .quarries
                    .iter()
                    .map(|q| Quarry {
                        place: q.place,
                        groups: q.groups.iter().filter_map(|&g| renumber(g)).collect(),
                        stock: q.stock,
                    })
                    .collect(),
                sites: p.sites.clone(),
                group_dest: groups.iter().map(|&g| p.group_dest[g]).collect(),
                group_colour: groups.iter().map(|&g| p.group_colour[g]).collect(),
                home_dest: p.home_dest,
                dests: p.dests,
                storage: p.storage,
                collect: p.collect,
                deliver: p.deliver,
                refuel: p.refuel,
                need: groups.iter().map(|&g| p.need[g]).collect(),
            };
            let relaxation = Self::bare(sub, limit)?;
            out.push(Projection {
                relaxation,
                groups,
                dests,
            });
        }
        Ok(out)
    }

    /// How many situations are remembered (the projections' included).
    pub fn states(&self) -> usize {
        self.memo.len()
            + self
                .projections
                .iter()
                .map(|pr| pr.relaxation.memo.len())
                .sum::<usize>()
    }

    /// The least seconds to finish from a situation (``UNREACHABLE`` if it cannot), computing
    /// and remembering the situations it leads to.
    pub fn value(
        &mut self,
        at: usize,
        need: &[u32],
        load: &[u32],
        stock: &[u32],
    ) -> Result<u32, RelaxError> {
        self.bounded_value(at, need, load, stock, UNREACHABLE)
    }

    /// The least seconds to finish from a situation where that is below ``budget``; else a
    /// lower bound on it of at least ``budget``. The search under the situation is cut
    /// wherever it cannot come in under the budget, so a small budget costs little.
    pub fn bounded_value(
        &mut self,
        at: usize,
        need: &[u32],
        load: &[u32],
        stock: &[u32],
        budget: u32,
    ) -> Result<u32, RelaxError> {
        let stock = &self.saturated(need, stock);
        let key = self.pack(at, need, load, stock)?;
        if let Some((v, exact)) = self.memo.get(key) {
            if exact || v >= budget {
                return Ok(v);
            }
        }
        if self.full {
            return Err(self.too_large());
        }
        let mut s = Situation {
            at,
            need: need.to_vec(),
            load: load.to_vec(),
            stock: stock.to_vec(),
        };
        let (v, _) = self.solve(&mut s, key, budget);
        if self.full {
            // values reached while filling are partial: keep none of them
            self.memo.clear();
            if std::mem::take(&mut self.interrupted) {
                // not full after all: a later call may start again
                self.full = false;
                return Err(RelaxError::Interrupted);
            }
            return Err(self.too_large());
        }
        Ok(v)
    }

    /// Give up after ``seconds`` of computing from now, as past the limit (the search that
    /// asks has a time limit of its own; without one, only the count limits it).
    pub fn give_up_after(&mut self, seconds: f64) {
        self.stop_at = std::time::Duration::try_from_secs_f64(seconds.max(0.0))
            .ok()
            .and_then(|d| std::time::Instant::now().checked_add(d));
    }

    /// Ask ``probe`` every 65,536 situations whether to stop; a stop is `RelaxError::Interrupted`.
    pub fn stop_when(&mut self, probe: Box<dyn FnMut() -> bool + Send>) {
        self.stop_probe = Some(probe);
    }

    fn late(&mut self) -> bool {
        // the clock (and the probe) is read once every 65,536 situations
        if !self.memo.len().is_multiple_of(65_536) {
            return false;
        }
        if self.stop_probe.as_mut().is_some_and(|probe| probe()) {
            self.interrupted = true;
            return true;
        }
        self.stop_at.is_some_and(|t| std::time::Instant::now() >= t)
    }

    fn too_large(&self) -> RelaxError {
        RelaxError::TooLarge {
            states: self.limit as u64,
            limit: self.limit as u64,
        }
    }

    fn pack(
        &self,
        at: usize,
        need: &[u32],
        load: &[u32],
        stock: &[u32],
    ) -> Result<u64, RelaxError> {
        let range = |what: &str, value: u32, most: u32| {
            if value > most {
                Err(RelaxError::OutOfRange {
                    what: what.to_string(),
                    value,
                    most,
                })
            } else {
                Ok(u64::from(value))
            }
        };
        let p = &self.p;
        check(
            need.len() == p.need.len() && load.len() == p.dests && stock.len() == p.quarries.len(),
            "a situation's needs, loads or stocks differ in number from the root's",
        )?;
        let mut key = range("the place", at as u32, p.travel.len() as u32 - 1)?;
        for (g, &k) in need.iter().enumerate() {
            key += range(&format!("group {g}'s need"), k, p.need[g])? * self.need_weight[g];
        }
        let mut aboard = 0;
        for (d, &k) in load.iter().enumerate() {
            aboard += k;
            key += range(&format!("destination {d}'s load"), k, p.storage)? * self.load_weight[d];
        }
        range("the rocks aboard", aboard, p.storage)?;
        for (qi, &k) in stock.iter().enumerate() {
            let most = p.quarries[qi].stock.unwrap_or(0);
            let k = if p.quarries[qi].stock.is_some() { k } else { 0 };
            key += range(&format!("quarry {qi}'s stock"), k, most)? * self.stock_weight[qi];
        }
        Ok(key)
    }

    /// A quarry's stock as the programme keys it: no more than its groups still want, since
    /// no plan collects more of them there, so stocks beyond that are one situation.
    fn saturated(&self, need: &[u32], stock: &[u32]) -> Vec<u32> {
        stock
            .iter()
            .zip(&self.p.quarries)
            .map(|(&k, q)| {
                if q.stock.is_some() && self.saturate {
                    let wanted: u32 = q.groups.iter().filter_map(|&g| need.get(g)).sum();
                    k.min(wanted)
                } else {
                    k
                }
            })
            .collect()
    }

    /// Clamp the stocks of the quarries sharing quarry ``qi``'s groups to what those groups
    /// still want (as :meth:`saturated`), pushing what they were onto ``clamped``; the key
    /// changed to match.
    fn clamp_stocks(&mut self, s: &mut Situation, qi: usize, mut key: u64) -> u64 {
        let groups = &self.p.quarries[qi].groups;
        let wanted: u32 = groups.iter().map(|&g| s.need[g]).sum();
        for (qj, q) in self.p.quarries.iter().enumerate() {
            if q.stock.is_none() || s.stock[qj] <= wanted || q.groups != *groups {
                continue;
            }
            let before = s.stock[qj];
            key -= u64::from(before - wanted) * self.stock_weight[qj];
            s.stock[qj] = wanted;
            self.clamped.push((qj, before));
        }
        key
    }

    fn finished(&self, s: &Situation) -> bool {
        s.load.iter().all(|&k| k == 0)
            && self.colours.iter().all(|(gs, qs, bounded)| {
                gs.iter().all(|&g| s.need[g] == 0)
                    || (*bounded && qs.iter().all(|&qi| s.stock[qi] == 0))
            })
    }

    /// The largest of the projections' exact values: at most this situation's value.
    fn heuristic(&mut self, s: &Situation) -> u32 {
        let mut most = 0;
        for i in 0..self.projections.len() {
            let pr = &mut self.projections[i];
            let need: Vec<u32> = pr.groups.iter().map(|&g| s.need[g]).collect();
            let load: Vec<u32> = s
                .load
                .iter()
                .zip(&pr.dests)
                .map(|(&k, &kept)| if kept { k } else { 0 })
                .collect();
            match pr.relaxation.value(s.at, &need, &load, &s.stock) {
                Ok(v) if v != UNREACHABLE => most = most.max(v),
                Ok(_) => return UNREACHABLE,
                Err(_) => {}
            }
        }
        most
    }

    fn solve(&mut self, s: &mut Situation, key: u64, budget: u32) -> (u32, bool) {
        let known = self.memo.get(key);
        if let Some((v, exact)) = known {
            if exact || v >= budget {
                return (v, exact);
            }
        }
        if self.finished(s) {
            let v = self.terminal(s);
            self.memo.insert(key, (v, true));
            return (v, true);
        }
        let mut lower = known.map_or(0, |k| k.0);
        if !self.projections.is_empty() {
            let h = self.heuristic(s);
            if h == UNREACHABLE {
                self.memo.insert(key, (h, true));
                return (h, true);
            }
            lower = lower.max(h);
        }
        if lower >= budget {
            if known.is_none_or(|k| k.0 < lower) {
                self.memo.insert(key, (lower, false));
            }
            return (lower, false);
        }
        if self.full || self.memo.len() >= self.limit || self.late() {
            self.full = true;
            return (0, false);
        }
        let found = self.expand(s, key, budget);
        let unreachable = u64::from(UNREACHABLE);
        let result = if found.bound == u64::MAX {
            // every child's value is exact, and so is the least of them
            let v = if found.exact >= unreachable {
                UNREACHABLE
            } else {
                clamp(found.exact)
            };
            (v, true)
        } else if found.exact < u64::from(budget) {
            // the cut children's bounds are at least the budget or the best then, so no less
            (clamp(found.exact), true)
        } else {
            (clamp(found.exact.min(found.bound)).max(lower), false)
        };
        // The heuristic is a lower bound of the exact value: a debug build checks it holds.
        debug_assert!(
            !(budget == UNREACHABLE && result.1 && lower > result.0),
            "heuristic {} above the exact value {} at {} need {:?} load {:?} stock {:?}",
            lower,
            result.0,
            s.at,
            s.need,
            s.load,
            s.stock
        );
        self.memo.insert(key, result);
        result
    }

    fn terminal(&self, s: &Situation) -> u32 {
        if s.at == self.p.home {
            return 0;
        }
        let way = self.p.travel[s.at][self.p.home];
        let free = s.at == self.p.start && way == 0;
        way.saturating_add(if free { 0 } else { self.p.refuel })
    }

    /// One child's value, within what could still improve on the best so far; ``known`` is
    /// what the memo held for it when its siblings were looked up together (None: not
    /// asked, or nothing then), which settles most children without applying them.
    #[allow(clippy::too_many_arguments)]
    fn visit(
        &mut self,
        s: &mut Situation,
        child: Child,
        place_key: u64,
        key: u64,
        spent: u64,
        budget: u32,
        known: Option<(u32, bool)>,
        found: &mut Found,
    ) {
        let cap = found.exact.min(u64::from(budget));
        if spent >= cap {
            found.bound = found.bound.min(spent);
            return;
        }
        // with no budget every value is computed exactly, once: a cut child's bound would
        // have it searched again from each parent that reaches it
        let child_budget = if budget == UNREACHABLE {
            UNREACHABLE
        } else {
            (cap - spent) as u32
        };
        let (v, exact) = match known {
            Some((v, exact)) if exact || v >= child_budget => (v, exact),
            _ => {
                let at = s.at;
                let (applied, undo) = self.apply(s, child, place_key);
                debug_assert_eq!(applied, key);
                let result = self.solve(s, key, child_budget);
                self.undo(s, child, undo, at);
                result
            }
        };
        if exact {
            if v != UNREACHABLE {
                found.exact = found.exact.min(spent + u64::from(v));
            }
        } else {
            found.bound = found.bound.min(spent + u64::from(v));
        }
    }

    /// Change the situation (at the place of ``place_key``, the key less its place digit) to
    /// the child's; its key, and what `undo` needs (the mark of the stocks clamped, or the
    /// rocks unloaded).
    fn apply(&mut self, s: &mut Situation, child: Child, place_key: u64) -> (u64, u32) {
        match child {
            Child::Take { quarry, group } => {
                let (qi, g) = (quarry as usize, group as usize);
                let to = self.p.quarries[qi].place;
                let d = self.p.group_dest[g];
                s.at = to;
                s.need[g] -= 1;
                s.load[d] += 1;
                let mut key = place_key + to as u64 - self.need_weight[g] + self.load_weight[d];
                if self.p.quarries[qi].stock.is_some() {
                    s.stock[qi] -= 1;
                    key -= self.stock_weight[qi];
                }
                let mark = self.clamped.len() as u32;
                if self.saturate {
                    key = self.clamp_stocks(s, qi, key);
                }
                (key, mark)
            }
            Child::Deliver { site } => {
                let (place, d) = self.p.sites[site as usize];
                let k = s.load[d];
                s.at = place;
                s.load[d] = 0;
                (
                    place_key + place as u64 - u64::from(k) * self.load_weight[d],
                    k,
                )
            }
            Child::Home => {
                let (home, d) = (self.p.home, self.p.home_dest);
                let k = s.load[d];
                s.at = home;
                s.load[d] = 0;
                (
                    place_key + home as u64 - u64::from(k) * self.load_weight[d],
                    k,
                )
            }
        }
    }

    fn undo(&mut self, s: &mut Situation, child: Child, undo: u32, at: usize) {
        match child {
            Child::Take { quarry, group } => {
                let (qi, g) = (quarry as usize, group as usize);
                while self.clamped.len() > undo as usize {
                    if let Some((qj, before)) = self.clamped.pop() {
                        s.stock[qj] = before;
                    }
                }
                if self.p.quarries[qi].stock.is_some() {
                    s.stock[qi] += 1;
                }
                s.load[self.p.group_dest[g]] -= 1;
                s.need[g] += 1;
            }
            Child::Deliver { site } => s.load[self.p.sites[site as usize].1] = undo,
            Child::Home => s.load[self.p.home_dest] = undo,
        }
        s.at = at;
    }

    fn expand(&mut self, s: &mut Situation, key: u64, budget: u32) -> Found {
        let home = self.p.home;
        let mut found = Found {
            exact: u64::from(UNREACHABLE),
            bound: u64::MAX,
        };
        let aboard: u32 = s.load.iter().sum();
        let room = self.p.storage.saturating_sub(aboard);
        let at = s.at;
        let place_key = key - at as u64;
        let mark = self.children.len();
        // One rock at a time: at the quarry it is at, each more is free (a collect already
        // paid for); elsewhere, the way there and a collect. So a situation at a quarry may
        // still take more there, and a load of k rocks is k steps, not one of every split.
        if room > 0 {
            for here in [true, false] {
                for qi in 0..self.p.quarries.len() {
                    let q = &self.p.quarries[qi];
                    if (q.place == at) != here || q.stock.is_some() && s.stock[qi] == 0 {
                        continue;
                    }
                    let spent = if here {
                        0
                    } else {
                        u64::from(self.p.travel[at][q.place]) + u64::from(self.p.collect)
                    };
                    for &g in &q.groups {
                        if s.need[g] > 0 {
                            let child = Child::Take {
                                quarry: qi as u32,
                                group: g as u32,
                            };
                            self.children.push((child, 0, spent, None));
                        }
                    }
                }
            }
        }
        for (si, &(place, d)) in self.p.sites.iter().enumerate() {
            if place != at && s.load[d] > 0 {
                let spent = u64::from(self.p.travel[at][place]) + u64::from(self.p.deliver);
                let child = Child::Deliver { site: si as u32 };
                self.children.push((child, 0, spent, None));
            }
        }
        if at != home {
            let k = s.load[self.p.home_dest];
            let way = self.p.travel[at][home];
            let free = at == self.p.start && way == 0 && k == 0;
            let spent = u64::from(way) + if free { 0 } else { u64::from(self.p.refuel) };
            self.children.push((Child::Home, 0, spent, None));
        }
        // every child's key, then the memo asked for all of them in one sweep: the look-ups
        // are independent, so their cache misses overlap rather than wait one by one
        for i in mark..self.children.len() {
            let child = self.children[i].0;
            let (child_key, undo) = self.apply(s, child, place_key);
            self.undo(s, child, undo, at);
            self.children[i].1 = child_key;
        }
        for i in mark..self.children.len() {
            self.memo.prefetch(self.children[i].1);
        }
        for i in mark..self.children.len() {
            self.children[i].3 = self.memo.get(self.children[i].1);
        }
        for i in mark..self.children.len() {
            let (child, child_key, spent, known) = self.children[i];
            self.visit(
                s, child, place_key, child_key, spent, budget, known, &mut found,
            );
            if self.full {
                break;
            }
        }
        self.children.truncate(mark);
        found
    }
}

/// A child waiting in `Relaxation::children`: its step, key, seconds, and what the memo held.
type Pending = (Child, u64, u64, Option<(u32, bool)>);

/// A step from a situation: one rock of a group at a quarry, a delivery at a site (every rock
/// aboard for it), or home (unload every rock for home and refuel).
#[derive(Clone, Copy, Debug)]
enum Child {
    Take { quarry: u32, group: u32 },
    Deliver { site: u32 },
    Home,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Home, a quarry 100 s away and a site 100 s from both; storage 2.
    fn triangle(need: Vec<u32>, group_dest: Vec<usize>) -> Problem {
        // places: 0 start (= home), 1 home, 2 quarry, 3 site
        let travel = vec![
            vec![0, 0, 100, 100],
            vec![0, 0, 100, 100],
            vec![100, 100, 0, 100],
            vec![100, 100, 100, 0],
        ];
        let groups = need.len();
        Problem {
            travel,
            start: 0,
            home: 1,
            quarries: vec![Quarry {
                place: 2,
                groups: (0..groups).collect(),
                stock: None,
            }],
            sites: vec![(3, 0)],
            group_dest,
            group_colour: vec![0; groups],
            home_dest: 1,
            dests: 2,
            storage: 2,
            collect: 30,
            deliver: 20,
            refuel: 60,
            need,
        }
    }

    #[test]
    fn rocks_for_home_take_a_trip_per_storage() {
        // 3 rocks for home, storage 2: two round trips of 200 s, two collects, two refuels
        let mut r = Relaxation::new(triangle(vec![3], vec![1]), 1000).unwrap();
        assert_eq!(
            r.value(0, &[3], &[0, 0], &[0]).unwrap(),
            2 * (200 + 30 + 60)
        );
        // nothing wanted, at the start which is home: nothing to do
        assert_eq!(r.value(0, &[0], &[0, 0], &[0]).unwrap(), 0);
    }

    #[test]
    fn a_probe_that_says_stop_interrupts_and_a_later_call_starts_again() {
        let mut r = Relaxation::new(triangle(vec![3], vec![1]), 1000).unwrap();
        r.stop_when(Box::new(|| true));
        assert_eq!(
            r.value(0, &[3], &[0, 0], &[0]),
            Err(RelaxError::Interrupted)
        );
        r.stop_when(Box::new(|| false));
        assert_eq!(
            r.value(0, &[3], &[0, 0], &[0]).unwrap(),
            2 * (200 + 30 + 60)
        );
    }

    #[test]
    fn rocks_for_a_site_are_shuttled_without_going_home() {
        // 4 rocks for the site, storage 2: quarry, site, quarry, site, home
        let mut r = Relaxation::new(triangle(vec![4], vec![0]), 1000).unwrap();
        let expected = 100 + 30 + 100 + 20 + 100 + 30 + 100 + 20 + 100 + 60;
        assert_eq!(r.value(0, &[4], &[0, 0], &[0]).unwrap(), expected);
    }

    #[test]
    fn a_short_quarry_is_done_when_empty() {
        let mut p = triangle(vec![3], vec![1]);
        p.quarries[0].stock = Some(1);
        let mut r = Relaxation::new(p, 1000).unwrap();
        assert_eq!(r.value(0, &[3], &[0, 0], &[1]).unwrap(), 200 + 30 + 60);
    }

    #[test]
    fn bad_tables_and_situations_are_refused_not_panicked() {
        let mut p = triangle(vec![1], vec![1]);
        p.travel[2].pop();
        assert!(matches!(Relaxation::new(p, 10), Err(RelaxError::Shape(_))));
        let mut r = Relaxation::new(triangle(vec![1], vec![1]), 1000).unwrap();
        let e = r.value(0, &[2], &[0, 0], &[0]).unwrap_err();
        assert!(e.to_string().contains("expected at most 1"), "{e}");
        assert!(matches!(
            r.value(9, &[1], &[0, 0], &[0]),
            Err(RelaxError::OutOfRange { .. })
        ));
    }

    #[test]
    fn past_the_limit_a_value_is_refused_and_nothing_partial_kept() {
        let mut r = Relaxation::new(triangle(vec![6], vec![0]), 3).unwrap();
        assert!(matches!(
            r.value(0, &[6], &[0, 0], &[0]),
            Err(RelaxError::TooLarge { .. })
        ));
        assert_eq!(r.states(), 0);
    }

    /// A small random problem over metric travel times (xorshift, so the same seed gives the
    /// same problem).
    fn random_problem(seed: u64) -> Problem {
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = |n: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % n) as u32
        };
        // places: 0 start, 1 home, 2-4 quarries, 5-6 sites
        let points: Vec<(f64, f64)> = (0..7)
            .map(|_| (f64::from(next(400)), f64::from(next(400))))
            .collect();
        let mut travel: Vec<Vec<u32>> = points
            .iter()
            .map(|a| {
                points
                    .iter()
                    .map(|b| ((a.0 - b.0).hypot(a.1 - b.1)).round() as u32)
                    .collect()
            })
            .collect();
        if next(2) == 0 {
            travel[0] = travel[1].clone();
            for row in travel.iter_mut() {
                row[0] = row[1];
            }
            travel[0][0] = 0;
        }
        for k in 0..7 {
            for a in 0..7 {
                for b in 0..7 {
                    travel[a][b] = travel[a][b].min(travel[a][k] + travel[k][b]);
                }
            }
        }
        let groups = 1 + next(4) as usize;
        let group_colour: Vec<usize> = (0..groups).map(|_| next(2) as usize).collect();
        let group_dest: Vec<usize> = (0..groups).map(|_| next(3) as usize).collect();
        let need: Vec<u32> = (0..groups).map(|_| next(4)).collect();
        let quarries = (0..3)
            .map(|qi| {
                let colour = if qi < 2 { qi } else { next(2) as usize };
                Quarry {
                    place: 2 + qi,
                    groups: (0..groups).filter(|&g| group_colour[g] == colour).collect(),
                    stock: (next(3) == 0).then(|| next(5)),
                }
            })
            .collect();
        Problem {
            travel,
            start: 0,
            home: 1,
            quarries,
            sites: vec![(5, 0), (6, 1)],
            group_dest,
            group_colour,
            home_dest: 2,
            dests: 3,
            storage: 1 + next(3),
            collect: 30,
            deliver: 20,
            refuel: 60,
            need,
        }
    }

    #[test]
    fn stocks_keyed_as_what_is_wanted_never_change_a_value() {
        // A stock beyond what its groups still want is one situation with that much; the
        // programme without the clamp must find the same values, from the root and midway.
        let mut clamped_some = 0;
        for seed in 1..400 {
            let mut p = random_problem(seed);
            for q in p.quarries.iter_mut() {
                if q.stock.is_some() {
                    q.stock = Some(2 + (seed % 5) as u32);
                }
            }
            let need = p.need.clone();
            let stock: Vec<u32> = p.quarries.iter().map(|q| q.stock.unwrap_or(0)).collect();
            let mut plain = Relaxation::bare(p.clone(), 1_000_000).unwrap();
            plain.saturate = false;
            let mut keyed = Relaxation::bare(p.clone(), 1_000_000).unwrap();
            let load = [0, 0, 0];
            let truth = plain.value(0, &need, &load, &stock).unwrap();
            assert_eq!(
                keyed.value(0, &need, &load, &stock).unwrap(),
                truth,
                "seed {seed}"
            );
            let half: Vec<u32> = need.iter().map(|&k| k / 2).collect();
            assert_eq!(
                keyed.value(1, &half, &load, &stock).unwrap(),
                plain.value(1, &half, &load, &stock).unwrap(),
                "seed {seed}, halfway"
            );
            if keyed.states() < plain.states() {
                clamped_some += 1;
            }
        }
        assert!(clamped_some > 50, "{clamped_some}");
    }

    #[test]
    fn projections_and_budgets_never_change_a_value() {
        // The heuristic (the projections) only cuts the search, so the values must equal the
        // plain programme's; a budget gives the value below it and a lower bound above it.
        let mut checked = 0;
        for seed in 1..400 {
            let p = random_problem(seed);
            let need = p.need.clone();
            let stock: Vec<u32> = p.quarries.iter().map(|q| q.stock.unwrap_or(0)).collect();
            let mut plain = Relaxation::bare(p.clone(), 1_000_000).unwrap();
            let truth = plain.value(0, &need, &[0, 0, 0], &stock).unwrap();
            let mut r = Relaxation::new(p.clone(), 1_000_000).unwrap();
            assert_eq!(
                r.value(0, &need, &[0, 0, 0], &stock).unwrap(),
                truth,
                "seed {seed}"
            );
            if truth == UNREACHABLE || truth == 0 {
                continue;
            }
            checked += 1;
            for budget in [truth / 2, truth, truth + 1, truth + 100] {
                let mut b = Relaxation::new(p.clone(), 1_000_000).unwrap();
                let v = b
                    .bounded_value(0, &need, &[0, 0, 0], &stock, budget)
                    .unwrap();
                if truth < budget {
                    assert_eq!(v, truth, "seed {seed}, budget {budget}");
                } else {
                    assert!(
                        budget <= v && v <= truth,
                        "seed {seed}: {budget} {v} {truth}"
                    );
                }
                // and asked again with no budget, the same programme finds the value
                assert_eq!(b.value(0, &need, &[0, 0, 0], &stock).unwrap(), truth);
            }
        }
        assert!(checked > 200, "{checked}");
    }
}
