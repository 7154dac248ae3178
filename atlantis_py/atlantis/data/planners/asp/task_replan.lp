% task.lp for multi-shot replanning (clingo's incremental interface): the same model, split so
% that a replan after one changed fact does not reground the world.
%
% The part "base" holds what stays while the robot works: the quarries and the storage. A
% quarry's stock is an external atom, stock(Q,R) for R = 0..its rocks at the start, so a quarry
% running short is an assignment, not a new grounding; so is a class's count of parts, the
% external parts(K,N) for N below its limit klim(G,K,C) (C - 1 parts at most).
%
% The home trips (trip/4, carries/3, takes/3 as in task.lp) come in *world generations*: part
% "homes(g)" grounds the trips generation g adds (the first generation every one; a later one,
% after an order arrived, only those that carry more parts of some class than were ground
% before) and lengthens the chains of trips that may now be made more often: hmore(g,T,A,B),
% home trip T made A..B times is new in generation g. A class first seen in generation g has
% klim(g,K,C). The loads a first trip by way of a martian may carry come with the generations
% too (vtrip/2, vcarries/3, vtakes/3, vroute/2 their set of quarries and sites, vbatch(g,T)
% those a later generation adds).
%
% The part "situation(k)" is grounded once for every new situation of the robot (where it is,
% and whether home and full), with its first trips as ftrip/5, fcarries/4, ftakes/4, fphoto/4,
% fkeeps/2, fdelivers_aboard/3 and fkept_aboard/2, all carrying the situation's number K; only
% the current one is switched on through the external now(K). Its first trips are every one a
% full tank allows; the fuel there is switches them on and off (the external usable(K,T)).
%
% The sums over every trip (one first trip; no class's parts carried more often than there are;
% no quarry taken below zero) are ground with the situation, and hold *hooks* for the world
% generations to come (hook(K,B)): external atoms "generation B adds at least E parts of class
% K" (hk/3 for its home trips, fk/4 for the situation's first trips), "at least E rocks from
% quarry Q" (ht/3, ft/4) and "at least E first trips" (fone/3), false until generation B
% defines them from its own trips. So an arriving order grounds only its own trips and what
% they add (part "firsts(k,g)" for the current situation), not the sums again; when the hooks
% run out the situation is ground afresh.
%
% Where the martian is only decides which route sets are within the fuel and what they cost,
% and that is a truth-value flip, not a grounding: for each slot J and route set R (rset(G,R),
% those generation G adds), the external mok(J,R) says the fuel there is covers the quickest
% route over R by way of the martian in slot J, and the externals mbit(J,R,B) spell its cost
% (seconds less the photograph's worth) in two's complement, bit B weighing mbw(B,W) seconds
% (the top bit negative), so the objective reads the cost from the bits that are true.
%
% Output: first(K,T) the first trip of situation K, or via(K,J,T) a trip by way of the martian
% in slot J carrying loads T; more(T,I) home trip T made at least I times.

#program base.
#external stock(Q,R) : quarry(Q,_,M), R = 0..M.

#program homes(g).
#external parts(K,N) : klim(g,K,C), N = 0..C-1.
#external mok(J,R) : vslot(J), rset(g,R).
#external mbit(J,R,B) : vslot(J), rset(g,R), mbw(B,_).
{ more(T,I) } :- hmore(g,T,A,B), I = A..B.
:- hmore(g,T,A,B), more(T,I), I = A..B, I > 1, not more(T,I-1).

#maximize{ L@2,T,I : hmore(g,T,A,B), I = A..B, more(T,I), trip(T,home,_,L) }.
#minimize{ C@1,T,I : hmore(g,T,A,B), I = A..B, more(T,I), trip(T,home,C,_) }.

% what this generation's home trips add to the classes and quarries known before it, at least
% E, for E up to what they can add or the sum needs (hkc/3, htc/3): the hooks
hk(g,K,E) :- hkc(g,K,C), E = 1..C,
   #sum{ M,T,I : hmore(g,T,A,B), I = A..B, more(T,I), carries(T,K,M) } >= E.
ht(g,Q,E) :- htc(g,Q,C), E = 1..C,
   #sum{ N,T,I : hmore(g,T,A,B), I = A..B, more(T,I), takes(T,Q,N) } >= E.

% An order slot: home trips that carry an arriving order's rocks alone (strip(T,S,Q,D): slot
% S's rocks from quarry Q to destination D, the slot's class its rocks as parts of one), usable
% while the slot is open for Q and D, so that the order's first plan needs no grounding.
#program slots.
#external sopen(S,Q,D) : strip(_,S,Q,D).
:- more(T,1), strip(T,S,Q,D), not sopen(S,Q,D).

#program situation(k).
#external now(k).
#external usable(k,T) : ftrip(k,T,first,_,_).
% a martian is in slot J, so trips by way of it may be chosen
#external slot(k,J) : vslot(J).
#external hk(B,K,E) : hook(k,B), klim(_,K,C), E = 1..C.
#external fk(B,k,K,E) : hook(k,B), klim(_,K,C), E = 1..C.
% (a quarry with rocks enough for every rock of its colour wanted needs no hooks: shook(K,Q))
#external ht(B,Q,E) : hook(k,B), shook(k,Q), quarry(Q,_,R), E = 1..R+1.
#external ft(B,k,Q,E) : hook(k,B), shook(k,Q), quarry(Q,_,R), E = 1..R+1.
#external fone(B,k,E) : hook(k,B), E = 1..2.

{ first(k,T) : ftrip(k,T,first,_,_), usable(k,T) ; via(k,J,T) : vtrip(T,_), slot(k,J) } :- now(k).
% the route set of the trip by way of the martian in slot J: within the fuel, at its cost
viaroute(k,J,R,s) :- via(k,J,T), vroute(T,R).
:- viaroute(k,J,R,s), not mok(J,R).
% its cost bit by bit, mcost(k,J,B,s) bit B of the chosen set's, read off its externals by
% constraints (one atom a bit, not one a bit and route set: a smaller program to solve)
vused(k,J,s) :- viaroute(k,J,R,s).
{ mcost(k,J,B,s) } :- vused(k,J,s), mbw(B,_).
:- viaroute(k,J,R,s), mbit(J,R,B), not mcost(k,J,B,s).
:- viaroute(k,J,R,s), mcost(k,J,B,s), not mbit(J,R,B).

:- now(k), #count{ T : first(k,T) ; v(J,T) : via(k,J,T) ; x(B,E) : hook(k,B), fone(B,k,E) } != 1.

% no class's parts carried more often than there are parts
:- now(k), klim(_,K,_),
   #sum{ M,T,0 : first(k,T), fcarries(k,T,K,M) ; M,v(J,T),0 : via(k,J,T), vcarries(T,K,M) ;
         M,T,I : more(T,I), carries(T,K,M) ; 1,h,B,E : hook(k,B), hk(B,K,E) ;
         1,f,B,E : hook(k,B), fk(B,k,K,E) ; -N,n,N : parts(K,N) } > 0.

% rocks never taken that a quarry does not have now
:- now(k), quarry(Q,_,_),
   #sum{ N,T,0 : first(k,T), ftakes(k,T,Q,N) ; N,v(J,T),0 : via(k,J,T), vtakes(T,Q,N) ;
         N,T,I : more(T,I), takes(T,Q,N) ; 1,h,B,E : hook(k,B), shook(k,Q), ht(B,Q,E) ;
         1,f,B,E : hook(k,B), shook(k,Q), ft(B,k,Q,E) ; -R,s,R : stock(Q,R) } > 0.

% rocks kept aboard take room on every home trip
:- first(k,F), fkeeps(k,F), more(T,1), trip(T,_,_,L), storage(S), fkept_aboard(k,A), L > S - A.

% every term names its trip, so that no two parts' objective elements coincide
#maximize{ L@2,k,T : first(k,T), ftrip(k,T,_,_,L) ; N@2,k,a,T : first(k,T), fdelivers_aboard(k,T,N) ;
           L@2,k,v(J,T) : via(k,J,T), vtrip(T,L) ; N@2,k,a,v(J,T) : via(k,J,T), vdelivers_aboard(N) }.
#minimize{ C@1,k,T : first(k,T), ftrip(k,T,_,C,_) ; -V@1,k,p,T : first(k,T), fphoto(k,T,_,V) ;
           W@1,k,m,J,B,s : mcost(k,J,B,s), mbw(B,W) }.

% What world generation g adds to situation k: its first trips (fnew(K,G,T)) and loads by way
% of a martian, the hooks they define, and the sums of the classes new in g.
#program firsts(k,g).
#external usable(k,T) : fnew(k,g,T).
% the hooks of the classes new in g, for the generations after it
#external hk(B,K,E) : hook(k,B), B > g, klim(g,K,C), E = 1..C.
#external fk(B,k,K,E) : hook(k,B), B > g, klim(g,K,C), E = 1..C.
{ first(k,T) : fnew(k,g,T), ftrip(k,T,first,_,_), usable(k,T) ;
  via(k,J,T) : vbatch(g,T), vtrip(T,_), slot(k,J) } :- now(k).
viaroute(k,J,R,g) :- via(k,J,T), vbatch(g,T), vroute(T,R).
:- viaroute(k,J,R,g), not mok(J,R).
vused(k,J,g) :- viaroute(k,J,R,g).
{ mcost(k,J,B,g) } :- vused(k,J,g), mbw(B,_).
:- viaroute(k,J,R,g), mbit(J,R,B), not mcost(k,J,B,g).
:- viaroute(k,J,R,g), mcost(k,J,B,g), not mbit(J,R,B).

fone(g,k,E) :- E = 1..2, #count{ T : fnew(k,g,T), first(k,T) ; v(J,T) : vbatch(g,T), via(k,J,T) } >= E.
fk(g,k,K,E) :- fkc(k,g,K,C), E = 1..C,
   #sum{ M,T : fnew(k,g,T), first(k,T), fcarries(k,T,K,M) ;
         M,v(J,T) : vbatch(g,T), via(k,J,T), vcarries(T,K,M) } >= E.
ft(g,k,Q,E) :- ftc(k,g,Q,C), E = 1..C,
   #sum{ N,T : fnew(k,g,T), first(k,T), ftakes(k,T,Q,N) ;
         N,v(J,T) : vbatch(g,T), via(k,J,T), vtakes(T,Q,N) } >= E.

:- now(k), klim(g,K,_),
   #sum{ M,T,0 : first(k,T), fcarries(k,T,K,M) ; M,v(J,T),0 : via(k,J,T), vcarries(T,K,M) ;
         M,T,I : more(T,I), carries(T,K,M) ; 1,h,B,E : hook(k,B), B > g, hk(B,K,E) ;
         1,f,B,E : hook(k,B), B > g, fk(B,k,K,E) ; -N,n,N : parts(K,N) } > 0.

:- first(k,F), fkeeps(k,F), more(T,1), hmore(g,T,1,_), trip(T,_,_,L), storage(S),
   fkept_aboard(k,A), L > S - A.
:- fnew(k,g,F), first(k,F), fkeeps(k,F), more(T,1), trip(T,_,_,L), storage(S),
   fkept_aboard(k,A), L > S - A.

#maximize{ L@2,k,T : fnew(k,g,T), first(k,T), ftrip(k,T,_,_,L) ;
           N@2,k,a,T : fnew(k,g,T), first(k,T), fdelivers_aboard(k,T,N) ;
           L@2,k,v(J,T) : vbatch(g,T), via(k,J,T), vtrip(T,L) ;
           N@2,k,a,v(J,T) : vbatch(g,T), via(k,J,T), vdelivers_aboard(N) }.
#minimize{ C@1,k,T : fnew(k,g,T), first(k,T), ftrip(k,T,_,C,_) ;
           -V@1,k,p,T : fnew(k,g,T), first(k,T), fphoto(k,T,_,V) ;
           W@1,k,m,J,B,g : mcost(k,J,B,g), mbw(B,W) }.

#show first/2.
#show via/3.
#show more/2.
