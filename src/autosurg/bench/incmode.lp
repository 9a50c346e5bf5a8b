% autosurg bench: the wrapper that runs the paper's domain under clingo's incremental mode.
%
% incmode grounds `base` and `check(0)` first, then `step(t)` and `check(t)` for t = 1, 2, ...,
% releases query(t-1), makes query(t) true and solves, until a horizon is satisfiable. The
% domain (reasoning/encoding/domain.lp, read from the planner) names its fluent part
% `state(t)`; autosurg.bench.incmode renames that part to `check(t)` (and optimize.lp's
% `optimize_step(t)` to `step(t)`) and changes nothing else. The instance comes as facts.
#include <incmode>.

#program base.
% the horizon incmode stopped at, read from the model (query(t) is the only true query atom)
#show query/1.
