% A straightforward encoding of the task planner, kept for comparison with task.lp: the plan is
% drawn stop by stop (trips of numbered stops, each stop a place and what is done there) and
% fuel is summed over each trip, instead of choosing among trips whose routes are known.
% It reads only the situation facts (location/1, travel/3, quarry/3, order/4, fuel/1,
% capacity/1, storage/1, duration/2; it ignores rocks aboard and martians). Measured with
% `atlantis plan task INSTANCE --encoding planners/asp/task_steps.lp --time-limit 60`: it finds
% plans at once but proves none optimal within a minute at 5 orders (docs/planners.md).
%
% Output: visit(K,I,Place) stop I of trip K; take(K,I,Order,N); drop(K,I,Order).

#const tours=6.
#const stops=6.
tour(1..tours). slot(1..stops).
need(O,N) :- order(O,_,N,_).

% stops: tour K, slot I visits a place other than home; slots packed to the front
{ visit(K,I,L) : location(L), not home(L), not start(L) } 1 :- tour(K), slot(I).
used(K,I) :- visit(K,I,_).
:- used(K,I), I > 1, not used(K,I-1).
tourused(1).
tourused(K) :- used(K,1).
:- tourused(K), K > 2, not tourused(K-1).
:- visit(K,I,L), visit(K,I+1,L).

at(1,0,S) :- start(S).
at(K,0,H) :- home(H), tour(K), K > 1.
at(K,I,L) :- visit(K,I,L).
last(K,I) :- at(K,I,_), not used(K,I+1), tourused(K).
leg(K,I,A,B) :- at(K,I-1,A), visit(K,I,B).
leg(K,I+1,A,H) :- last(K,I), at(K,I,A), home(H), A != H.

% actions: take rocks of an order's colour at a quarry; drop them at its destination
maxtake(O,M) :- need(O,N), storage(S), M = #min{N;S}.
{ take(K,I,O,N) : maxtake(O,M), N = 1..M } 1 :- visit(K,I,Q), quarry(Q,C,_), order(O,C,_,_).
taken(K,I,O) :- take(K,I,O,_).
got(K,O,X) :- tour(K), order(O,_,_,_), X = #sum{ N,I : take(K,I,O,N) }, X > 0.
{ drop(K,I,O) } :- visit(K,I,D), order(O,_,_,D), got(K,O,_).
dropat(K,O,I) :- drop(K,I,O).
dropat(K,O,I+1) :- got(K,O,_), order(O,_,_,H), home(H), last(K,I).
:- got(K,O,_), #count{ I : dropat(K,O,I) } != 1.
:- dropat(K,O,I), take(K,J,O,_), J >= I.
acts(K,I) :- taken(K,I,_).
acts(K,I) :- drop(K,I,_).
:- visit(K,I,_), not acts(K,I).

% storage never exceeded
dropped(K,I,O) :- dropat(K,O,J), slot(I), J <= I.
:- tour(K), slot(I), storage(S), #sum{ N,J,O : take(K,J,O,N), J <= I, not dropped(K,I,O) } > S.

% rocks never taken that a quarry does not have; never more than ordered
:- quarry(Q,_,R), #sum{ N,K,I,O : take(K,I,O,N), visit(K,I,Q) } > R.
:- need(O,M), #sum{ N,K,I : take(K,I,O,N) } > M.

% time, and fuel: every tour ends at home within the fuel it starts with
cost(K,leg,I,T) :- leg(K,I,A,B), travel(A,B,T).
cost(K,collect,I,T) :- taken(K,I,_), duration(collect,T).
cost(K,deliver,I,T) :- drop(K,I,_), duration(deliver,T).
cost(K,refuel,0,T) :- tourused(K), duration(refuel,T).
:- fuel(F), #sum{ T,W,I : cost(1,W,I,T), W != refuel } > F.
:- tour(K), K > 1, tourused(K), capacity(F), #sum{ T,W,I : cost(K,W,I,T), W != refuel } > F.

% symmetry: tours after the first in order of their first stop
:- visit(K,1,A), visit(K+1,1,B), K > 1, B < A.

#maximize{ N@2,K,O : got(K,O,N) }.
#minimize{ T@1,K,W,I : cost(K,W,I,T) }.
#show visit/3.
#show take/4.
#show drop/3.
