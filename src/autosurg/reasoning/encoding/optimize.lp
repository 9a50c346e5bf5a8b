% autosurg: preference among shortest plans (--optimize).
%
% The paper prefers "approaching the closest ring first" using distance(Arm,ring,Color,Value).
% Exact criterion: minimise the number of inversions of the closest-first order, i.e. of
% pairs of rings (C1, C2) where C1 is first approached (move(A1,ring,C1)) at an earlier step
% than C2 (move(A2,ring,C2)) although distance(A1,ring,C1) > distance(A2,ring,C2), each
% distance measured from the arm that approaches. Rings approached at the same step (parallel
% mode) are not ordered. TaskPlanner turns the sensed distances into the external
% farther(A1,C1,A2,C2), so a re-plan after a distance change needs no re-grounding.

#program base.
#external farther(A1,C1,A2,C2) : arm(A1), ring(C1), arm(A2), ring(C2).

% When each ring is first approached (pruning.lp's symmetry breaking reads it too, so it is
% grounded with every step).
#program step(t).
first_approach(A,C,t) :- move_ring(A,C,t), not approached(C,t-1).
approached(C,t) :- move_ring(A,C,t).
approached(C,t) :- approached(C,t-1).

% Which arm approached each ring first, and the preference: grounded only for calls that optimise (TaskPlanner, baseline).
#program optimize_step(t).
first_by(A,C,t) :- first_approach(A,C,t).
first_by(A,C,t) :- first_by(A,C,t-1).
inversion(C1,C2,t) :- first_approach(A2,C2,t), first_by(A1,C1,t-1), farther(A1,C1,A2,C2).
#minimize { 1@1,C1,C2,t : inversion(C1,C2,t) }.
