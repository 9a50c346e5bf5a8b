% autosurg: the program for plans of lower-bound length only (sequential mode).
%
% TaskPlanner first looks for a sequential plan exactly as long as the admissible lower bound:
% such a plan is proven shortest whatever else the program allows. In it every action advances
% one ring along its shortest handling (bound.lp: the bound falls by one at every step), so
%   - a ring is released only at its own peg, or into the other arm's hand;
%   - a ring once home is never approached again (it needs no action);
%   - no ring lands on an occupied peg: the program is used only when no ring sits on another
%     ring's peg (TaskPlanner._home_pegs_suffice), and a ring lands only on its own.
% The rules of domain.lp that serve other plans only are switched off (shortest_only), and the
% landing rule is narrowed to a ring's own peg. A plan found here is a plan of the full domain.
% Such a plan also has pruning.lp's canonical form without being told: after a move the arm's
% next action is the grasp or release it prepares, and after a grasp or an extraction it
% carries the ring away, because any other action of that arm would not lower the bound. So
% those rules (expect_*, carrying) are switched off here too; the tests check the form.

#program base.
shortest_only.
lands(C,C) :- ring(C).
% pegs are the present rings' own and the grey ones rings sit on: no ring sits on another's
may_sit(C,C) :- ring(C).
may_sit(C,P) :- ring(C), peg(P), not ring(P).

#program step(t).
% the released ring lands on its own peg or stays in the other arm's hand
:- lets_go(A,C,t), not at_peg(A,C,t-1).
