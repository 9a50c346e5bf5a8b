% autosurg: the program for plans of lower-bound length only (sequential mode).
%
% TaskPlanner first looks for a sequential plan exactly as long as the admissible lower bound
% (reasoning/bounds.py): such a plan is proven shortest whatever else the program allows. This
% program is domain.lp with constraints added (so every plan it finds is a plan of the domain)
% and without the free pegs (no ring on them, no ring of their colour present; TaskPlanner
% leaves them out of the objects), with bound.lp, heuristic.lp and optimize.lp but not
% pruning.lp. It is used only when no ring sits on another ring's peg
% (TaskPlanner._home_pegs_suffice).
%
% With --optimize its best plan must be the best of all plans of lower-bound length of the full
% program, so nothing here may remove one of them. In such a plan every action lowers the sum
% of the rings' fewest remaining actions (reasoning/costs.py) by exactly one: the sum falls by
% at most one per action (tests/test_planning_costs.py checks this on every transition of
% random problems) and must fall from the bound to 0 in as many actions. So
%   - an arm goes to a peg only carrying a ring to the ring's own peg: any other move to a peg
%     lowers no ring's count (the carried ring still needs its move to its peg and its release,
%     or its hand-over); so no ring lands on another peg, and the free pegs can be left out.
%
% Replaced rules. A line "% replaces: RULE" names a rule of domain.lp that the rule below it
% takes the place of in this program (reasoning/program.py drops RULE, and refuses to build the
% program when domain.lp has no such rule). Each replacement is the rule it replaces with fewer
% ground instances: it leaves out only instances whose body is false in every plan of this
% program, by the argument beside it, so the plans are the same; what changes is what the
% grounder writes out and clasp prepares (complete: 15.8 k ground rules down to 12.5 k). The
% paper's domain stays as it is in domain.lp, which the full program and the baseline load.

#program base.
% No ring sits on another ring's peg here (TaskPlanner._home_pegs_suffice; TaskPlanner refuses
% a sensed fact the program declares no external for), so such facts are not declared: a ring
% is never on another ring's peg in this program, and nothing grounds rules for it.
% replaces: #external on(ring,C,peg,P) : ring(C), peg(P).
#external on(ring,C,peg,P) : ring(C), peg(P), not ring(P).
#external on(ring,C,peg,C) : ring(C).

#program step(t).
% The first consequence above: a move to a peg carries the peg's ring (the choice of domain.lp
% restricted to where that holds, i.e. domain.lp's choice with the constraint
% ":- move_peg(A,P,t), not hand(A,P,t-1)." added).
% replaces: { move_peg(A,P,t) } :- arm(A), reachable(A,peg,P).
{ move_peg(A,P,t) } :- hand(A,P,t-1), reachable(A,peg,P).

% So an arm at a peg holds that peg's ring or nothing: it came by such a move, and since then
% it has not been relocated (at_peg/3 would end) and has grasped nothing (a grasp needs the
% arm at a ring, and an arm is at a ring only after a move, which relocates it, or after the
% other arm's move(A,center), which relocates it too). A ring an arm lets go of at a peg
% therefore lands on its own peg, and only its own peg needs checking for occupancy.
% replaces: on(C,P,t) :- lets_go(A,C,t), not on_peg(C,t-1), at_peg(A,P,t-1).
on(C,C,t) :- lets_go(A,C,t), not on_peg(C,t-1), at_peg(A,C,t-1).
% replaces: :- lets_go(A,C,t), not on_peg(C,t-1), at_peg(A,P,t-1), occupied(P,t-1), enforce(occupied_peg).
:- lets_go(A,C,t), not on_peg(C,t-1), at_peg(A,C,t-1), occupied(C,t-1), enforce(occupied_peg).
