% The corridor topology planner of Experiment 4 (Gat 1991, section 5.4.4).
%
% The robot remembers the narrow passages it has driven through (corridors) and the legs it drove
% between them (transitions).  This program finds the cheapest route from the robot to the goal
% over that remembered ground and over unknown ground, where a leg over unknown ground costs more
% than its length.  Its answer is the route and, as in the thesis, "a set of constraints on the
% spins of the NaTs that surround the corridor[s]".
%
% Units: centimetres, integers.  atlantis.deliberative.corridor_planner.corridor_facts writes
% the facts; every distance is precomputed there, so grounding stays small.
%
% INPUT FACTS
%   boulder(B,X,Y,R).         a boulder the robot knows: centre (X,Y), radius R.
%   corridor(C,L,R).          corridor C lies between boulders L and R.  L is the one on the left,
%                             R the one on the right, when driving from C's entry to its exit; the
%                             program re-derives the sides from the coordinates (side/3 below).
%   entry(C,X,Y). exit(C,X,Y).   where the robot came into and left corridor C when recording it.
%   length(C,D).              the distance from entry to exit: the cost of traversing C.
%   transition(A,EA,B,EB,D).  the robot drove D from end EA of corridor A to end EB of corridor B
%                             (EA, EB in {entry, exit}; usually A's exit to B's entry).  Recorded
%                             ground: it may be driven either way for D.
%   unknown(P,Q,D).           the shortest way from point P to point Q round the known boulders is
%                             D long (given once for each unordered pair, P before Q).  Points are
%                             start, goal, end(C,entry) and end(C,exit).
%   penalty(P).               a leg over unknown ground costs D*P/100 (P = 150: 1.5 times).
%   start(X,Y). goal(X,Y).    where the robot is and where it is going (for the reader: every
%                             distance from them is already in unknown/3).
%
% OUTPUT (shown)
%   go(C,Dir).                the route traverses corridor C, Dir = forward (entry to exit) or
%                             backward (exit to entry).
%   leg(P,Q,Kind,K).          the route drives from point P to point Q over Kind ground
%                             (recorded or unknown) at cost K.  Legs and traversals alternate:
%                             start, leg, corridor, leg, ..., corridor, leg, goal.  The Python
%                             side orders them by following the points from start.
%   spin(B,S).                the NaT of boulder B must have spin S, clockwise or counterclockwise.
%
% SPIN CONVENTION (thesis, 5.3.1): a clockwise spin means the robot passes to the LEFT of the
% obstacle, a counterclockwise spin that it passes to the RIGHT.  Passing between L and R the
% robot has L on its left, so it passes to the right of L: L is counterclockwise and R clockwise.
% Driving the corridor backward swaps its sides, and so the spins.

% ---- points and the arcs between them -------------------------------------------------------

point(start). point(goal).
point(end(C,entry)) :- corridor(C,_,_).
point(end(C,exit)) :- corridor(C,_,_).

% A boulder is on the left of a corridor when it is to the left of the entry->exit direction:
% the cross product (exit - entry) x (boulder - entry) is positive.
beside(C,B) :- corridor(C,B,_).
beside(C,B) :- corridor(C,_,B).
cross(C,B,(X1-X0)*(Y-Y0) - (Y1-Y0)*(X-X0)) :-
    beside(C,B), boulder(B,X,Y,_), entry(C,X0,Y0), exit(C,X1,Y1).
side(C,B,left) :- cross(C,B,Z), Z > 0.
side(C,B,right) :- cross(C,B,Z), Z < 0.

% Legs over recorded ground, either way.
arc(end(A,EA),end(B,EB),recorded,D) :- transition(A,EA,B,EB,D).
arc(end(B,EB),end(A,EA),recorded,D) :- transition(A,EA,B,EB,D).

% Legs over unknown ground, either way, penalised.  Never between the two ends of one corridor:
% that ground is the corridor itself.  Nothing arrives at start or leaves goal.
unknown_arc(P,Q,D) :- unknown(P,Q,D).
unknown_arc(Q,P,D) :- unknown(P,Q,D).
arc(P,Q,unknown,D*F/100) :- unknown_arc(P,Q,D), penalty(F),
                            P != goal, Q != start, not same_corridor(P,Q).
same_corridor(end(C,E1),end(C,E2)) :- point(end(C,E1)), point(end(C,E2)).

% ---- the route ------------------------------------------------------------------------------

{ go(C,forward) ; go(C,backward) } 1 :- corridor(C,_,_).

% Among the parallel arcs between two points (recorded and unknown) only the cheapest is a
% candidate; a route never gains by the dearer one.
cheaper(P,Q,K) :- arc(P,Q,_,K), arc(P,Q,_,K2), K2 < K.
best(P,Q,K) :- arc(P,Q,_,K), not cheaper(P,Q,K).
first_kind(P,Q,recorded) :- best(P,Q,K), arc(P,Q,recorded,K).
first_kind(P,Q,unknown) :- best(P,Q,K), arc(P,Q,unknown,K), not arc(P,Q,recorded,K).
% A leg P->Q costing no less than going from P straight to the goal, or than coming to Q
% straight from start, is never needed: cutting the route short there costs no more, and drops
% spin constraints rather than adding any. (The direct leg start->goal always stays.)
dominated(P,Q) :- best(P,Q,K), best(P,goal,KG), Q != goal, K >= KG.
dominated(P,Q) :- best(P,Q,K), best(start,Q,KS), P != start, K >= KS.
{ leg(P,Q,T,K) } :- best(P,Q,K), first_kind(P,Q,T), not dominated(P,Q).

% Where a traversal starts and ends.
go_from(end(C,entry),C) :- go(C,forward).
go_to(end(C,exit),C) :- go(C,forward).
go_from(end(C,exit),C) :- go(C,backward).
go_to(end(C,entry),C) :- go(C,backward).

% Exactly one leg leaves start and one arrives at goal.
:- not 1 { leg(start,Q,T,K) : leg(start,Q,T,K) } 1.
:- not 1 { leg(P,goal,T,K) : leg(P,goal,T,K) } 1.

% At a corridor's end the route alternates: a leg arrives and the corridor is driven from here,
% or the corridor is driven to here and a leg leaves.  Nothing else touches the point.
leg_in(P) :- leg(_,P,_,_).
leg_out(P) :- leg(P,_,_,_).
:- point(P), P != start, P != goal, 2 { leg(X,P,T,K) : leg(X,P,T,K) }.
:- point(P), P != start, P != goal, 2 { leg(P,Y,T,K) : leg(P,Y,T,K) }.
:- leg_in(P), P != goal, not go_from(P,_).
:- go_from(P,_), not leg_in(P).
:- go_to(P,_), not leg_out(P).
:- leg_out(P), P != start, not go_to(P,_).

% Connected: every part of the route is reached from start (no detached loops).
reach(start).
reach(Q) :- reach(P), leg(P,Q,_,_).
reach(end(C,E2)) :- reach(P), go_from(P,C), go_to(end(C,E2),C).
:- leg(P,_,_,_), not reach(P).
:- go(C,_), go_from(P,C), not reach(P).
:- not reach(goal).

% ---- spins ----------------------------------------------------------------------------------

spin(B,counterclockwise) :- go(C,forward), side(C,B,left).
spin(B,clockwise) :- go(C,forward), side(C,B,right).
spin(B,clockwise) :- go(C,backward), side(C,B,left).
spin(B,counterclockwise) :- go(C,backward), side(C,B,right).

% One NaT has one spin: a route whose corridors would turn a boulder both ways is no route.
:- spin(B,clockwise), spin(B,counterclockwise).

% ---- cost -----------------------------------------------------------------------------------

#minimize { K,leg,P,Q : leg(P,Q,_,K) ; K,corridor,C : go(C,_), length(C,K) }.

#show go/2.
#show leg/4.
#show spin/2.
