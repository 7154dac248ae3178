% task.lp for multi-shot replanning (clingo's incremental interface): the same model, split so
% that a replan after one changed fact does not reground the world.
%
% The part "base" holds what stays while the robot works: the home trips (trip/4, carries/3,
% takes/3, most/2 as in task.lp), the classes, the quarries and the storage; it is grounded
% once. A quarry's stock is an external atom, stock(Q,R) for R = 0..its rocks at the start, so a
% quarry running short is an assignment, not a new grounding. The part "situation" is grounded
% once for every new situation of the robot (where it is, and whether home and full), with its
% first trips as ftrip/5, fcarries/4, ftakes/4, fphoto/4, fkeeps/2, fdelivers_aboard/3 and
% fkept_aboard/2, all carrying the situation's number K; only the current one is switched on
% through the external now(K), so the other situations' rules fall silent (one seen before is
% switched on again). Its first trips are every one a full tank allows; the fuel there is
% switches them on and off (the external usable(K,T)), so fuel never grounds anything.
%
% The loads a first trip by way of a martian may carry are ground once too, in "base" (vtrip/2,
% vcarries/3, vtakes/3, vroute/2 its set of quarries and sites, vdelivers_aboard/1, vslot/1 the
% martian slots): where the martian is only decides which route sets are within the fuel and
% what they cost, and that is a small part, "martian", of facts about the route sets.
%
% Output: first(K,T) the first trip of situation K, or via(K,J,T) a trip by way of the martian
% in slot J carrying loads T; times(T,N) home trip T made N times.

#program base.
#external stock(Q,R) : quarry(Q,_,M), R = 0..M.

{ more(T,I) } :- trip(T,home,_,_), most(T,M), I = 1..M.
:- more(T,I), I > 1, not more(T,I-1).
times(T,N) :- more(T,N), not more(T,N+1).

#maximize{ L@2,T,I : more(T,I), trip(T,home,_,L) }.
#minimize{ C@1,T,I : more(T,I), trip(T,home,C,_) }.

#program situation(k).
#external now(k).

% a first trip is usable while the fuel covers it: lower fuel switches trips off, no grounding
#external usable(k,T) : ftrip(k,T,first,_,_).
% a martian is in slot J (part martian below), so trips by way of it may be chosen
#external slot(k,J) : vslot(J).
1 { first(k,T) : ftrip(k,T,first,_,_), usable(k,T) ; via(k,J,T) : vtrip(T,_), slot(k,J) } 1
  :- now(k).
% the route set of the trip by way of the martian in slot J: what the martian's part judges
viaroute(k,J,R) :- via(k,J,T), vroute(T,R).

% no class's parts carried more often than there are parts
:- now(k), class(K,N,_),
   #sum{ M,T,0 : first(k,T), fcarries(k,T,K,M) ; M,v(J,T),0 : via(k,J,T), vcarries(T,K,M) ;
         M,T,I : more(T,I), carries(T,K,M) } > N.

% rocks never taken that a quarry does not have now
:- now(k), stock(Q,R),
   #sum{ N,T,0 : first(k,T), ftakes(k,T,Q,N) ; N,v(J,T),0 : via(k,J,T), vtakes(T,Q,N) ;
         N,T,I : more(T,I), takes(T,Q,N) } > R.

% rocks kept aboard take room on every home trip
:- first(k,F), fkeeps(k,F), more(T,1), trip(T,_,_,L), storage(S), fkept_aboard(k,A), L > S - A.

#maximize{ L@2,k,T : first(k,T), ftrip(k,T,_,_,L) ; N@2,k,a : first(k,T), fdelivers_aboard(k,T,N) ;
           L@2,k,v(J,T) : via(k,J,T), vtrip(T,L) ; N@2,k,a : via(k,J,T), vdelivers_aboard(N) }.
#minimize{ C@1,k,T : first(k,T), ftrip(k,T,_,C,_) ; -V@1,k,p : first(k,T), fphoto(k,T,_,V) }.

% A martian where it is now, in slot j of situation k: the routes by way of it (mroute(P,R,C):
% route set R costs C seconds less the photograph's worth, and the fuel there is covers it),
% ground afresh when it moves while everything above stays. Only the part switched on through
% mon(P) speaks.
#program martian(p,k,j).
#external mon(p).
:- mon(p), viaroute(k,j,R), not mroute(p,R,_).
#minimize{ C@1,p,R : mon(p), viaroute(k,j,R), mroute(p,R,C) }.

#show first/2.
#show via/3.
#show times/2.
