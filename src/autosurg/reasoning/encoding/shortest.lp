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

#program step(t).
:- move_peg(A,P,t), not hand(A,P,t-1).
