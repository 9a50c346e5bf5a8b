% autosurg: redundant rules that keep only plans in a canonical form.
%
% They remove actions that cannot shorten any plan, so the shortest horizon is unchanged
% (tests compare it with a breadth-first search over the domain without these rules), and
% they cut the search space the solver must refute when it proves a horizon too short.
% In parallel mode they also stop an idle arm from adding useless actions to a plan.

#program step(t).
:- move_ring(A,C,t), closed(A,t-1).
:- move_ring(A,C,t), at_ring(A,C,t-1).
:- move_peg(A,P,t), not holding(A,t-1).
:- move_peg(A,P,t), at_peg(A,P,t-1).
:- move_center(A,t), at_center(A,t-1).
:- grasp(A,C,t), on(C,C,t-1).

% Each move is followed, as the arm's next action, by the action it prepares:
% a grasp after reaching a ring, a release after reaching a peg or the centre, and the
% receiving arm's grasp after a hand-over approach.
expect_grasp(A,C,t) :- move_ring(A,C,t).
expect_grasp(B,C,t) :- move_center(A,t), other(A,B), hand(A,C,t-1).
expect_release(A,t) :- move_peg(A,P,t).
expect_release(A,t) :- move_center(A,t).
expect_grasp(A,C,t) :- expect_grasp(A,C,t-1), not acted(A,t).
expect_release(A,t) :- expect_release(A,t-1), not acted(A,t).
:- expect_grasp(A,C,t-1), acted(A,t), not grasp(A,C,t).
:- expect_release(A,t-1), acted(A,t), not release(A,t).
% After a grasp or an extraction the arm's next action carries the ring away
% (an extraction, a move to a peg or a hand-over approach).
carrying(A,t) :- grasp(A,C,t).
carrying(A,t) :- extract(A,C,t).
carrying(A,t) :- carrying(A,t-1), not acted(A,t).
:- carrying(A,t-1), move_ring(A,C,t).
:- carrying(A,t-1), grasp(A,C,t).
:- carrying(A,t-1), release(A,t).

#program check(t).
:- query(t), expect_grasp(A,C,t).
:- query(t), expect_release(A,t).

#program step(t).
% No empty step before an action: a plan with one could be one step shorter, and every
% shorter horizon has been refuted (or is below the admissible lower bound) when t is tried.
busy_step(t) :- acted(A,t).
:- busy_step(t), not busy_step(t-1), t > 1.

% Symmetry breaking: two rings that nothing tells apart (same arms reach them and their pegs,
% both free on the base, their pegs free, no distance preference between them) can swap roles
% in any plan, pegs included; so the first in vocabulary order is approached first.
#program base.
% A ring on a peg, in a hand, with a ring on its peg or with a distance preference is told
% apart from every other ring; other rings differ by which arms reach them or their pegs.
distinct(C) :- on(ring,C,peg,P).
distinct(C) :- in_hand(A,ring,C).
distinct(C) :- ring(C), on(ring,D,peg,C).
distinct(C) :- farther(A,C,B,D).
distinct(C) :- farther(A,D,B,C).
differ(C1,C2) :- ring(C1), ring(C2), arm(A), reachable(A,ring,C1), not reachable(A,ring,C2).
differ(C1,C2) :- ring(C1), ring(C2), arm(A), reachable(A,peg,C1), not reachable(A,peg,C2).
differ(C1,C2) :- ring(C1), ring(C2), goal(C1), not goal(C2).
interchangeable(C1,C2) :- ring(C1), ring(C2), C1 < C2, relevant(C1), relevant(C2), not distinct(C1), not distinct(C2),
                          not differ(C1,C2), not differ(C2,C1).

#program step(t).
% first_approach/3 and approached/2 are defined in optimize.lp
:- interchangeable(C1,C2), first_approach(A,C2,t), not approached(C1,t).
