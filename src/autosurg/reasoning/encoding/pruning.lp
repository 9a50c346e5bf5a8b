% autosurg: redundant rules that keep only plans in a canonical form.
%
% None of them removes every shortest plan, nor every shortest plan of the fewest inversions
% (optimize.lp). The argument: among the plans of the shortest horizon take one that is least
% in the order (inversions, actions, X1, X2, X3), where X1 counts moves made with a gripper
% closed on nothing, X2 the steps at which an arm holds a ring while at another ring, X3 the
% extractions the extracting arm follows by its release. The comment above each rule shows how
% a plan that breaks the rule gives a plan of the same horizon (or a shorter one) that is less
% in that order, so the least plan keeps every rule at once. They cut the search space the
% solver must refute when it proves a horizon too short, and in parallel mode they stop an
% idle arm from adding useless actions. `autosurg check planner` compares the planner (these
% rules included) with breadth-first search over the reference model, which has none of them.
%
% Two facts the arguments use:
%  (i) the only rule of the domain an arm can break by staying where it is, is that the two
%      arms are never at the same ring or peg: deleting a move keeps every other rule when the
%      arm's next actions do not need the place it moved to;
% (ii) an arm at the centre, where it started, or at the ring it holds off any peg blocks no
%      move of the other arm: the centre and the start are no place of that rule, and a held
%      ring off a peg is reached by no move (domain.lp: reach/3) but the hand-over approach,
%      which moves the holder too. Otherwise the arm is "blocking" (at a peg, or at a ring it
%      does not hold).

#program state(t).
blocking(A,t) :- at_peg(A,P,t).
blocking(A,t) :- at_ring(A,C,t), not hand(A,C,t).

#program step(t).
% No move to the ring an arm came to by its own move (came_to/3, optimize.lp) or to the peg it
% is at, and no hand-over approach from the centre when the receiver is at the ring already:
% the action changes nothing (the state after it is the state before, came_to/3 included), so
% deleting it leaves a plan with one action fewer.
:- move_ring(A,C,t), came_to(A,C,t-1).
:- move_peg(A,P,t), at_peg(A,P,t-1).
:- move_center(A,t), at_center(A,t-1), other(A,B), hand(A,C,t-1), at_ring(B,C,t-1).

% No approach to a ring with a gripper closed on nothing (such a gripper is the sensed one: a
% grasp always takes a ring). Until it releases, the arm only moves (it cannot grasp, it holds
% nothing to extract or hand over). Let it release at the step of its first move instead and
% drop that move, or, when it was its only move before the release, make that move at the
% release's step: every place the arm is at is then the same as before or its start (ii), and
% its gripper opens earlier, which nothing forbids. Fewer actions, or as many and a smaller X1.
:- move_ring(A,C,t), closed(A,t-1), not holding(A,t-1).
% No approach to a ring while holding one, from a place that blocks nothing (ii): the arm
% grasps neither ring before letting go of its own, which needs a peg (a move first: delete the
% approach, i, ii) or the other arm's grasp of the held ring. The other arm can grasp it only
% where it waits at the ring since a hand-over approach (it reaches a held ring no other way):
% let it grasp at the approach's step, the holder release at the next, and approach after
% that, by its next grasp at the latest (the waiting arm did nothing since it arrived, the
% holder nothing but its release). As many actions, a smaller X2.
:- move_ring(A,C,t), holding(A,t-1), not blocking(A,t-1).
% No move to a peg with nothing in hand from the centre or the start: it enables nothing (a
% release there lands no ring) and the arm blocked nothing where it was (i, ii).
:- move_peg(A,P,t), not holding(A,t-1), not blocking(A,t-1).

% An approach from a place that blocks nothing is followed, as the arm's next action, by the
% grasp of that ring: the next action cannot be a release (the gripper is open, by the rules
% above), an extraction (the arm held no ring on a peg, or it could not have moved) or another
% grasp, so it is a move, or there is none; either way the approach is useless and can be
% deleted (i, ii). It is no pick-up of the preference either (the arm moves before grasping).
expect_grasp(A,C,t) :- move_ring(A,C,t), not blocking(A,t-1).
expect_grasp(A,C,t) :- expect_grasp(A,C,t-1), not acted(A,t).
:- expect_grasp(A,C,t-1), acted(A,t), not grasp(A,C,t).
% A move to a peg with a ring in hand, from a place that blocks nothing, is followed by the
% release: the arm's next action cannot be a grasp (closed) or an extraction (the ring is off
% any peg), so otherwise it is a move and the first move can be deleted (i, ii).
expect_release(A,t) :- move_peg(A,P,t), holding(A,t-1), not blocking(A,t-1).
expect_release(A,t) :- expect_release(A,t-1), not acted(A,t).
:- expect_release(A,t-1), moving(A,t).
% After a grasp or an extraction the arm does not let go of the ring at once, unless the ring
% sits on a peg (a ring is let go in place so that the other arm can take it from its peg):
% a ring off any peg can be let go only into the other arm's hand, so after a grasp the arm
% received it in a hand-over and gives it back (delete both: the giver could do nothing
% meanwhile, its ring being held by both), and after an extraction the other arm holds it too
% (it took the ring over on its peg): that arm extracts it instead, in the same step, and this
% one lets go in place at that step. As many actions, a smaller X3.
carrying(A,t) :- grasp(A,C,t).
carrying(A,t) :- extract(A,C,t).
carrying(A,t) :- carrying(A,t-1), not acted(A,t).
:- carrying(A,t-1), release(A,t), not holds_ring_on_peg(A,t-1).

#program check(t).
:- query(t), expect_grasp(A,C,t).

#program step(t).
% No empty step before an action: deleting the empty step gives a plan one step shorter (every
% state is the same, each later action one step earlier, the order of the pick-ups unchanged):
% a shortest plan has none. The rule lives in bound.lp (with its companion, an action at the
% last step), so that shortest.lp's program has it too.

% Symmetry breaking: two rings that nothing tells apart (same arms reach them and their pegs,
% both free on the base, their pegs free, no distance preference between them) can swap roles
% in any plan, pegs included: the swap maps every rule of the domain and here to itself and
% keeps every measure of the order above, so it maps least plans to least plans; so the first
% in vocabulary order is approached first. Interchangeable rings form classes of equal
% attributes: sorting a class by first approach is a permutation of it, and one least plan
% keeps every pair in order.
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
approached(C,t) :- move_ring(A,C,t).
approached(C,t) :- approached(C,t-1).
:- interchangeable(C1,C2), move_ring(A,C2,t), not approached(C1,t).
