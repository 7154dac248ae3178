"""A Lagrangian bound over whole walks for the exact search (:mod:`.task_search`).

Every rock still wanted gets a price, and the robot's remaining plan is relaxed to the cheapest
walk through (place, rocks aboard per destination) states, where collecting a rock earns its
price. Fuel, stock and which rocks are which are forgotten, so for any prices (that let no
cycle earn more than it costs) the walk's cost less its earnings, plus the prices of the rocks
still wanted, is at most the time the real plan must still take. The prices are tuned once, at
the root, by a subgradient ascent; a search node then reads its bound from a table: the wanted
rocks' prices and the walk's value at its state.

It is a relaxation over whole trips (a trip's first and last legs are paid once for all the
rocks it carries), which the per-visit and per-rock bounds are not, and needs no LP solver.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Iterator, Mapping, Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["TripCount", "WalkRelaxation"]

_INF = float("inf")


class WalkRelaxation:
    """The relaxed walk's values for fixed prices, and the tuning of those prices.

    ``places`` are the search's places ("start" first); ``ways`` the shortest travel between
    them; ``action`` each place's action seconds (paid on arriving); ``dests`` the
    destinations rocks go to (a site's name or home), ``home`` home's name;
    ``quarry_groups`` for each quarry the groups it can fill as (group, destination index);
    ``storage`` the rocks the robot holds."""

    def __init__(
        self,
        places: Sequence[str],
        ways: Mapping[tuple[str, str], int],
        action: Mapping[str, int],
        dests: Sequence[str],
        home: str,
        quarry_groups: Mapping[str, Sequence[tuple[int, int]]],
        groups: int,
        storage: int,
    ) -> None:
        self.places = list(places)
        self.index = {p: i for i, p in enumerate(self.places)}
        self.groups = groups
        self.home = home
        self.dests = list(dests)
        loads = [
            c for c in itertools.product(range(storage + 1), repeat=len(dests)) if sum(c) <= storage
        ]
        self.loads = loads
        self.load_index = {c: i for i, c in enumerate(loads)}
        n_places, n_loads = len(self.places), len(loads)
        # entering place b from a: the shortest way and b's action; nothing enters the start
        self.enter = np.full((n_places, n_places), _INF)
        for a in self.places:
            for b in self.places:
                if b != "start" and a != b:
                    # from the start at home with a full tank, the refuel may be free
                    free = a == "start" and b == home and ways[a, b] == 0
                    paid = 0 if free else action[b]
                    self.enter[self.index[a], self.index[b]] = ways[a, b] + paid
        # what an action at a site or at home leaves aboard: every rock for it handed over
        self.drop: dict[int, npt.NDArray[np.int64]] = {}
        for p in self.places:
            if p in self.dests:
                d = self.dests.index(p)
                self.drop[self.index[p]] = np.array(
                    [self.load_index[(*c[:d], 0, *c[d + 1 :])] for c in loads]
                )
        # a quarry's collects: from load L to L' >= L, with the groups that fill each dest
        self.quarry_groups = {self.index[q]: list(gs) for q, gs in quarry_groups.items()}
        self.quarry_moves: dict[int, list[tuple[int, int, tuple[tuple[int, int], ...]]]] = {}
        for qi, gs in self.quarry_groups.items():
            moves: list[tuple[int, int, tuple[tuple[int, int], ...]]] = []
            for li, c in enumerate(loads):
                room = storage - sum(c)
                for k in itertools.product(range(room + 1), repeat=len(gs)):
                    if sum(k) > room:
                        continue
                    after = list(c)
                    for (_, d), n in zip(gs, k, strict=True):
                        after[d] += n
                    taken = tuple((g, n) for (g, _), n in zip(gs, k, strict=True))
                    moves.append((li, self.load_index[tuple(after)], taken))
            self.quarry_moves[qi] = moves
        # the same as arrays: each collect's loads before and after, and its rocks per group
        self.quarry_from: dict[int, npt.NDArray[np.int64]] = {}
        self.quarry_to: dict[int, npt.NDArray[np.int64]] = {}
        self.quarry_earn: dict[int, npt.NDArray[np.float64]] = {}
        for qi, moves3 in self.quarry_moves.items():
            self.quarry_from[qi] = np.array([m[0] for m in moves3])
            self.quarry_to[qi] = np.array([m[1] for m in moves3])
            earn = np.zeros((len(moves3), groups))
            for row, (_, _, ks) in enumerate(moves3):
                for g, n in ks:
                    earn[row, g] += n
            self.quarry_earn[qi] = earn
        self.end = (self.index[home], self.load_index[(0,) * len(dests)])
        self.prices = np.zeros(groups)
        self.value: npt.NDArray[np.float64] = np.zeros((n_places, n_loads))
        self.after: npt.NDArray[np.float64] = np.zeros((n_places, n_loads))

    # -------------------------------------------------------------------- the relaxed walk

    def _solve(self, prices: npt.NDArray[np.float64]) -> bool:
        """The walk's least cost less earnings from every state to the end, for ``prices``
        (into ``value``: at a place, its action done; ``after``: on arriving, before it).
        False where some cycle earns more than it costs (no finite values)."""
        n_places, n_loads = self.enter.shape[0], len(self.loads)
        quarries = list(self.quarry_moves)
        mats = np.full((len(quarries), n_loads, n_loads), _INF)
        for i, qi in enumerate(quarries):
            earn = self.quarry_earn[qi] @ prices
            np.minimum.at(mats[i], (self.quarry_from[qi], self.quarry_to[qi]), -earn)
        drops = list(self.drop)
        drop_rows = np.array([self.drop[p] for p in drops]) if drops else None
        drop_at = np.array(drops)[:, None] if drops else None
        value = np.full((n_places, n_loads), _INF)
        value[self.end] = 0.0
        after = np.full((n_places, n_loads), _INF)
        enter = self.enter[:, :, None]
        for _ in range(n_places * n_loads + 2):
            if quarries:
                after[quarries] = (mats + value[quarries][:, None, :]).min(axis=2)
            if drop_rows is not None:
                after[drops] = value[drop_at, drop_rows]
            new = (enter + after[None, :, :]).min(axis=1)
            np.minimum(new, value, out=new)
            if new[self.end] < 0.0:
                return False  # a round trip from home that pays: no finite values
            if np.array_equal(new, value):
                self.value, self.after = value, after
                return bool(value[self.end] >= 0.0)
            value = new
        return False

    def tune(
        self, need: Sequence[int], start: str, load: Sequence[int], upper: float, rounds: int = 80
    ) -> float:
        """Prices that make the bound at the root as large as they can in ``rounds``
        subgradient steps (Polyak's, towards ``upper``, the best plan's remaining time), for
        the rocks still wanted (``need`` per group, 0 where not priced) and ``load`` aboard
        per destination. No price goes above what lets a cycle pay on its own, and a step
        that lets one pay is shortened. Returns the root's bound; keeps the best prices
        found."""
        need_v = np.array(need, dtype=float)
        best = -_INF
        best_prices = np.zeros(self.groups)
        prices = np.zeros(self.groups)
        if not self._solve(prices):
            return -_INF
        root = (self.index[start], self.load_index[tuple(load)])
        caps = np.zeros(self.groups)
        for g in np.flatnonzero(need_v > 0):
            caps[g] = self._cap(int(g), upper)
        # start from the caps, shrunk together until no cycle pays
        low, high = 0.0, 1.0
        if self._solve(caps):
            low = 1.0
        else:
            for _halving in range(6):
                mid = (low + high) / 2
                if self._solve(mid * caps):
                    low = mid
                else:
                    high = mid
        prices = low * caps
        self._solve(prices)
        scale, since_best = 1.0, 0
        for _ in range(rounds):
            bound = float(need_v @ prices + self.value[root])
            if bound > best + 1e-6:
                best, best_prices, since_best = bound, prices.copy(), 0
            else:
                since_best += 1
                if since_best >= 4:
                    scale, since_best = scale / 2, 0
            if upper - best < 1.0 or scale < 1e-3:
                break
            grad = need_v - self._walk_counts(root, prices)
            grad[(prices <= 0) & (grad < 0)] = 0.0
            grad[need_v == 0] = 0.0
            norm = float(grad @ grad)
            if norm == 0:
                break
            trial = np.minimum(
                caps, np.maximum(0.0, prices + scale * (upper - bound) / norm * grad)
            )
            if self._solve(trial):
                prices = trial
                continue
            # some cycle pays with two prices near their caps: go part of the way
            low, high = 0.0, 1.0
            for _halving in range(4):
                mid = (low + high) / 2
                if self._solve(prices + mid * (trial - prices)):
                    low = mid
                else:
                    high = mid
            if low == 0.0:
                scale /= 2
            prices = prices + low * (trial - prices)
            self._solve(prices)
        self.prices = best_prices
        self._solve(best_prices)
        return best

    def _cap(self, g: int, upper: float) -> float:
        """The highest price of group ``g`` alone (the others 0) that lets no cycle pay, to
        within a second: found by halving between 0 and ``upper``."""
        low, high = 0.0, max(upper, 1.0)
        prices = np.zeros(self.groups)
        while high - low > 1.0:
            prices[g] = (low + high) / 2
            if self._solve(prices):
                low = prices[g]
            else:
                high = prices[g]
        return low

    def _walk_counts(
        self, root: tuple[int, int], prices: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """The rocks of each group the cheapest walk from ``root`` collects (its subgradient)."""
        taken = np.zeros(self.groups)
        pi, li = root
        for _ in range(4 * len(self.places) * len(self.loads)):
            if (pi, li) == self.end:
                break
            nxt = int(np.argmin(self.enter[pi] + self.after[:, li]))
            pi = nxt
            if pi in self.quarry_moves:
                best_cost, best_move = _INF, None
                for a, b, ks in self.quarry_moves[pi]:
                    if a != li:
                        continue
                    cost = -sum(prices[g] * n for g, n in ks) + self.value[pi, b]
                    if cost < best_cost:
                        best_cost, best_move = cost, (b, ks)
                assert best_move is not None
                li = best_move[0]
                for g, n in best_move[1]:
                    taken[g] += n
            elif pi in self.drop:
                li = int(self.drop[pi][li])
        return taken

    # -------------------------------------------------------------------- the bound

    def bound(self, need: Sequence[int], at: str, load: Sequence[int]) -> float:
        """Seconds the plan still takes at least from place ``at`` (its action done) with
        ``load`` aboard per destination and ``need`` rocks still wanted per group."""
        value = self.value[self.index[at], self.load_index[tuple(load)]]
        return float(sum(n * p for n, p in zip(need, self.prices, strict=True)) + value)

    def bound_from(
        self, need: Sequence[int], entering: Mapping[str, float], load: Sequence[int]
    ) -> float:
        """The same from a point off the places (a martian met): ``entering`` gives the
        seconds from there into each place and its action."""
        li = self.load_index[tuple(load)]
        value = min(self.after[self.index[p], li] + s for p, s in entering.items())
        return float(sum(n * p for n, p in zip(need, self.prices, strict=True)) + value)


class TripCount:
    """A bound that counts whole trips home, for the exact search (:mod:`.task_search`).

    The rest of a plan is cut at its visits home into trips; each trip but the one under way
    starts at home with a full tank. A trip acts at a set of places P (quarries and sites), so
    it travels at least the quickest closed walk from home through P (``tour``), and it may
    bring home a storage of rocks for home at most, of the colours of P's quarries: every rock
    for home collected on a trip is unloaded at its end. A delivery hands over every rock
    aboard for its site, so the rocks a later delivery at that site hands over were collected
    after it: between two deliveries at a site in one trip lies a quarry, and a trip that
    delivers m times at site s travels at least (m - 1) round trips from s to its nearest
    quarry and the way from s home and back. A site with n rocks still to be handed over needs
    ceil(n / storage) deliveries in all; a quarry whose colour the other quarries' stock cannot
    supply must be visited; so must some quarry of every colour still to collect. A trip
    pays its collects (one for each quarry of P, and one between two deliveries at a site), its
    deliveries, its refuel, and can take no longer than a full tank.

    Whatever the plan, its trips are such trips (forgetting which rock is which, the stock
    beyond the visits it forces, and the order of trips), so the least sum over trip
    multisets that carry the rocks for home, make the deliveries and meet the visits is at
    most the time the plan still takes. It is a dynamic programme over (rocks for home per
    colour, deliveries per site, visits still owed), remembered across the search's nodes,
    where the walk relaxation (:class:`WalkRelaxation`) sees fractions of trips.

    ``ways`` are the shortest travel between places, ``quarries`` (name, colour) and
    ``sites`` those the search uses, ``shuttle`` each site's round trip to its nearest quarry
    of a colour ordered for it."""

    def __init__(
        self,
        ways: Mapping[tuple[str, str], int],
        home: str,
        quarries: Sequence[tuple[str, str]],
        sites: Sequence[str],
        shuttle: Mapping[str, int],
        colours: Sequence[str],
        durations: tuple[int, int, int],
        storage: int,
        capacity: int,
    ) -> None:
        self.ways = ways
        self.home = home
        self.quarry_names = [q for q, _ in quarries]
        self.sites = list(sites)
        self.places = [*self.quarry_names, *self.sites]
        self.colours = list(colours)
        self.quarry_colour = [self.colours.index(c) for _, c in quarries]
        self.colour_mask = [
            sum(1 << i for i, qc in enumerate(self.quarry_colour) if qc == c)
            for c in range(len(self.colours))
        ]
        self.shuttle = [shuttle[s] for s in self.sites]
        self.collect, self.deliver, self.refuel = durations
        self.storage = storage
        self.capacity = capacity
        n = len(self.places)
        # onward[mask][i]: the least travel from place i through every place of mask to home
        self.onward: list[list[float]] = [[_INF] * n for _ in range(1 << n)]
        for i, p in enumerate(self.places):
            self.onward[0][i] = ways[p, home]
        for mask in range(1, 1 << n):
            for i, p in enumerate(self.places):
                if mask >> i & 1:
                    continue
                self.onward[mask][i] = min(
                    ways[p, self.places[j]] + self.onward[mask & ~(1 << j)][j]
                    for j in range(n)
                    if mask >> j & 1
                )
        self.home_reach = [ways[home, p] for p in self.places] + [0]
        self._options: dict[
            tuple[object, ...], list[tuple[float, int, tuple[int, ...], tuple[int, ...]]]
        ] = {}
        self.memo: dict[tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]], float] = {}

    def reach_from(self, at: str) -> list[int]:
        """The least travel from place ``at`` into each place (home last)."""
        return [self.ways[at, p] for p in self.places] + [self.ways[at, self.home]]

    def _trips(
        self, reach: Sequence[float], limit: float, visits: tuple[int, ...]
    ) -> list[tuple[float, int, tuple[int, ...], tuple[int, ...]]]:
        """The trips from a point ``reach`` away from each place (home last), home rocks' room
        aside: (least seconds, quarries acted at as a mask, deliveries per site, the colours
        of those quarries), cheapest
        first, at most ``visits`` deliveries per site, none longer than ``limit``."""
        key = (tuple(reach), limit, visits)
        known = self._options.get(key)
        if known is not None:
            return known
        nq, n = len(self.quarry_names), len(self.places)
        options: list[tuple[float, int, tuple[int, ...], tuple[int, ...]]] = []
        for counts in itertools.product(*(range(v + 1) for v in visits)):
            site_mask = sum(1 << (nq + k) for k, m in enumerate(counts) if m)
            for qmask in range(1 << nq):
                mask = qmask | site_mask
                if mask == 0:
                    travel = float(reach[n])
                else:
                    travel = min(
                        reach[i] + self.onward[mask & ~(1 << i)][i]
                        for i in range(n)
                        if mask >> i & 1
                    )
                for k, m in enumerate(counts):
                    if m:
                        s = self.sites[k]
                        travel = max(
                            travel,
                            reach[nq + k] + (m - 1) * self.shuttle[k] + self.ways[s, self.home],
                        )
                collects = max([bin(qmask).count("1"), *(m - 1 for m in counts)])
                seconds = travel + collects * self.collect + sum(counts) * self.deliver
                if seconds <= limit:
                    colours = {self.quarry_colour[i] for i in range(nq) if qmask >> i & 1}
                    options.append((seconds + self.refuel, qmask, counts, tuple(sorted(colours))))
        options.sort()
        self._options[key] = options
        return options

    def _step(
        self,
        options: Sequence[tuple[float, int, tuple[int, ...], tuple[int, ...]]],
        home: tuple[int, ...],
        visits: tuple[int, ...],
        owed: tuple[int, ...],
        room: int,
        pivot: bool,
    ) -> float:
        """The least cost of one trip of ``options`` taking ``room`` rocks for home at most,
        and the cheapest trips after it. With ``pivot`` (trips from home, whose order is
        free) only the trips that serve the first thing still owed are tried: some trip of
        every plan serves it, and it may as well come first."""
        useful = 0
        for c, n in enumerate(home):
            if n:
                useful |= self.colour_mask[c]
        for r in owed:
            useful |= r
        first_colour, first_site, first_owed = -1, -1, 0
        if pivot:
            first_colour = next((c for c, n in enumerate(home) if n), -1)
            if first_colour < 0:
                first_site = next((k for k, v in enumerate(visits) if v), -1)
                if first_site < 0 and owed:
                    first_owed = owed[0]
        best = _INF
        for seconds, qmask, counts, colours in options:
            if seconds >= best:
                break
            if qmask & ~useful:
                continue  # a quarry that brings nothing owed: the same trip without it is cheaper
            if first_site >= 0 and not counts[first_site]:
                continue
            if first_owed and not qmask & first_owed:
                continue
            wanted = [c for c in colours if home[c]]
            if first_colour >= 0 and first_colour not in wanted:
                continue
            meets = tuple(r for r in owed if not r & qmask)
            visits2 = tuple(v - m for v, m in zip(visits, counts, strict=True))
            take = min(room, sum(home[c] for c in wanted))
            at_least = wanted.index(first_colour) if first_colour >= 0 else -1
            for amounts in _shares_of(tuple(home[c] for c in wanted), take):
                if at_least >= 0 and not amounts[at_least]:
                    continue
                home2 = list(home)
                for c, k in zip(wanted, amounts, strict=True):
                    home2[c] -= k
                value = seconds + self.rest(tuple(home2), visits2, meets)
                if value < best:
                    best = value
        return best

    def rest(self, home: tuple[int, ...], visits: tuple[int, ...], owed: tuple[int, ...]) -> float:
        """The least seconds of trips from home that bring ``home`` rocks per colour, make
        ``visits`` deliveries per site and act at a quarry of each mask of ``owed``."""
        if not any(home) and not any(visits) and not owed:
            return 0.0
        key = (home, visits, owed)
        known = self.memo.get(key)
        if known is not None:
            return known
        self.memo[key] = _INF  # a state is not its own successor; guards the recursion
        options = self._trips(self.home_reach, self.capacity, visits)
        value = self._step(options, home, visits, owed, self.storage, True)
        self.memo[key] = value
        return value

    def bound(
        self,
        reach: Sequence[float] | None,
        room: int,
        home: tuple[int, ...],
        visits: tuple[int, ...],
        owed: tuple[int, ...],
    ) -> float:
        """Seconds the plan still takes at least: from home (``reach`` None) or on a trip
        under way, ``reach`` away from each place (home last), with ``room`` for rocks for
        home."""
        if reach is None:
            return self.rest(home, visits, owed)
        options = self._trips(reach, _INF, visits)
        return self._step(options, home, visits, owed, room, False)


@functools.lru_cache(maxsize=65536)
def _shares_of(limits: tuple[int, ...], total: int) -> tuple[tuple[int, ...], ...]:
    """:func:`_shares` remembered: the search asks for the same few again and again."""
    return tuple(_shares(limits, total))


def _shares(limits: Sequence[int], total: int) -> Iterator[tuple[int, ...]]:
    """Every way to take ``total`` rocks, at most ``limits[i]`` of kind i."""
    if not limits:
        if total == 0:
            yield ()
        return
    first, rest = limits[0], limits[1:]
    most_rest = sum(rest)
    for k in range(max(0, total - most_rest), min(first, total) + 1):
        for tail in _shares(rest, total - k):
            yield (k, *tail)
