% autosurg: an admissible bound on the remaining actions, checked at checkpoints.
%
% need(C,T,W): the fewest actions ring C still needs at time T, whatever the other rings do;
% span(C,T,S): the fewest steps they take with both arms working. They are the minima over the
% routes of reasoning/costs.py (the reference, whose docstring argues each route;
% tests/test_planning_costs.py checks these rules against it on states reached by search).
% Every action is an action of at most one ring, so with H the horizon queried, at every
% checkpoint T:
%   sequential:  T + sum_C need(C,T) <= H;
%   parallel:    2 (H - T) >= sum_C need(C,T) (two arms), and T + span(C,T) <= H per ring.
% A plan that wastes an action violates the bound at the next checkpoint, instead of deep in
% the search. The checkpoints are the steps whose part bound_state(t) TaskPlanner grounds:
% every third step in sequential mode (the time-ordered search meets a violation a step or two
% later at most, for a third of the ground rules), every step in parallel mode. Fewer
% checkpoints only weaken the pruning: every constraint here holds in every plan.

#program base.
goal_ring(C) :- relevant(C), goal(C).
direct(A,C) :- arm(A), ring(C), reachable(A,peg,C).  % A can place ring C itself
placeable(C) :- direct(A,C).
shared_peg :- reachable(psm1,peg,P), reachable(psm2,peg,P).
% a ring sitting on a peg, sensed within reach of one arm only, whose peg the other reaches: it
% can change hands without a hand-over (let go in place, then taken from its peg)
flip_ring(C) :- on(ring,C,peg,P), reachable(A,ring,C), other(A,B), not reachable(B,ring,C), reachable(B,peg,P).

#program bound_state(t).
% The minima of costs.py written case by case (at most one need/3 and one span/3 rule applies
% per ring; the routes of costs.py that never give a minimum, the let-go-in-place routes of a
% free ring, are left out).
checkpoint(t).
need(C,t,0) :- goal_ring(C), home(C,t).
% a free ring: a picker approaches it (unless at it), grasps it, extracts it from a peg and
% places it: the best picker costs 2 (at the ring, reaches the peg), 3 (reaches ring and peg),
% 5 (at the ring, hands over) or 6 (reaches the ring, hands over), plus grasp and extraction
free(C,t) :- goal_ring(C), not held(C,t), not home(C,t).
extra(C,t,1) :- free(C,t), on_peg(C,t).
extra(C,t,0) :- free(C,t), not on_peg(C,t).
picker(A,C,t) :- free(C,t), reach(A,C,t).
picker(A,C,t) :- free(C,t), at_ring(A,C,t).
best(C,t,2) :- free(C,t), at_ring(A,C,t), direct(A,C).
best(C,t,3) :- free(C,t), not best(C,t,2), picker(A,C,t), direct(A,C).
best(C,t,5) :- free(C,t), not best(C,t,2), not best(C,t,3), at_ring(A,C,t), placeable(C).
best(C,t,6) :- free(C,t), not best(C,t,2), not best(C,t,3), not best(C,t,5), picker(A,C,t), placeable(C).
need(C,t,1+E+B) :- best(C,t,B), extra(C,t,E).
% a ring one arm holds: on its own peg, a release
sole(A,C,t) :- goal_ring(C), hand(A,C,t), not held_by_other(A,C,t).
need(C,t,1) :- sole(A,C,t), on(C,C,t).
% ... off any peg: release at its peg (1), carry it there (2), the other arm, at the ring,
% takes it over (4), or a hand-over (5)
loose(A,C,t) :- sole(A,C,t), not on_peg(C,t).
hold(C,t,1) :- loose(A,C,t), at_peg(A,C,t).
hold(C,t,2) :- loose(A,C,t), not at_peg(A,C,t), direct(A,C).
hold(C,t,4) :- loose(A,C,t), not at_peg(A,C,t), not direct(A,C), other(A,B), at_ring(B,C,t), direct(B,C).
hold(C,t,5) :- loose(A,C,t), not at_peg(A,C,t), not direct(A,C), other(A,B), not at_ring(B,C,t), direct(B,C).
need(C,t,W) :- hold(C,t,W).
% ... on another peg: extract and carry it (3); or the other arm takes it while the holder
% lets go in place (5 actions in 4 steps when at the ring, else as many as a hand-over, 6,
% in 5 steps when it reaches the ring)
stuck(A,C,t) :- sole(A,C,t), on_peg(C,t), not on(C,C,t).
need(C,t,3) :- stuck(A,C,t), direct(A,C).
taken_over(A,B,C,t) :- stuck(A,C,t), not direct(A,C), other(A,B), direct(B,C).
need(C,t,5) :- taken_over(A,B,C,t), at_ring(B,C,t).
need(C,t,6) :- taken_over(A,B,C,t), not at_ring(B,C,t).
% a ring both arms hold: on its own peg, both release in one step; on another, one extracts
% while the other lets go, then it is carried; off any peg, one lets go, the other carries it
shared(C,t) :- goal_ring(C), hand(psm1,C,t), hand(psm2,C,t).
need(C,t,2) :- shared(C,t), on(C,C,t).
need(C,t,4) :- shared(C,t), on_peg(C,t), not on(C,C,t), placeable(C).
shared_at_peg(C,t) :- shared(C,t), not on_peg(C,t), at_peg(A,C,t).
need(C,t,2) :- shared_at_peg(C,t).
need(C,t,3) :- shared(C,t), not on_peg(C,t), not shared_at_peg(C,t), placeable(C).
% no route: the ring cannot be brought home
routed(C,t) :- need(C,t,W), W < 99.
need(C,t,99) :- goal_ring(C), not routed(C,t).

#program bound_parallel(t).
% Parallel mode only: the fewest steps per ring (as need/3, case by case), and the steps the
% hand-overs no plan can avoid take one after the other (costs.handover_chain: with no peg
% both arms reach, a forced ring needs a window of 3 steps, 2 when the receiver is at the
% ring, in which both arms are busy; windows never overlap; each is followed by 2 steps, the
% receiver placing its ring; 2 more when both arms must give; first the fewest steps before
% any window).
% as need/3, except where both arms work on the ring in one step: a ring both hold on a peg
% (both let go of it on its own peg; on another, one extracts while the other lets go), and a
% ring one holds on another peg while the other takes it over (its release overlaps)
quicker(C,t) :- shared(C,t), on_peg(C,t).
quicker(C,t) :- taken_over(A,B,C,t).
span(C,t,W) :- need(C,t,W), not quicker(C,t).
span(C,t,1) :- shared(C,t), on(C,C,t).
span(C,t,3) :- shared(C,t), on_peg(C,t), not on(C,C,t), placeable(C).
span(C,t,4) :- taken_over(A,B,C,t), at_ring(B,C,t).
span(C,t,5) :- taken_over(A,B,C,t), not at_ring(B,C,t), reach(B,C,t).
span(C,t,6) :- taken_over(A,B,C,t), not at_ring(B,C,t), not reach(B,C,t).
span(C,t,99) :- quicker(C,t), not routed(C,t).
flip_now(C,t) :- flip_ring(C), free(C,t), not moved(C,t).
window(C,t,A,3) :- best(C,t,B), B >= 5, picker(A,C,t), not flip_now(C,t).
prefix(C,t,1+E) :- best(C,t,5), extra(C,t,E), not flip_now(C,t).
prefix(C,t,2+E) :- best(C,t,6), extra(C,t,E), not flip_now(C,t).
window(C,t,A,2) :- hold(C,t,4), loose(A,C,t).
window(C,t,A,3) :- hold(C,t,5), loose(A,C,t).
prefix(C,t,0) :- hold(C,t,W), W >= 4.
forced_stuck(A,C,t) :- taken_over(A,B,C,t), not reach(B,C,t), not at_ring(B,C,t).
window(C,t,A,3) :- forced_stuck(A,C,t).
prefix(C,t,1) :- forced_stuck(A,C,t).
giver(A,t) :- window(C,t,A,W).
has_prefix(t,P) :- prefix(C,t,P).
first(t,0) :- has_prefix(t,0).
first(t,1) :- has_prefix(t,1), not has_prefix(t,0).
first(t,2) :- has_prefix(t,2), not has_prefix(t,0), not has_prefix(t,1).
first(t,3) :- has_prefix(t,3), not has_prefix(t,0), not has_prefix(t,1), not has_prefix(t,2).
turn(t,2) :- giver(psm1,t), giver(psm2,t).
turn(t,0) :- giver(A,t), not turn(t,2).

% Grounded for the mode and horizon being solved only (TaskPlanner grounds the part of the
% current mode beside check(t)).
#program check_sequential(t).
:- query(t), not parallel, checkpoint(T), T <= t, #sum { W,C : need(C,T,W) } > t - T.

#program check_parallel(t).
:- query(t), parallel, checkpoint(T), T <= t, #sum { W,C : need(C,T,W) } > 2 * (t - T).
:- query(t), parallel, checkpoint(T), T <= t, span(C,T,S), S > t - T.
:- query(t), parallel, not shared_peg, checkpoint(T), T <= t, first(T,F), turn(T,X),
   #sum { W+2,C : window(C,T,A,W) } > t - T - F - X.

% Every step of the horizon queried has an action. TaskPlanner queries horizons upward from the
% admissible lower bound and queries H only when no plan of the domain is shorter: every horizon
% below the bound has none, and every horizon from the bound to H - 1 was refuted by a program
% whose rules keep a plan whenever the domain has one of that horizon (pruning.lp's least-plan
% argument; shortest.lp's program is queried at the bound only). Deleting an empty step from a
% plan of horizon H gives a plan of horizon H - 1 (every state the same, each later action one
% step earlier; the goal, the bound and pruning.lp's checks hold in it, as they hold at H), so
% no plan of horizon H has an empty step: these two rules remove no plan at all, they only let
% the solver see at once that a step without an action is a dead end. In shortest.lp's program
% too, where pruning.lp (which had the first rule) is not loaded.
#program step(t).
stepped(t) :- acted(A,t).
:- stepped(t), not stepped(t-1), t > 1.
#program check(t).
:- query(t), t > 0, not stepped(t).
