% autosurg: the peg-and-ring domain of Ginesi et al. (IROS 2020), multi-shot.
%
%   #program base.      domains, sensed externals, action schemas and preconditions
%   #program state(t).  derived fluents at time t (grounded for t = 0, 1, ...)
%   #program step(t).   actions at step t, their effects at t, constraints
%   #program check(t).  the goal at horizon t, switched on by the external query(t);
%                       grounded only for the horizons actually solved
%
% Fluents are holds(F,T). Fluent terms print as the paper's atoms once spelled out:
%   at(A,ring(C)) = at(A,ring,C)   at(A,peg(P)) = at(A,peg,P)   at(A,center)
%   in_hand(A,C) = in_hand(A,ring,C)   closed(A) = closed_gripper(A)
%   on(C,P) = on(ring,C,peg,P)   reach(A,ring(C)) = reachable(A,ring,C)
% A ring's own peg has the ring's colour; grey pegs are grey1..grey4.

#program base.
arm(psm1;psm2).
other(psm1,psm2). other(psm2,psm1).
% ring/1 and peg/1 facts come with the instance (TaskPlanner: the objects sensed so far).
peg(C) :- ring(C).

% Sensed facts: set by situation awareness through TaskPlanner.
#external reachable(A,ring,C) : arm(A), ring(C).
#external reachable(A,peg,P) : arm(A), peg(P).
#external on(ring,C,peg,P) : ring(C), peg(P).
#external in_hand(A,ring,C) : arm(A), ring(C).
#external closed_gripper(A) : arm(A).

% Planning switches, set by TaskPlanner: the mode, the goal per ring and the paper's three
% executability constraints (free externals under assumptions when explaining a failure).
#external parallel.
#external goal(C) : ring(C).
#external enforce(grasp_closed; move_on_peg; occupied_peg).

% Goal: every reachable ring (or one already in a hand) on the peg of its colour.
relevant(C) :- reachable(_,ring,C).
relevant(C) :- in_hand(_,ring,C).

% Initial state.
holds(in_hand(A,C),0) :- in_hand(A,ring,C).
holds(closed(A),0) :- closed_gripper(A).
holds(on(C,P),0) :- on(ring,C,peg,P).
holds(moved(C),0) :- in_hand(_,ring,C).

% Actions, their actor, and the moves among them.
action(move(A,ring,C)) :- arm(A), ring(C).
action(move(A,peg,P)) :- arm(A), peg(P).
action(move(A,center)) :- arm(A).
action(grasp(A,ring,C)) :- arm(A), ring(C).
action(extract(A,ring,C)) :- arm(A), ring(C).
action(release(A)) :- arm(A).
actor(move(A,ring,C),A) :- arm(A), ring(C).
actor(move(A,peg,P),A) :- arm(A), peg(P).
actor(move(A,center),A) :- arm(A).
actor(grasp(A,ring,C),A) :- arm(A), ring(C).
actor(extract(A,ring,C),A) :- arm(A), ring(C).
actor(release(A),A) :- arm(A).
moves(move(A,ring,C),A) :- arm(A), ring(C).
moves(move(A,peg,P),A) :- arm(A), peg(P).
moves(move(A,center),A) :- arm(A).

% The paper's preconditions: pre(X,F) needs F to hold before X.
pre(move(A,ring,C), reach(A,ring(C))) :- arm(A), ring(C).
pre(move(A,peg,P), reach(A,peg(P))) :- arm(A), peg(P).
pre(move(A,center), holding(A)) :- arm(A).
pre(grasp(A,ring,C), at(A,ring(C))) :- arm(A), ring(C).
pre(extract(A,ring,C), in_hand(A,C)) :- arm(A), ring(C).
pre(extract(A,ring,C), on_peg(C)) :- arm(A), ring(C).
pre(release(A), closed(A)) :- arm(A).

#defined pren/2.

#program state(t).
% The horizon: query(t) is true for the one horizon being solved; check(t) holds its goal.
#external query(t).
done(t) :- query(t).
done(t) :- done(t-1).

% A ring not yet moved is where it was sensed; a moved ring is on a peg or in a hand.
holds(reach(A,ring(C)),t) :- reachable(A,ring,C), not holds(moved(C),t).
holds(reach(A,ring(C)),t) :- holds(moved(C),t), holds(on(C,P),t), reachable(A,peg,P).
holds(reach(A,peg(P)),t) :- reachable(A,peg,P).
holds(holding(A),t) :- holds(in_hand(A,C),t).
holds(held(C),t) :- holds(in_hand(A,C),t).
holds(on_peg(C),t) :- holds(on(C,P),t).
at_peg(A,t) :- holds(at(A,peg(P)),t).
held_by_other(A,C,t) :- holds(in_hand(B,C),t), other(A,B).
holds_ring_on_peg(A,t) :- holds(in_hand(A,C),t), holds(on_peg(C),t).
shares_ring(A,t) :- holds(in_hand(A,C),t), held_by_other(A,C,t).
holds(occupied(P),t) :- holds(on(C,P),t).

#program step(t).
unmet(X,t) :- pre(X,F), not holds(F,t-1).
unmet(X,t) :- pren(X,F), holds(F,t-1).
{ occurs(X,t) : action(X), not unmet(X,t) }.

% The paper's aggregate: at most one action per step, or per arm and step in parallel mode.
:- not parallel, 2 { occurs(X,t) : action(X) }.
:- arm(A), 2 { occurs(X,t) : actor(X,A) }.
% Nothing happens after the horizon.
acted(A,t) :- occurs(X,t), actor(X,A).
:- acted(A,t), done(t-1).

% Effects of moves: move(A,center) also brings the free arm to the ring (hand-over).
holds(at(A,ring(C)),t) :- occurs(move(A,ring,C),t).
holds(at(A,peg(P)),t) :- occurs(move(A,peg,P),t).
holds(at(A,center),t) :- occurs(move(A,center),t).
holds(at(B,ring(C)),t) :- occurs(move(A,center),t), other(A,B), holds(in_hand(A,C),t-1).
moving(A,t) :- occurs(X,t), moves(X,A).
relocated(A,t) :- moving(A,t).
relocated(B,t) :- occurs(move(A,center),t), other(A,B).
holds(at(A,L),t) :- holds(at(A,L),t-1), not relocated(A,t).

% Grasp closes the gripper on the ring; release opens it.
holds(in_hand(A,C),t) :- occurs(grasp(A,ring,C),t).
holds(closed(A),t) :- occurs(grasp(A,ring,C),t).
holds(moved(C),t) :- occurs(grasp(A,ring,C),t).
holds(in_hand(A,C),t) :- holds(in_hand(A,C),t-1), not occurs(release(A),t).
holds(closed(A),t) :- holds(closed(A),t-1), not occurs(release(A),t).
holds(moved(C),t) :- holds(moved(C),t-1).

% A ring released at a peg lands on it, unless the other arm still holds it; extract lifts it off.
holds(on(C,P),t) :- occurs(release(A),t), holds(at(A,peg(P)),t-1), holds(in_hand(A,C),t-1),
                    not held_by_other(A,C,t-1).
extracted(C,t) :- occurs(extract(A,ring,C),t).
holds(on(C,P),t) :- holds(on(C,P),t-1), not extracted(C,t).

% The paper's executability constraints.
% (1) a ring cannot be grasped by an arm with a closed gripper;
:- occurs(grasp(A,ring,C),t), holds(closed(A),t-1), enforce(grasp_closed).
% (2) a ring on a peg cannot be moved before extraction;
:- moving(A,t), holds_ring_on_peg(A,t-1), enforce(move_on_peg).
% (3) a ring cannot be placed on an occupied peg.
%     (A releasing arm's ring is on no peg: it was extracted, or the arm could not have moved.)
:- occurs(release(A),t), holds(at(A,peg(P)),t-1), holds(occupied(P),t-1),
   not holds_ring_on_peg(A,t-1), enforce(occupied_peg).

% Physical rules of the two-arm scene.
% A released ring lands on a peg or stays in the other arm's hand: it is never dropped.
:- occurs(release(A),t), holds(in_hand(A,C),t-1), not at_peg(A,t-1), not held_by_other(A,C,t-1).
% A ring held by both arms cannot be carried, nor while the other arm is grasping it.
:- moving(A,t), shares_ring(A,t-1).
:- moving(A,t), holds(in_hand(A,C),t-1), other(A,B), occurs(grasp(B,ring,C),t).
% The receiving arm of a hand-over has an open gripper and does nothing else meanwhile.
:- occurs(move(A,center),t), other(A,B), holds(closed(B),t-1).
:- occurs(move(A,center),t), other(A,B), acted(B,t).
% The two arms are never at the same ring or peg.
:- holds(at(psm1,L),t), holds(at(psm2,L),t), L != center.

#program check(t).
:- query(t), relevant(C), goal(C), not holds(on(C,C),t).

#program base.
% Shown: the plan and the inertial fluents its explanation is read from.
#show occurs/2.
#show holds(at(A,L),T) : holds(at(A,L),T).
#show holds(in_hand(A,C),T) : holds(in_hand(A,C),T).
#show holds(closed(A),T) : holds(closed(A),T).
#show holds(on(C,P),T) : holds(on(C,P),T).
