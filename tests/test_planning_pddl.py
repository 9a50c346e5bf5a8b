"""The shipped PDDL model (Fast Downward's reference) against the reference model.

Random walks from random sensed facts (1-2 rings), stepped in unified-planning's sequential
simulator on the PDDL problem and in the reference model side by side: at every state the
fluents, the applicable actions (as the paper's atoms) and the goal must agree.

The problem is grounded once, by Fast Downward's reachability grounder (through
unified-planning), and the simulator steps the grounded problem: on the lifted one it grounds
every action again at every state (about a minute per walk). The reachability analysis drops
only actions that no reachable state enables, so the applicable sets of the states a walk
visits are the same; each grounded action is mapped back to the PDDL action and its parameters.
"""

from __future__ import annotations

import random
import tempfile
from importlib import resources
from pathlib import Path

import pytest

up = pytest.importorskip("unified_planning", reason="the PDDL reference needs the bench extra")

from unified_planning.engines import CompilationKind  # noqa: E402
from unified_planning.io import PDDLReader  # noqa: E402
from unified_planning.plans import ActionInstance  # noqa: E402
from unified_planning.shortcuts import Compiler, SequentialSimulator, get_environment  # noqa: E402

from autosurg.bench.fast_downward import problem_text  # noqa: E402
from autosurg.reasoning.generate import random_facts  # noqa: E402
from autosurg.reasoning.model import Problem, atom, fluents  # noqa: E402
from autosurg.reasoning.search import successors  # noqa: E402
from autosurg.world import ARMS, PEG_NAMES, RING_COLOURS, SensedFacts  # noqa: E402

get_environment().credits_stream = None


def _parse(facts):
    domain = resources.files("autosurg.bench") / "pddl" / "peg_ring.pddl"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "problem.pddl"
        path.write_text(problem_text(facts))
        with resources.as_file(domain) as domain_path:
            return PDDLReader().parse_problem(str(domain_path), str(path))


class _GroundedSimulator:
    """unified-planning's sequential simulator on the grounded problem; applicable actions are
    given as ``(lifted action, parameters, grounded action)``."""

    def __init__(self, problem):
        with Compiler(name="fast-downward-reachability-grounder") as grounder:
            self._grounding = grounder.compile(problem, CompilationKind.GROUNDING)
        self._sim = SequentialSimulator(self._grounding.problem)

    def __enter__(self):
        self._sim.__enter__()
        return self

    def __exit__(self, *exc):
        return self._sim.__exit__(*exc)

    def get_initial_state(self):
        return self._sim.get_initial_state()

    def get_applicable_actions(self, state):
        for grounded, params in self._sim.get_applicable_actions(state):
            lifted = self._grounding.map_back_action_instance(ActionInstance(grounded, params))
            yield lifted.action, lifted.actual_parameters, grounded

    def apply(self, state, grounded):
        return self._sim.apply(state, grounded, ())

    def is_goal(self, state):
        return self._sim.is_goal(state)


def _atom(action, params) -> str:
    """The paper's atom of a grounded PDDL action."""
    name, args = action.name, [str(p) for p in params]
    arm = args[0]
    if name.startswith("move-ring"):
        return f"move({arm},ring,{args[2][2:]})"
    if name.startswith("move-peg"):
        return f"move({arm},peg,{args[2][2:]})"
    if name == "move-center":
        return f"move({arm},center)"
    if name.startswith(("grasp", "extract")):
        return f"{name.split('-')[0]}({arm},ring,{args[2][2:]})"
    return f"release({arm})"


class _Fluents:
    """Reads a simulator state as the reference model's fluents."""

    def __init__(self, problem, rings):
        obj, fl = problem.object, problem.fluent
        self.items = []
        for arm in ARMS:
            for ring in rings:
                self.items.append((fl("at")(obj(arm), obj(f"lr-{ring}")), f"at({arm},ring,{ring})"))
                self.items.append((fl("in-hand")(obj(arm), obj(f"r-{ring}")), f"in_hand({arm},ring,{ring})"))
            for peg in PEG_NAMES:
                self.items.append((fl("at")(obj(arm), obj(f"lp-{peg}")), f"at({arm},peg,{peg})"))
            self.items.append((fl("at")(obj(arm), obj("center")), f"at({arm},center)"))
            self.items.append((fl("closed")(obj(arm)), f"closed_gripper({arm})"))
        for ring in rings:
            for peg in PEG_NAMES:
                self.items.append((fl("on")(obj(f"r-{ring}"), obj(f"p-{peg}")), f"on(ring,{ring},peg,{peg})"))

    def read(self, state) -> set[str]:
        return {text for exp, text in self.items if state.get_value(exp).bool_constant_value()}


@pytest.mark.parametrize("seed", range(6))
def test_pddl_steps_like_the_reference_model(seed):
    rng = random.Random(seed)
    facts = random_facts(rng, 2)
    while not facts.reachable_pegs:  # a walk needs something to do
        facts = random_facts(rng, 2)
    model = Problem.from_facts(facts)
    pddl = _parse(facts)
    read = _Fluents(pddl, [r for r in RING_COLOURS if r in model.rings])
    with _GroundedSimulator(pddl) as sim:
        state, s = sim.get_initial_state(), model.initial
        for _ in range(30):
            assert read.read(state) == fluents(s), facts.to_atoms()
            applicable: dict[str, list] = {}
            for action, params, grounded in sim.get_applicable_actions(state):
                applicable.setdefault(_atom(action, params), []).append(grounded)
            steps = {atom(step[0]): n for step, n in successors(model, s, parallel=False)}
            assert set(applicable) == set(steps), (facts.to_atoms(), s)
            assert sim.is_goal(state) == model.is_goal(s), (facts.to_atoms(), s)
            if not steps:
                break
            chosen = rng.choice(sorted(steps))
            nexts = [sim.apply(state, grounded) for grounded in applicable[chosen]]
            assert all(read.read(n) == fluents(steps[chosen]) for n in nexts), (facts.to_atoms(), s, chosen)
            state, s = nexts[0], steps[chosen]


def test_pddl_and_model_agree_when_a_ring_is_carried_away_from_the_arm_waiting_at_it():
    # the walk the random ones rarely take: after the hand-over's move(psm2,center) psm1 waits at
    # blue; psm2 carries blue off to its peg, which leaves psm1 at no place (it may not grasp blue)
    facts = SensedFacts.from_atoms(
        [
            "in_hand(psm2,ring,blue)",
            "closed_gripper(psm2)",
            "reachable(psm2,peg,blue)",
            "reachable(psm1,peg,blue)",
            "reachable(psm2,ring,red)",
            "reachable(psm1,peg,red)",
        ]
    )
    model = Problem.from_facts(facts)
    pddl = _parse(facts)
    read = _Fluents(pddl, [r for r in RING_COLOURS if r in model.rings])
    with _GroundedSimulator(pddl) as sim:
        state, s = sim.get_initial_state(), model.initial
        for chosen in ("move(psm2,center)", "move(psm2,peg,blue)", "move(psm1,peg,red)"):
            applicable = {_atom(a, p): grounded for a, p, grounded in sim.get_applicable_actions(state)}
            steps = {atom(step[0]): n for step, n in successors(model, s, parallel=False)}
            assert set(applicable) == set(steps), (s, chosen)
            state, s = sim.apply(state, applicable[chosen]), steps[chosen]
            assert read.read(state) == fluents(s), chosen
            if chosen == "move(psm2,peg,blue)":
                assert "at(psm1,ring,blue)" not in fluents(s)
                assert "grasp(psm1,ring,blue)" not in {
                    atom(step[0]) for step, _ in successors(model, s, parallel=False)
                }
