% autosurg: the peg-and-ring domain of Ginesi et al. (IROS 2020), multi-shot.
%
%   #program base.           domains, sensed externals, the initial state
%   #program preconditions.  the precondition table the explanations quote
%   #program state(t).       derived fluents at time t (grounded for t = 0, 1, ...)
%   #program step(t).        actions at step t, their effects at t, constraints
%   #program check(t).       the goal at horizon t, switched on by the external query(t);
%                            grounded only for the horizons actually solved
%
% Fluents and actions are flat predicates with the time step last (flat atoms ground faster
% than nested fluent terms); reasoning/explain.py spells them as the paper's atoms:
%   at_ring(A,C,T) = at(A,ring,C)   at_peg(A,P,T) = at(A,peg,P)   at_center(A,T) = at(A,center)
%   hand(A,C,T) = in_hand(A,ring,C)   closed(A,T) = closed_gripper(A)   on(C,P,T) = on(ring,C,peg,P)
%   move_ring(A,C,T) = move(A,ring,C)   move_peg(A,P,T) = move(A,peg,P)   move_center(A,T) =
%   move(A,center)   grasp(A,C,T) = grasp(A,ring,C)   extract(A,C,T) = extract(A,ring,C)
%   release(A,T) = release(A)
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

% Goal: every reachable ring (or one already in a hand) on the peg of its colour, and released.
% Released is our addition to the paper's goal text, on purpose: an arm still holding its ring
% cannot leave, and the simulator's judge counts a ring as placed only when nobody holds it.
% So a ring held on its own peg needs one action, release.
relevant(C) :- reachable(A,ring,C).
relevant(C) :- in_hand(A,ring,C).

% Initial state.
hand(A,C,0) :- in_hand(A,ring,C).
closed(A,0) :- closed_gripper(A).
on(C,P,0) :- on(ring,C,peg,P).
moved(C,0) :- in_hand(A,ring,C).

% The paper's preconditions as the explanation reads them: pre(X,F) needs fluent F to hold
% before action X (the choice rules of step(t) below implement exactly these). They depend on
% the objects only, so TaskPlanner grounds this part once per set of objects, apart from the
% planning program.
#program preconditions.
pre(move(A,ring,C), reach(A,ring(C))) :- arm(A), ring(C).
pre(move(A,peg,P), reach(A,peg(P))) :- arm(A), peg(P).
pre(move(A,center), holding(A)) :- arm(A).
pre(grasp(A,ring,C), at(A,ring(C))) :- arm(A), ring(C).
pre(extract(A,ring,C), in_hand(A,C)) :- arm(A), ring(C).
pre(extract(A,ring,C), on_peg(C)) :- arm(A), ring(C).
pre(release(A), closed(A)) :- arm(A).
% constraint (1) below, as a precondition: grasp with an open gripper
pren(grasp(A,ring,C), closed(A)) :- arm(A), ring(C).

#program state(t).
% The horizon: query(t) is true for the one horizon being solved; check(t) holds its goal.
#external query(t).
done(t) :- query(t).
done(t) :- done(t-1).

% A ring not yet moved is where it was sensed; a moved ring is on a peg or in a hand.
reach(A,C,t) :- reachable(A,ring,C), not moved(C,t).
reach(A,C,t) :- moved(C,t), on(C,P,t), reachable(A,peg,P).
holding(A,t) :- hand(A,C,t).
held(C,t) :- hand(A,C,t).
on_peg(C,t) :- on(C,P,t).
home(C,t) :- on(C,C,t), not held(C,t).
at_a_peg(A,t) :- at_peg(A,P,t).
held_by_other(A,C,t) :- hand(B,C,t), other(A,B).
holds_ring_on_peg(A,t) :- hand(A,C,t), on_peg(C,t).
shares_ring(A,t) :- hand(A,C,t), held_by_other(A,C,t).
occupied(P,t) :- on(C,P,t).

#program step(t).
% Actions whose preconditions hold (pre/2 above).
{ move_ring(A,C,t) } :- reach(A,C,t-1).
{ move_peg(A,P,t) } :- arm(A), reachable(A,peg,P).
{ move_center(A,t) } :- holding(A,t-1).
{ grasp(A,C,t) } :- at_ring(A,C,t-1).
{ extract(A,C,t) } :- hand(A,C,t-1), on_peg(C,t-1).
{ release(A,t) } :- closed(A,t-1).

moving(A,t) :- move_ring(A,C,t).
moving(A,t) :- move_peg(A,P,t).
moving(A,t) :- move_center(A,t).
acted(A,t) :- moving(A,t).
acted(A,t) :- grasp(A,C,t).
acted(A,t) :- extract(A,C,t).
acted(A,t) :- release(A,t).

% The paper's aggregate: at most one action per step, or per arm and step in parallel mode.
:- arm(A), 2 { move_ring(A,C,t) : ring(C); move_peg(A,P,t) : peg(P); move_center(A,t);
               grasp(A,C,t) : ring(C); extract(A,C,t) : ring(C); release(A,t) }.
:- not parallel, acted(psm1,t), acted(psm2,t).
% Nothing happens after the horizon.
:- acted(A,t), done(t-1).

% Effects of moves: move(A,center) also brings the free arm to the ring (hand-over).
at_ring(A,C,t) :- move_ring(A,C,t).
at_ring(B,C,t) :- move_center(A,t), other(A,B), hand(A,C,t-1).
at_peg(A,P,t) :- move_peg(A,P,t).
at_center(A,t) :- move_center(A,t).
relocated(A,t) :- moving(A,t).
relocated(B,t) :- move_center(A,t), other(A,B).
% An arm carrying its ring away leaves the other arm, waiting at that ring, at no ring: it was
% at the ring's old place (without this a hand-over's receiver could grasp a ring carried off).
left_behind(B,t) :- moving(A,t), hand(A,C,t-1), other(A,B), at_ring(B,C,t-1).
at_ring(A,C,t) :- at_ring(A,C,t-1), not relocated(A,t), not left_behind(A,t).
at_peg(A,P,t) :- at_peg(A,P,t-1), not relocated(A,t).
at_center(A,t) :- at_center(A,t-1), not relocated(A,t).

% Grasp closes the gripper on the ring; release opens it.
hand(A,C,t) :- grasp(A,C,t).
closed(A,t) :- grasp(A,C,t).
moved(C,t) :- grasp(A,C,t).
hand(A,C,t) :- hand(A,C,t-1), not release(A,t).
closed(A,t) :- closed(A,t-1), not release(A,t).
moved(C,t) :- moved(C,t-1).

% A released ring stays in the other arm's hand if it holds it too, stays on the peg it sits on,
% or lands on the peg the arm is at; extract lifts it off.
lets_go(A,C,t) :- release(A,t), hand(A,C,t-1), not held_by_other(A,C,t-1).
on(C,P,t) :- lets_go(A,C,t), not on_peg(C,t-1), at_peg(A,P,t-1).
extracted(C,t) :- extract(A,C,t).
on(C,P,t) :- on(C,P,t-1), not extracted(C,t).

% The paper's executability constraints.
% (1) a ring cannot be grasped by an arm with a closed gripper;
:- grasp(A,C,t), closed(A,t-1), enforce(grasp_closed).
% (2) a ring on a peg cannot be moved before extraction;
:- moving(A,t), holds_ring_on_peg(A,t-1), enforce(move_on_peg).
% (3) a ring cannot be placed on an occupied peg.
:- lets_go(A,C,t), not on_peg(C,t-1), at_peg(A,P,t-1), occupied(P,t-1), enforce(occupied_peg).

% Physical rules of the two-arm scene.
% A released ring stays on its peg, lands on a peg or stays in the other arm's hand: it is
% never dropped on the base.
:- lets_go(A,C,t), not on_peg(C,t-1), not at_a_peg(A,t-1).
% A ring held by both arms cannot be carried, nor while the other arm is grasping it.
:- moving(A,t), shares_ring(A,t-1).
:- moving(A,t), hand(A,C,t-1), other(A,B), grasp(B,C,t).
% The receiving arm of a hand-over has an open gripper and does nothing else meanwhile.
:- move_center(A,t), other(A,B), closed(B,t-1).
:- move_center(A,t), other(A,B), acted(B,t).
% The two arms are never at the same ring or peg.
:- at_ring(psm1,C,t), at_ring(psm2,C,t).
:- at_peg(psm1,P,t), at_peg(psm2,P,t).

#program check(t).
:- query(t), relevant(C), goal(C), not home(C,t).

#program base.
% Shown: the actions and the inertial fluents the explanation is read from (explain.py spells
% them as the paper's atoms).
#show move_ring/3. #show move_peg/3. #show move_center/2. #show grasp/3. #show extract/3.
#show release/2. #show at_ring/3. #show at_peg/3. #show at_center/2. #show hand/3.
#show closed/2. #show on/3.
