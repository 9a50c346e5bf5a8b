% autosurg: an admissible bound on the remaining actions, checked at checkpoints.
%
% cost(C,T,K,W): part K of the fewest actions ring C still needs at time T, whatever the
% other rings do (the per-ring counts of reasoning/bounds.py, extended to states part-way
% through a ring's handling). Every action advances at most one ring by at most one unit,
% so with H the horizon queried, at every checkpoint T:
%   sequential:  T + sum_C h(C,T) <= H;
%   parallel:    T + h(C,T) <= H for each ring (its actions are serial), and
%                2 (H - T) >= sum_C h(C,T) (two arms).
% A plan that wastes an action violates the bound at the next checkpoint, instead of deep in
% the search. The checkpoints are the steps whose part bound_state(t) TaskPlanner grounds:
% every third step in sequential mode (the time-ordered search meets a violation a step or
% two later at most, for a third of the ground rules), every step in parallel mode. Fewer
% checkpoints only weaken the pruning: every constraint here holds in every plan.

#program base.
goal_ring(C) :- relevant(C), goal(C).
% placing a held ring: 2 (move to peg, release) when its holder reaches the ring's peg,
% else the 5 actions of a hand-over, else impossible (99).
place(A,C,2) :- arm(A), ring(C), reachable(A,peg,C).
place(A,C,5) :- arm(A), ring(C), not reachable(A,peg,C), other(A,B), reachable(B,peg,C).
place(A,C,99) :- arm(A), ring(C), not reachable(A,peg,C), other(A,B), not reachable(B,peg,C).

#program bound_state(t).
checkpoint(t).
home(C,t) :- on(C,C,t), not held(C,t).
shared(C,t) :- hand(psm1,C,t), hand(psm2,C,t).
sole_holder(A,C,t) :- hand(A,C,t), not shared(C,t).
someone_at(C,t) :- at_ring(A,C,t).
picker(A,C,t) :- reach(A,C,t).
picker(A,C,t) :- at_ring(A,C,t).
handover_started(A,C,t) :- at_center(A,t), other(A,B), at_ring(B,C,t).

% a ring still on a peg other than its own, or held while on a peg, needs an extraction
cost(C,t,extract,1) :- goal_ring(C), on_peg(C,t), not home(C,t).
% a free ring away from home: a grasp, a move unless an arm is already at it, and placing
% by the best arm that can pick it
cost(C,t,grasp,1) :- goal_ring(C), not held(C,t), not home(C,t).
cost(C,t,approach,1) :- goal_ring(C), not held(C,t), not home(C,t), not someone_at(C,t).
direct_picker(C,t) :- picker(A,C,t), place(A,C,2).
handover_picker(C,t) :- picker(A,C,t), place(A,C,5).
cost(C,t,place,2) :- goal_ring(C), not held(C,t), not home(C,t), direct_picker(C,t).
cost(C,t,place,5) :- goal_ring(C), not held(C,t), not home(C,t), handover_picker(C,t), not direct_picker(C,t).
cost(C,t,place,99) :- goal_ring(C), not held(C,t), not home(C,t), not direct_picker(C,t), not handover_picker(C,t).
% a ring in one hand
cost(C,t,place,1) :- goal_ring(C), sole_holder(A,C,t), at_peg(A,C,t).
cost(C,t,place,W) :- goal_ring(C), sole_holder(A,C,t), not at_peg(A,C,t), place(A,C,W), W != 5.
cost(C,t,place,4) :- goal_ring(C), sole_holder(A,C,t), place(A,C,5), handover_started(A,C,t).
cost(C,t,place,5) :- goal_ring(C), sole_holder(A,C,t), place(A,C,5), not handover_started(A,C,t).
% a ring in both hands (mid hand-over): a release, a move to the peg, a release
cost(C,t,place,3) :- goal_ring(C), shared(C,t).

% Grounded for the mode and horizon being solved only (TaskPlanner grounds the part of the
% current mode beside check(t)).
#program check_sequential(t).
:- query(t), not parallel, checkpoint(T), T <= t, #sum { W,C,K : cost(C,T,K,W) } > t - T.

#program check_parallel(t).
:- query(t), parallel, checkpoint(T), T <= t, #sum { W,C,K : cost(C,T,K,W) } > 2 * (t - T).
:- query(t), parallel, checkpoint(T), T <= t, ring(C), #sum { W,K : cost(C,T,K,W) } > t - T.
