% autosurg: preference among shortest plans (--optimize).
%
% The paper prefers "approaching the closest ring first" using distance(Arm,ring,Color,Value).
% Exact criterion: minimise the number of inversions of the closest-first order, i.e. of
% pairs of rings (C1, C2) where C1 is first picked up at an earlier step than C2 although
% distance(A1,ring,C1) > distance(A2,ring,C2), each distance measured from the arm that picks
% the ring up. A pick-up is grasp(A,ring,C) by an arm that came to the ring by its own
% move(A,ring,C) and has not been moved since: an approach counts when the arm takes the ring,
% so that moving an idle arm to a close ring and away again does not rank a plan better (the
% receiver's grasp in a hand-over is no pick-up either). Rings first picked up in the same
% step (parallel mode) are not ordered. TaskPlanner turns the sensed distances into the
% external farther(A1,C1,A2,C2), so a re-plan after a distance change needs no re-grounding.
% reasoning/search.py computes the same count for a plan (inversions) and the fewest over
% all plans of a horizon (fewest_inversions), which `autosurg check planner` compares.

#program base.
#external farther(A1,C1,A2,C2) : arm(A1), ring(C1), arm(A2), ring(C2).

% came_to(A,C,t): A came to ring C by its own move and has not been moved since (pruning.lp
% reads it too, so it is grounded with every step).
#program step(t).
came_to(A,C,t) :- move_ring(A,C,t).
came_to(A,C,t) :- came_to(A,C,t-1), not relocated(A,t).

% Grounded only for calls that optimise (TaskPlanner, baseline).
#program optimize_step(t).
pick_up(A,C,t) :- grasp(A,C,t), came_to(A,C,t-1).
first_pick_up(A,C,t) :- pick_up(A,C,t), not picked_up(C,t-1).
picked_up(C,t) :- pick_up(A,C,t).
picked_up(C,t) :- picked_up(C,t-1).
first_by(A,C,t) :- first_pick_up(A,C,t).
first_by(A,C,t) :- first_by(A,C,t-1).
inversion(C1,C2,t) :- first_pick_up(A2,C2,t), first_by(A1,C1,t-1), farther(A1,C1,A2,C2).
#minimize { 1@1,C1,C2,t : inversion(C1,C2,t) }.
