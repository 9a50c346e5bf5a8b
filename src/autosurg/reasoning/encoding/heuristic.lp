% autosurg: a search heuristic (TaskPlanner selects clasp's domain heuristic in sequential mode):
% decide the actions in time order, as a forward search does. With the remaining-action bound
% of bound.lp every wasted action fails at once, so this finds plans with few conflicts.

#program step(t).
#heuristic move_ring(A,C,t) : arm(A), ring(C). [1000-t, level]
#heuristic move_peg(A,P,t) : arm(A), peg(P). [1000-t, level]
#heuristic move_center(A,t) : arm(A). [1000-t, level]
#heuristic grasp(A,C,t) : arm(A), ring(C). [1000-t, level]
#heuristic extract(A,C,t) : arm(A), ring(C). [1000-t, level]
#heuristic release(A,t) : arm(A). [1000-t, level]
