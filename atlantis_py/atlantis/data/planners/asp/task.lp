% The task planner of Experiment 3 (thesis 5.4.3): which trips to make, and whether to
% photograph a martian on the way; optimal under the objective at the end.
%
% Fuel burns with time and the home base refills it, so a plan is a set of trips that each end
% at home: one first trip from where the robot is, with the fuel it has (perhaps by way of a
% martian), and home trips from the base with a full tank, made in any order. The trips worth
% considering come with the instance (atlantis.deliberative.trip_candidates): each carries some
% parts (the rocks of an order that travel together) from given quarries, along the quickest
% route over those quarries and the parts' destinations, and has been checked to keep home
% within reach of its fuel at every stop and to fit the storage. Parts of one colour, size and
% destination form a class and are interchangeable, so a trip says how many parts of each class
% it carries, and a home trip may be made more than once. This program chooses among the trips:
% no class's parts carried twice, no quarry taken below zero, the most rocks delivered, then the
% least time, a photograph counting as the seconds it is worth.
%
% Input facts
%   storage(S)                rocks the robot holds at once
%   aboard_total(N)           rocks already aboard
%   kept_aboard(N)            rocks a keeps trip leaves aboard (those for sites; those for
%                             home are unloaded)
%   quarry(Q,Colour,Rocks)    rocks a quarry has now
%   class(K,Parts,Rocks)      Parts interchangeable parts of Rocks rocks each
%   trip(T,Kind,Seconds,Load) Kind first or home; Seconds from departure until unloaded and
%                             refuelled at home; Load rocks collected
%   carries(T,K,N)            trip T carries N parts of class K
%   takes(T,Q,N)              trip T takes N rocks from quarry Q
%   most(T,N)                 home trip T can be made at most N times
%   photo(T,M,Value)          trip T photographs martian M first, worth Value seconds
%   keeps(T)                  first trip T only goes home and keeps the rocks aboard for sites
%   delivers_aboard(T,N)      first trip T delivers N of the rocks aboard
%
% Output
%   first(T)                  the first trip
%   times(T,N)                home trip T is made N times

1 { first(T) : trip(T,first,_,_) } 1.

% "home trip T at least I times", a chain, so a count is a set of atoms
{ more(T,I) } :- trip(T,home,_,_), most(T,M), I = 1..M.
:- more(T,I), I > 1, not more(T,I-1).

% no class's parts carried more often than there are parts
:- class(K,N,_), #sum{ M,T,0 : first(T), carries(T,K,M) ; M,T,I : more(T,I), carries(T,K,M) } > N.

% rocks never taken that a quarry does not have
:- quarry(Q,_,R), #sum{ N,T,0 : first(T), takes(T,Q,N) ; N,T,I : more(T,I), takes(T,Q,N) } > R.

% rocks kept aboard take room on every home trip
:- first(F), keeps(F), more(T,1), trip(T,_,_,L), storage(S), kept_aboard(A), L > S - A.

#maximize{ L@2,T,0 : first(T), trip(T,_,_,L) ; L@2,T,I : more(T,I), trip(T,_,_,L) ;
           N@2,a : first(T), delivers_aboard(T,N) }.
#minimize{ C@1,T,0 : first(T), trip(T,_,C,_) ; C@1,T,I : more(T,I), trip(T,_,C,_) ;
           -V@1,p : first(T), photo(T,_,V) }.

times(T,N) :- more(T,N), not more(T,N+1).
#show first/1.
#show times/2.
